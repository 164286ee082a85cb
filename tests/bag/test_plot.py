"""``hop-ros plot``: a figure of a bag; pairs and fit as the analysis node makes them; errors.

The bags are written with the project's BagWriter from messages built like the nodes build
them: apex heights that follow a known straight return map exactly, with releases between.
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip('rclpy')

from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from hop_ros import cli  # noqa: E402
from hop_ros.bag.metadata import qos_dict  # noqa: E402
from hop_ros.interfaces import EVENT_QOS, STATE_QOS  # noqa: E402
from hop_ros.bag.writer import BagWriter  # noqa: E402
from hop_ros.plot import default_output, fit, read_run  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

S, YFIX = -0.4, 1.07
RELEASES = {0: 1.05, 6: 1.08, 12: 1.06}     # chain start (event index) -> release height
CHAIN = 6                                    # apexes per chain
T0 = 1_700_000_000_000_000_000


def _event(kind: str, height: float, ns: int) -> JointState:
    m = JointState(name=[kind], position=[height])
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 10**9)
    m.header.frame_id = 'ground'
    return m


def _state(ns: int, y: float, effort: float) -> JointState:
    m = JointState(name=['hopper'], position=[y], velocity=[0.0], effort=[effort])
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 10**9)
    return m


def expected_run():
    """(events [(kind, height, ns)], pairs [(y_n, y_next, perturbed)])."""
    events, pairs = [], []
    ns = 0
    for start, release in RELEASES.items():
        events.append(('release', release, ns))
        y = release
        for i in range(CHAIN):
            ns += 500_000_000
            nxt = YFIX + S * (y - YFIX)
            events.append(('apex', nxt, ns))
            pairs.append((y, nxt, i == 0))
            y = nxt
        ns += 1_000_000
    return events, pairs


def write_run_bag(path, *, states: bool = True, estimate: bool = True):
    events, _ = expected_run()
    with BagWriter(path) as writer:
        writer.add_topic('/hopper/apex_event', 'sensor_msgs/msg/JointState',
                         [qos_dict(EVENT_QOS)])
        for kind, height, ns in events:
            writer.write('/hopper/apex_event', serialize_message(_event(kind, height, ns)),
                         T0 + ns)
        if states:
            writer.add_topic('/hopper/state', 'sensor_msgs/msg/JointState', [qos_dict(STATE_QOS)])
            writer.add_topic('/muscle/force', 'sensor_msgs/msg/JointState', [qos_dict(STATE_QOS)])
            for k in range(0, events[-1][2] // 1_000_000, 5):
                ns = k * 1_000_000
                y = 1.0 + 0.05 * math.cos(k / 100)
                writer.write('/hopper/state', serialize_message(_state(ns, y, 100.0 * k % 700)),
                             T0 + ns)
                force = JointState(name=['muscle'], position=[(k % 10) / 10], effort=[900.0])
                force.header.stamp = _state(ns, y, 0).header.stamp
                writer.write('/muscle/force', serialize_message(force), T0 + ns)
        if estimate:
            writer.add_topic('/analysis/return_map', 'std_msgs/msg/Float64MultiArray',
                             [qos_dict(EVENT_QOS)])
            writer.write('/analysis/return_map', serialize_message(Float64MultiArray(
                data=[18.0, S, YFIX, 0.0, 1.0, 0.01])), T0 + events[-1][2])
    return path


def test_pairs_and_fit_as_the_analysis_node_makes_them(tmp_path):
    bag = write_run_bag(tmp_path / 'run')
    data = read_run(bag)
    events, pairs = expected_run()
    assert data.pairs == pairs                                  # releases start chains
    assert [h for _, h in data.releases] == list(RELEASES.values())
    assert len(data.apexes) == CHAIN * len(RELEASES)
    est = fit(data.pairs, halfwidth=0.0, min_pairs=0)
    assert est.S == pytest.approx(S, abs=1e-9) and est.yfix == pytest.approx(YFIX, abs=1e-9)
    assert data.live_estimate['S'] == S and data.live_estimate['n'] == 18.0
    assert sorted(data.traces) == ['activation', 'ground force', 'height', 'muscle force']
    assert data.traces['height'].t[1] == pytest.approx(0.005)   # simulation time, from stamps


def test_windowed_fit_keeps_only_pairs_near_the_fixed_point():
    _, pairs = expected_run()
    # A point far off the line, far from yfix: the window drops it, the whole fit does not.
    pairs = pairs + [(1.2, 1.3, True)]
    assert fit(pairs, halfwidth=0.0, min_pairs=0).S != pytest.approx(S, abs=1e-3)
    est = fit(pairs, halfwidth=0.05, min_pairs=0)
    assert est.S == pytest.approx(S, abs=1e-9) and est.n == len(pairs) - 1


def test_plot_writes_a_png_and_says_what_it_found(tmp_path, capsys):
    bag = write_run_bag(tmp_path / 'run')
    out = tmp_path / 'figs' / 'run.png'
    # The synthetic run has 3 releases: the fit takes every pair (the analysis node's settings
    # for such a run), not the default window.
    assert cli.main(['plot', str(bag), '-o', str(out), '--fit-halfwidth', '0',
                     '--min-pairs', '0']) == 0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    line = capsys.readouterr().out.strip()
    assert line == (f'{out}: 18 apexes, 3 releases, S = {S:.4f}, yfix = {YFIX:.4f} m '
                    f'from 18 pairs')


def test_svg_by_extension_and_a_default_name_beside_the_bag(tmp_path):
    bag = write_run_bag(tmp_path / 'run', states=False, estimate=False)
    out = tmp_path / 'run.svg'
    assert cli.main(['plot', str(bag), '-o', str(out), '--title', 'M[hill,hill]']) == 0
    text = out.read_text()
    assert '<svg' in text and 'M[hill,hill]' in text
    assert default_output(str(bag)) == tmp_path / 'run.png'
    assert default_output(str(bag / 'run_0.mcap')) == bag / 'run_0.png'
    assert cli.main(['plot', str(bag)]) == 0 and (tmp_path / 'run.png').is_file()


def test_progress_bar_on_request_and_no_traces(tmp_path, capsys):
    bag = write_run_bag(tmp_path / 'run')
    assert cli.main(['plot', str(bag), '-o', str(tmp_path / 'a.png'), '--progress']) == 0
    assert 'reading run' in capsys.readouterr().err
    assert read_run(bag, traces=False).traces == {}


def _one_line_error(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exc:
        code = cli.main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and 'Traceback' not in err
    return err


def test_missing_bag_is_one_line_and_exit_2(tmp_path, capsys):
    err = _one_line_error(capsys, ['plot', str(tmp_path / 'nothing')])
    assert 'nothing' in err and 'no such bag' in err


def test_damaged_bag_is_one_line_and_exit_2(tmp_path, capsys):
    bag = write_run_bag(tmp_path / 'run')
    mcap = next(bag.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:-100])
    err = _one_line_error(capsys, ['plot', str(bag)])
    assert mcap.name in err


def test_bag_without_run_topics_is_one_line_and_exit_2(tmp_path, capsys):
    with BagWriter(tmp_path / 'clock') as writer:
        writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [qos_dict(STATE_QOS)])
        writer.write('/clock', serialize_message(Clock()), T0)
    err = _one_line_error(capsys, ['plot', str(tmp_path / 'clock')])
    assert 'nothing to plot' in err and '/clock' in err


def test_bad_output_name_is_one_line_and_exit_2(tmp_path, capsys):
    bag = write_run_bag(tmp_path / 'run', states=False)
    err = _one_line_error(capsys, ['plot', str(bag), '-o', str(tmp_path / 'x.jpg')])
    assert 'x.jpg' in err and '.png' in err
