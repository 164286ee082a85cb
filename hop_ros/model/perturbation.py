"""The perturbation schedule: drops near the fixed point, so that S can be measured live.

The paper defines S as the slope of the apex return map at the fixed point. A running hopper
settles on its fixed point and then shows no slope at all; every K natural apexes the schedule
therefore asks for a drop from the current fixed-point estimate ± δ (alternating sign), and the
pairs that start at those releases span the map around the fixed point.

Everything here is a function of the events alone (heights and their order), never of wall time:
the simulator applies each drop at the step boundary after the apex that called for it, so two
runs of the same command perturb at the same steps, to the same heights, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hop_ros.model.apex_pairs import APEX, ApexPairs, windowed_fit


@dataclass
class PerturbationSchedule:
    """Every ``every`` natural apexes of a chain: drop from estimate ± ``size`` (0 = never).

    The estimate is the windowed return-map fit (:func:`windowed_fit`, window 2·size, at least
    ``min_pairs`` perturbed pairs) once there is one, else the height of the apex that triggers
    the drop. Targets are clamped to [lo, hi] (the simulator's release range).
    """

    every: int
    size: float
    lo: float
    hi: float
    min_pairs: int = 2
    pairs: ApexPairs = field(default_factory=ApexPairs)
    apexes_in_chain: int = 0
    sign: float = 1.0

    def on_event(self, kind: str, height: float, stamp_ns: int) -> float | None:
        """Take one event in order; returns the height to drop from next, if one is due."""
        self.pairs.add(kind, height, stamp_ns)
        if kind != APEX:
            self.apexes_in_chain = 0
            return None
        self.apexes_in_chain += 1
        if self.every <= 0 or self.apexes_in_chain < self.every:
            return None
        self.apexes_in_chain = 0
        estimate = windowed_fit(self.pairs, self.min_pairs, 2.0 * self.size)
        centre = estimate.yfix if estimate is not None else height
        target = min(max(centre + self.sign * self.size, self.lo), self.hi)
        self.sign = -self.sign
        return target
