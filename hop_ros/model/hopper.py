"""The hopper: a point mass on a massless leg, one cycle from apex to apex.

Two integrators share the same muscle kernels:

* :func:`cycle_kernel` -- the continuous model. Flight, touch-down included, is closed-form;
  stance is integrated with classical RK4 on steps aligned to the activation grid (so the kinks of
  the piecewise-linear A(t) fall on step boundaries), and the bottom of stance (v = 0, where the
  Hill force-velocity law has a kink) and take-off are located by Newton iteration on the step.
* :func:`hold_step` -- one control period with the muscle force held constant, what a simulator fed
  by an actuator node does. With a held force the acceleration is piecewise constant, so each
  period is integrated in closed form, with touch-down, take-off and apex located exactly.
  :func:`sampled_hops_kernel` chains periods into hops exactly as the simulator node does.

Status codes of a cycle: OK, NO_TAKEOFF (stance longer than ``max_stance``), COLLAPSE (leg shorter
than ``collapse_height``), BAD_INPUT (release height below L0 or not finite), NO_APEX (sampled
mode: no apex within the step budget).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hop_ros.model.activation import activation_at
from hop_ros.model.events import APEX, EVENT_NAMES, RELEASE, TAKEOFF, TOUCHDOWN  # noqa: F401
from hop_ros.model.muscle import HILL, ground_force, muscle_force
from hop_ros.model.trigger import anchor_after, pattern_time

OK, NO_TAKEOFF, COLLAPSE, BAD_INPUT, NO_APEX = 0, 1, 2, 3, 4
STATUS_NAMES = {OK: 'ok', NO_TAKEOFF: 'no take-off', COLLAPSE: 'collapse',
                BAD_INPUT: 'bad release height', NO_APEX: 'no apex'}

# Event kinds reported by hold_step: TOUCHDOWN, TAKEOFF, APEX (events.py, re-exported here).

_L0, _M, _G = 0, 1, 2
# Number of outputs of cycle_kernel, in this order.
OUT_FIELDS = ('y1', 'T', 't_td', 't_to', 'v_td', 'v_to', 'F_peak', 'x_max')


@njit(cache=True, nogil=True)
def _accel(fl, fv, a, y, v, p):
    """Acceleration in stance at activation a."""
    return ground_force(muscle_force(fl, fv, a, y, v, p), p) / p[_M] - p[_G]


@njit(cache=True, nogil=True)
def stance_accel(fl, fv, genes, grid, t, y, v, p):
    """Acceleration in stance at time t of the pattern."""
    return _accel(fl, fv, activation_at(genes, grid, t), y, v, p)


@njit(cache=True, nogil=True)
def _rk4(fl, fv, a0, am, a1, y, v, h, p):
    """One RK4 step; a0, am, a1 are the activations at the start, middle and end of the step
    (A(t) is linear within a step that does not cross a grid point, so this is exact)."""
    return _rk4k(fl, fv, _accel(fl, fv, a0, y, v, p), am, a1, y, v, h, p)


@njit(cache=True, nogil=True)
def _rk4k(fl, fv, k1v, am, a1, y, v, h, p):
    """RK4 step given the acceleration k1v at its start (the caller has it already)."""
    y2 = y + 0.5 * h * v
    v2 = v + 0.5 * h * k1v
    k2v = _accel(fl, fv, am, y2, v2, p)
    y3 = y + 0.5 * h * v2
    v3 = v + 0.5 * h * k2v
    k3v = _accel(fl, fv, am, y3, v3, p)
    y4 = y + h * v3
    v4 = v + h * k3v
    k4v = _accel(fl, fv, a1, y4, v4, p)
    yn = y + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return yn, vn


@njit(cache=True, nogil=True)
def _rk4_t(fl, fv, genes, grid, t, y, v, h, p):
    return _rk4(fl, fv, activation_at(genes, grid, t), activation_at(genes, grid, t + 0.5 * h),
                activation_at(genes, grid, t + h), y, v, h, p)


@njit(cache=True, nogil=True)
def _locate(fl, fv, genes, grid, t, y, v, h, p, which):
    """Sub-step tau in (0, h] where y = L0 (which=0) or v = 0 (which=1): Newton, kept bracketed."""
    lo, hi = 0.0, h
    g_lo = (y - p[_L0]) if which == 0 else v
    tau = 0.5 * h
    for _ in range(60):
        yt, vt = _rk4_t(fl, fv, genes, grid, t, y, v, tau, p)
        if which == 0:
            g, dg = yt - p[_L0], vt
        else:
            g, dg = vt, stance_accel(fl, fv, genes, grid, t + tau, yt, vt, p)
        if g == 0.0:
            return tau
        if (g < 0.0) == (g_lo < 0.0):
            lo = tau
        else:
            hi = tau
        nxt = tau - g / dg if dg != 0.0 else 0.5 * (lo + hi)
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)
        if abs(nxt - tau) < 1e-15:
            return nxt
        tau = nxt
    return tau


@njit(cache=True, nogil=True)
def cycle_kernel(fl, fv, genes, grid, y0, p, substeps, max_stance, collapse_height, out, rec,
                 trigger=0, s_apex=0.0, touchdown_time=0.0, period=math.inf):
    """One continuous-model cycle from an apex at y0 (t = 0) to the next apex.

    The pattern is timed by ``trigger`` (trigger.py codes): its pattern time at this apex is
    ``s_apex`` (0 for the apex trigger; the clock's phase), at touch-down it follows
    :func:`trigger.anchor_after`, and with a finite ``period`` (the clock) it wraps. The stance is
    integrated in pattern time, on steps aligned to the activation grid (and ending at a wrap),
    which for the apex trigger is the time since the apex itself.

    Writes OUT_FIELDS into ``out`` and, if ``rec`` has rows, the stance trajectory
    (t, y, v, ground force) into them. Returns (status, number of rows recorded).
    """
    L0, g = p[_L0], p[_G]
    for i in range(out.shape[0]):
        out[i] = math.nan
    if not (y0 >= L0) or not math.isfinite(y0):
        return BAD_INPUT, 0
    t_td = math.sqrt(2.0 * (y0 - L0) / g)
    v_td = -g * t_td
    out[2] = t_td
    out[4] = v_td
    hs = grid / substeps
    # Pattern time at touch-down; real time = pattern time + base (base = 0 for the apex
    # trigger, so its arithmetic is exactly that of the time since the apex).
    a_t, a_s = anchor_after(trigger, TOUCHDOWN, t_td, 0.0, s_apex, touchdown_time)
    s = pattern_time(t_td, a_t, a_s, period)
    base = t_td - s if s != t_td else 0.0
    y, v = L0, v_td
    kink = fv == HILL
    n_rec = 0
    F_peak = 0.0
    x_max = 0.0
    k = int(math.floor(s / hs)) + 1
    while True:
        if s >= period:
            # The clock wraps: the pattern starts again (A may jump here).
            s -= period
            base += period
            k = int(math.floor(s / hs)) + 1
        a0 = activation_at(genes, grid, s)
        F = ground_force(muscle_force(fl, fv, a0, y, v, p), p)
        if rec.shape[0] > n_rec:
            rec[n_rec, 0] = s + base
            rec[n_rec, 1] = y
            rec[n_rec, 2] = v
            rec[n_rec, 3] = F
            n_rec += 1
        if F > F_peak:
            F_peak = F
        if L0 - y > x_max:
            x_max = L0 - y
        if (s + base) - t_td > max_stance:
            out[6], out[7] = F_peak, x_max
            return NO_TAKEOFF, n_rec
        if y < collapse_height:
            out[6], out[7] = F_peak, x_max
            return COLLAPSE, n_rec
        t_next = k * hs
        if t_next > period:
            t_next = period
        h = t_next - s
        if h <= 1e-13 * hs:
            if t_next == period:
                s = period
            else:
                k += 1
            continue
        # A(s) is continuous on [0, period], so at a wrap this is the value just before it.
        a1 = activation_at(genes, grid, t_next)
        # Steps never straddle a grid point, so A is linear over the step: its middle is exact.
        yn, vn = _rk4k(fl, fv, F / p[_M] - p[_G], 0.5 * (a0 + a1), a1, y, v, h, p)
        if yn > L0 and vn > 0.0:
            tau = _locate(fl, fv, genes, grid, s, y, v, h, p, 0)
            _, v_to = _rk4_t(fl, fv, genes, grid, s, y, v, tau, p)
            s_to = s + tau
            t_to = s_to + base
            if rec.shape[0] > n_rec:
                rec[n_rec, 0] = t_to
                rec[n_rec, 1] = L0
                rec[n_rec, 2] = v_to
                rec[n_rec, 3] = ground_force(
                    muscle_force(fl, fv, activation_at(genes, grid, s_to), L0, v_to, p), p)
                n_rec += 1
            out[0] = L0 + v_to * v_to / (2.0 * g)
            out[1] = t_to + v_to / g
            out[3] = t_to
            out[5] = v_to
            out[6], out[7] = F_peak, x_max
            return OK, n_rec
        if kink and v < 0.0 and vn > 0.0:
            # Cross the Hill law's kink at v = 0 on a step boundary, keeping RK4's order.
            tau = _locate(fl, fv, genes, grid, s, y, v, h, p, 1)
            y, _ = _rk4_t(fl, fv, genes, grid, s, y, v, tau, p)
            v = 0.0
            s = s + tau
            continue
        s, y, v = t_next, yn, vn
        k += 1


@njit(cache=True, nogil=True)
def _first_positive_root(a2, b, c):
    """Smallest root > 0 of a2*x^2 + b*x + c (inf if none)."""
    if a2 == 0.0:
        if b == 0.0:
            return math.inf
        x = -c / b
        return x if x > 0.0 else math.inf
    disc = b * b - 4.0 * a2 * c
    if disc < 0.0:
        return math.inf
    sq = math.sqrt(disc)
    q = -0.5 * (b + (sq if b >= 0.0 else -sq))
    r1 = q / a2
    r2 = c / q if q != 0.0 else math.inf
    best = math.inf
    if r1 > 0.0 and r1 < best:
        best = r1
    if r2 > 0.0 and r2 < best:
        best = r2
    return best


@njit(cache=True, nogil=True)
def on_ground(y, v, L0):
    """The contact rule: the leg touches the ground below L0, or at L0 unless moving up."""
    return y < L0 or (y == L0 and v <= 0.0)


@njit(cache=True, nogil=True)
def hold_step(y, v, F, dt, p, ev):
    """Advance (y, v) by dt with the muscle force F held; exact, with events.

    The ground transmits max(F, 0) (if clamping is on) while the leg is on the ground (y < L0, or
    y = L0 moving down) and nothing in flight. Events are written to ``ev`` (rows of kind, time
    offset in the period, y, v) and their number returned: (y, v, n_events).
    """
    L0, m, g = p[_L0], p[_M], p[_G]
    a_st = ground_force(F, p) / m - g
    t = 0.0
    n = 0
    while dt - t > 0.0:
        rem = dt - t
        if on_ground(y, v, L0):
            tau = _first_positive_root(0.5 * a_st, v, y - L0)
            if tau <= rem and n < ev.shape[0]:
                v = v + a_st * tau
                y = L0
                t += tau
                ev[n, 0], ev[n, 1], ev[n, 2], ev[n, 3] = TAKEOFF, t, y, v
                n += 1
                continue
            y = min(y + v * rem + 0.5 * a_st * rem * rem, L0)
            v = v + a_st * rem
            break
        if v > 0.0:
            tau = v / g
            if tau <= rem and n < ev.shape[0]:
                y = y + 0.5 * v * tau
                v = 0.0
                t += tau
                ev[n, 0], ev[n, 1], ev[n, 2], ev[n, 3] = APEX, t, y, v
                n += 1
                continue
        # Falling (or rising without apex in this period): time to touch-down.
        tau = (v + math.sqrt(v * v + 2.0 * g * (y - L0))) / g
        if tau <= rem and n < ev.shape[0]:
            v = v - g * tau
            y = L0
            t += tau
            ev[n, 0], ev[n, 1], ev[n, 2], ev[n, 3] = TOUCHDOWN, t, y, v
            n += 1
            continue
        y = y + v * rem - 0.5 * g * rem * rem
        v = v - g * rem
        break
    return y, v, n


@njit(cache=True, nogil=True)
def sampled_hops_kernel(fl, fv, genes, grid, y0, Ts, max_steps, p, apex_out, time_out,
                        trigger=0, s_apex=0.0, touchdown_time=0.0, period=math.inf):
    """Hops with the force sampled and held every Ts, as the live lockstep loop runs them.

    Step k covers [k*Ts, (k+1)*Ts); its force is the muscle law at the state at k*Ts with the
    activation A(s(k*Ts)), s the pattern time of the trigger (trigger.py): the anchor is the
    release at t = 0 (pattern time ``s_apex``, 0 for a real release) and then every event the
    trigger uses, an event inside step k governing the steps from k+1 on (for the apex trigger:
    A(k*Ts - t_apex) of the most recent apex). Fills apex heights and times until ``apex_out`` is
    full or ``max_steps`` ran out; returns the number of apexes.
    """
    ev = np.empty((4, 4))
    y, v = y0, 0.0
    a_t, a_s = 0.0, s_apex
    count = 0
    for k in range(max_steps):
        t_k = k * Ts
        a = activation_at(genes, grid, pattern_time(t_k, a_t, a_s, period))
        F = muscle_force(fl, fv, a, y, v, p)
        y, v, n = hold_step(y, v, F, Ts, p, ev)
        for i in range(n):
            kind = int(ev[i, 0])
            t_ev = t_k + ev[i, 1]
            a_t, a_s = anchor_after(trigger, kind, t_ev, a_t, a_s, touchdown_time)
            if kind == APEX:
                apex_out[count] = ev[i, 2]
                time_out[count] = t_ev
                count += 1
                if count == apex_out.shape[0]:
                    return count
        if not math.isfinite(y) or y < 0.0:
            return count
    return count


def reference_cycle(fl: str, fv: str, genes, y0: float, params=None, *, grid_step: float = 0.025,
                    rtol: float = 1e-10, atol: float = 1e-12, method: str = 'DOP853',
                    max_step: float = 1e-3, split_at_grid: bool = True,
                    max_stance: float = 1.0) -> tuple[int, float, float]:
    """One cycle with scipy's solve_ivp and its event location: the independent baseline.

    Plain and slow on purpose (a Python right-hand side, solver calls per cycle); the tests and
    the benchmark check the compiled kernel against it. ``split_at_grid`` restarts the solver at
    every activation grid point (most accurate); without it the stance is one solver call.
    Returns (status, y1, T).
    """
    from scipy.integrate import solve_ivp

    from hop_ros.model.muscle import model_codes
    from hop_ros.model.params import Params

    params = params or Params()
    fl_code, fv_code = model_codes(fl, fv)
    p = params.as_array()
    genes = np.ascontiguousarray(np.asarray(genes, dtype=np.float64))
    L0, g = params.L0, params.g
    if not (y0 >= L0):
        return BAD_INPUT, math.nan, math.nan
    t_td = math.sqrt(2.0 * (y0 - L0) / g)

    def rhs(t, s):
        return (s[1], stance_accel(fl_code, fv_code, genes, grid_step, t, s[0], s[1], p))

    def takeoff(t, s):
        return s[0] - L0
    takeoff.terminal = True
    takeoff.direction = 1.0

    # Integrate between activation grid points so no step straddles a kink of A(t) (or, plain,
    # in one call and let the error control cope).
    state = np.array([L0, -g * t_td])
    edges = [t_td]
    if split_at_grid:
        edges += [i * grid_step for i in range(int(t_td / grid_step) + 1, len(genes))]
    edges.append(t_td + max_stance)
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        sol = solve_ivp(rhs, (a, b), state, method=method, rtol=rtol, atol=atol,
                        events=takeoff, max_step=max_step)
        if sol.t_events[0].size and sol.t_events[0][0] > a + 1e-12:
            t_to = float(sol.t_events[0][0])
            v_to = float(sol.y_events[0][0][1])
            return OK, L0 + v_to * v_to / (2.0 * g), t_to + v_to / g
        state = sol.y[:, -1]
        if state[0] < 0.5:
            return COLLAPSE, math.nan, math.nan
    return NO_TAKEOFF, math.nan, math.nan
