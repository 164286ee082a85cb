"""`hop-ros`: optimise patterns, analyse them, reproduce the paper, run the ROS suite, bags.

Argument parsing and printing only; the work is done in hop_ros.model, hop_ros.reproduce,
hop_ros.suite and hop_ros.bag. A user error is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from hop_ros import plot, suite
from hop_ros.bag import cli as bag_cli
from hop_ros.bag.errors import BagError
from hop_ros.model.activation import RELEASE_RANGE
from hop_ros.model.errors import ModelInputError
from hop_ros.model.ga import UNCONSTRAINED_CHOICES
from hop_ros.model.muscle import LAWS
from hop_ros.model.trigger import TRIGGERS
from hop_ros.sweep import SWEEP_PARAMS

EXIT_USAGE = 2


class CliError(Exception):
    """A user error to print as one line and exit 2."""


class OneLineParser(argparse.ArgumentParser):
    """Usage errors as a single line (no usage dump): the line names the value and the range."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message} (see --help)\n')


def _law(value: str) -> str:
    if value not in LAWS:
        raise argparse.ArgumentTypeError(f'{value!r}: expected one of {", ".join(LAWS)}')
    return value


def _height(value: str) -> float:
    lo, hi = RELEASE_RANGE
    expected = f'{value!r}: expected a number in [{lo}, {hi}] m'
    try:
        y = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(expected) from None
    if not (math.isfinite(y) and lo <= y <= hi):
        raise argparse.ArgumentTypeError(expected)
    return y


def _cmd_optimize(args) -> int:
    from hop_ros.model.activation import save_pattern
    from hop_ros.model.ga import GAConfig, optimize_pattern
    from hop_ros.model.params import load_params

    params = load_params(args.params) if args.params else None
    cfg = GAConfig.with_population(args.population, args.generations)
    pat = optimize_pattern(args.fl, args.fv, seed=args.seed, repetitions=args.repetitions,
                           params=params, config=cfg, progress=None if args.progress else False)
    save_pattern(pat, args.out)
    prov = pat.provenance
    print(f'M[{args.fl},{args.fv}]: P = {prov["fitness"]:.6f}, y0 = {prov["y0"]:.6f} m, '
          f'T = {prov["T"]:.4f} s (seed {prov["seed"]}) -> {args.out}')
    return 0


def _write_or_print(data: dict, target: str) -> None:
    """JSON to stdout ('-') or to a file (atomically)."""
    from hop_ros.files import json_safe, write_json

    if target == '-':
        print(json.dumps(json_safe(data), indent=2))
    else:
        write_json(target, data)
        print(f'JSON: {target}')


def _cmd_analyze(args) -> int:
    from hop_ros.model.activation import load_pattern
    from hop_ros.model.analysis import analyze_pattern
    from hop_ros.model.params import load_params
    from hop_ros.model.trigger import nominal_timing

    pat = load_pattern(args.file)
    params = load_params(args.params) if args.params else None
    fl, fv = args.fl or pat.fl, args.fv or pat.fv
    release = args.release_height if args.release_height is not None else pat.release_height
    # The trigger's timing comes from the continuous model's nominal hop, also when the sampled
    # model is analysed: a live node and every analysis of the pattern use the same numbers.
    timing = nominal_timing(fl, fv, pat.genes, release, args.trigger, params,
                            grid_step=pat.grid_step)
    if args.trigger == 'clock':
        return _analyze_clock(args, pat, fl, fv, timing, params)
    from hop_ros.model.analysis import ANALYSIS_STAGES
    from hop_ros.model.progress import StageBar

    bar = StageBar(ANALYSIS_STAGES, 'analyze', True if args.progress else None)
    try:
        result = analyze_pattern(fl, fv, pat.genes, release, params, grid_step=pat.grid_step,
                                 control_period=args.control_period, timing=timing,
                                 progress=bar.report)
    finally:
        bar.close()
    d = result.to_dict()
    d['trigger'] = timing.to_dict()
    if math.isfinite(result.yfix) and not result.identity:
        from hop_ros.model.floquet import height_map_multiplier
        m = height_map_multiplier(fl, fv, pat.genes, result.yfix, params,
                                  grid_step=pat.grid_step, control_period=args.control_period,
                                  timing=timing)
        d['floquet'] = m.to_dict()
    if args.json == '-':
        _write_or_print(d, '-')
        return 0
    print(f'M[{fl},{fv}] pattern {args.file}, trigger {args.trigger}')
    for name in ('yfix', 'S', 'CEL', 'f', 'P'):
        v = d[name]
        print(f'  {name:<5} {v:.4f}' if v is not None else f'  {name:<5} -')
    points = ', '.join(f'{p["y"]:.4f} m (S = {p["S"]:.3f})' for p in d['fixed_points'])
    print(f'  fixed points: {points or "none"}')
    conv = d['converges_from']
    print(f'  converges from every release height {conv["heights"][0]:.2f} ... '
          f'{conv["heights"][-1]:.2f} m: {"yes" if conv["all"] else "no"}')
    if args.json:
        _write_or_print(d, args.json)
    return 0


def _analyze_clock(args, pat, fl, fv, timing, params) -> int:
    from hop_ros.model.floquet import analyze_clock

    c = analyze_clock(fl, fv, pat.genes, timing, params, grid_step=pat.grid_step,
                      control_period=args.control_period)
    d = c.to_dict()
    if args.json == '-':
        _write_or_print(d, '-')
        return 0
    print(f'M[{fl},{fv}] pattern {args.file}, trigger clock (period {timing.period:.6f} s, '
          f'nominal apex {timing.reference_height:.4f} m)')
    if c.fixed_point is None:
        print('  no fixed point of the (height, phase) map found')
    else:
        print(f'  fixed point: y = {c.fixed_point[0]:.4f} m, phase = {c.fixed_point[1]:+.2e} s')
        vals = ', '.join(f'{v.real:+.4f}{v.imag:+.4f}i' for v in c.multipliers.values)
        print(f'  Floquet multipliers: {vals} (|.| = '
              f'{", ".join(f"{m:.4f}" for m in c.multipliers.moduli)}; step spread '
              f'{c.multipliers.spread:.1e})')
        print(f'  J[0][0] = {c.checks["S_apex_from_J"]:+.4f} (the apex trigger\'s S), '
              f'J00 - J01/(g t_td) = {c.checks["S_touchdown_from_J"]:+.4f} (the touch-down '
              f'trigger\'s S)')
    conv = c.converges_from
    verdict = c.multipliers.verdict if c.multipliers is not None else 'no fixed point'
    print(f'  {verdict}; converges from {sum(conv["converged"])}/{len(conv["converged"])} '
          f'release heights at phase 0')
    if args.json:
        _write_or_print(d, args.json)
    return 0


def _cmd_reproduce(args) -> int:
    from hop_ros.files import write_json
    from hop_ros.readings import format_readings
    from hop_ros.reproduce import (format_choices, format_tables, paper_tables, reproduce,
                                   run_studies, study_figures)

    if args.unconstrained != 'hold' and not args.optimize:
        raise CliError(f'--unconstrained {args.unconstrained}: only meaningful with --optimize '
                       f'(the committed patterns are made with hold)')
    if args.seeds is not None and args.seeds < 2:
        raise CliError(f'--seeds {args.seeds}: expected an integer >= 2 (a spread needs seeds)')
    for target in (args.json, args.results):
        if target and Path(target).is_dir():
            raise CliError(f'{target}: is a directory (expected a file to write)')
    progress = None if args.progress else False
    rep = reproduce(optimize=args.optimize, seed=args.seed, repetitions=args.repetitions,
                    progress=progress, unconstrained=args.unconstrained, readings=True,
                    save_dir=Path(args.save_patterns) if args.save_patterns else None)
    studies = run_studies(rep, seeds=args.seeds or 0, triggers=args.triggers,
                          sweeps=args.sweeps, sweep_points=args.sweep_points,
                          reoptimized_points=args.sweep_reoptimized, jobs=args.jobs,
                          progress=progress)
    print(format_tables(rep))
    print(format_choices(studies.choices))
    if rep.readings:
        print()
        print(format_readings(rep.readings, rep.readings_findings()))
    if studies.seed_study is not None:
        from hop_ros.seed_study import format_seed_study
        print()
        print(format_seed_study(studies.seed_study,
                                {f'M[{k}]': a.S for k, a in rep.table2.items()}))
    if studies.triggers is not None:
        from hop_ros.trigger_study import format_trigger_study
        print()
        print(format_trigger_study(studies.triggers))
    from hop_ros.explanations import format_checks
    print()
    print(format_checks(studies.checks))
    if args.json:
        write_json(args.json, dict(rep.to_dict(), **studies.to_dict()))
        print(f'JSON: {args.json}')
    figs, paper_figs = {}, []
    if args.figures:
        from hop_ros.figures import all_figures
        paper_figs = all_figures(rep, Path(args.figures))
        figs = study_figures(rep, studies, Path(args.figures))
        print('figures: ' + ', '.join(str(p) for p in [*paper_figs, *figs.values()]))
    if args.results:
        from hop_ros.results_page import write_results
        command = 'hop-ros ' + ' '.join(_as_given(args.argv))
        write_results(args.results, rep, studies, figs, command, paper_tables(), paper_figs)
        print(f'results: {args.results}')
    return 0


def _as_given(argv: list[str]) -> list[str]:
    """The command line that regenerates the results page: as typed, without --progress and
    --json FILE (neither changes the page)."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == '--json':
            skip = True
        elif a != '--progress' and not a.startswith('--json='):
            out.append(a)
    return out


def _cmd_sweep(args) -> int:
    import numpy as np

    from hop_ros.model.activation import load_pattern
    from hop_ros.model.params import load_params
    from hop_ros.sweep import format_sweep, sweep, write_json as write_sweep

    if (args.values is None) == (args.linspace is None):
        raise CliError('expected exactly one of --values v1 v2 ... or --linspace START STOP N')
    if args.linspace is not None:
        start, stop, n = args.linspace
        if not float(n).is_integer() or n < 1:
            raise CliError(f'--linspace N={n:g}: expected a whole number >= 1')
        values = list(np.linspace(start, stop, int(n)))
    else:
        values = args.values
    for target in (args.json, args.plot):
        if target and Path(target).is_dir():
            raise CliError(f'{target}: is a directory (expected a file to write)')
    params = load_params(args.params) if args.params else None
    pattern = load_pattern(args.pattern) if args.pattern else None
    result = sweep(args.fl, args.fv, args.param, values, reoptimize=args.reoptimize,
                   pattern=pattern, params=params, jobs=args.jobs,
                   progress=None if args.progress else False, seed=args.seed,
                   repetitions=args.repetitions)
    print(format_sweep(result))
    if args.json:
        write_sweep(result, args.json)
        print(f'JSON: {args.json}')
    if args.plot:
        from hop_ros.figures import figure_sweep_panels
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        figure_sweep_panels(Path(args.plot), result)
        print(f'plot: {args.plot}')
    return 0


def _finite(value: str) -> float:
    try:
        x = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{value!r}: expected a number') from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f'{value!r}: expected a finite number')
    return x


def _positive_int(value: str) -> int:
    try:
        n = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{value!r}: expected a whole number') from None
    if n < 1:
        raise argparse.ArgumentTypeError(f'{value!r}: expected a whole number >= 1')
    return n


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog='hop-ros', description='Hopping on an inverse Hill-type muscle '
        '(Haeufle, Grimmer & Seyfarth 2010): GA patterns, return maps, the ROS 2 suite.')
    sub = parser.add_subparsers(dest='command', required=True)

    p = sub.add_parser('optimize', help='find an optimal activation pattern with the GA')
    p.add_argument('--fl', type=_law, required=True, help='force-length law')
    p.add_argument('--fv', type=_law, required=True, help='force-velocity law')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--repetitions', type=int, default=1, help='GA runs (seeds seed, seed+1, ...)')
    p.add_argument('--population', type=int, default=200)
    p.add_argument('--generations', type=int, default=100)
    p.add_argument('--params', help='parameter YAML (default: config/params.yaml)')
    p.add_argument('--progress', action='store_true', help='show a progress bar even if not a tty')
    p.add_argument('--out', required=True, help='pattern file to write')
    p.set_defaults(func=_cmd_optimize)

    p = sub.add_parser('analyze', help='return map, fixed points, S, CEL, f, P of a pattern')
    p.add_argument('file', help='pattern file (config/patterns/<fl>_<fv>.yaml format)')
    p.add_argument('--fl', type=_law, help='apply the pattern to this Fl (default: the file\'s)')
    p.add_argument('--fv', type=_law, help='apply the pattern to this Fv (default: the file\'s)')
    p.add_argument('--release-height', type=_height, help='override the file\'s release height')
    p.add_argument('--control-period', type=float,
                   help='analyse the sampled-control model (force held over this period, s)')
    p.add_argument('--trigger', choices=TRIGGERS, default='apex',
                   help='what starts the pattern: apex (the paper), touchdown, or a free clock '
                        'with the nominal period (2-D map with Floquet multipliers)')
    p.add_argument('--params', help='parameter YAML (default: config/params.yaml)')
    p.add_argument('--json', nargs='?', const='-', metavar='FILE',
                   help='write JSON to FILE (without FILE: print it instead of the summary)')
    p.add_argument('--progress', action='store_true', help='show a progress bar even if not a tty')
    p.set_defaults(func=_cmd_analyze)

    p = sub.add_parser('reproduce', help='Tables 2 and 3 beside the paper\'s, the readings of '
                       'Table 3, the checked explanations, and the studies behind them')
    p.add_argument('--optimize', action='store_true',
                   help='re-run the GA (3 repetitions per model, best kept) instead of using the '
                        'committed patterns (also for the keep and fitness_hop readings)')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--repetitions', type=int, default=3)
    p.add_argument('--save-patterns', help='with --optimize: write the patterns to this directory')
    p.add_argument('--unconstrained', choices=UNCONSTRAINED_CHOICES, default='hold',
                   help='with --optimize: what to do with genes no stance used (default hold)')
    p.add_argument('--seeds', type=int, metavar='N',
                   help='seed study: the GA with seeds 0 ... N-1 for every model (minutes)')
    p.add_argument('--triggers', action='store_true',
                   help='trigger study: apex, touch-down and clock trigger for all nine models')
    p.add_argument('--sweeps', action='store_true',
                   help='sensitivity sweeps of mu (Fv linear) and vmax (Fv Hill) (minutes)')
    p.add_argument('--sweep-points', type=_positive_int, default=50,
                   help='values per sweep with the pattern fixed (default 50)')
    p.add_argument('--sweep-reoptimized', type=int, default=6,
                   help='values per sweep with the GA re-run (default 6; 0: none)')
    p.add_argument('--jobs', type=_positive_int, help='worker threads for the sweeps')
    p.add_argument('--json', help='write the results as JSON to this file')
    p.add_argument('--figures', help='write PNG figures to this directory')
    p.add_argument('--results', help='write the results page (Markdown, e.g. docs/results.md); '
                   'figures linked from it need --figures')
    p.add_argument('--progress', action='store_true')
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser('sweep', help='S, yfix, CEL, f of one model against one Table 1 value')
    p.add_argument('--fl', type=_law, required=True, help='force-length law')
    p.add_argument('--fv', type=_law, required=True, help='force-velocity law')
    p.add_argument('--param', required=True, help=f'Table 1 value: {", ".join(SWEEP_PARAMS)}')
    p.add_argument('--values', type=_finite, nargs='+', metavar='V', help='the values')
    p.add_argument('--linspace', type=_finite, nargs=3, metavar=('START', 'STOP', 'N'),
                   help='N values from START to STOP (instead of --values)')
    p.add_argument('--reoptimize', action='store_true',
                   help='re-run the GA for every value (default: the committed pattern fixed)')
    p.add_argument('--pattern', help='pattern file to hold fixed (default: the committed one)')
    p.add_argument('--seed', type=int, default=0, help='with --reoptimize: first GA seed')
    p.add_argument('--repetitions', type=_positive_int, default=3,
                   help='with --reoptimize: GA runs per value, best kept (default 3)')
    p.add_argument('--jobs', type=_positive_int, help='worker threads (default: the CPUs)')
    p.add_argument('--params', help='parameter YAML (default: config/params.yaml)')
    p.add_argument('--json', help='write the sweep as JSON to this file')
    p.add_argument('--plot', help='write a PNG of S, yfix, CEL, f against the value')
    p.add_argument('--progress', action='store_true', help='show a progress bar even if not a tty')
    p.set_defaults(func=_cmd_sweep)

    suite.register(sub)
    bag_cli.register(sub, play=_player_main, record=_recorder_main)
    plot.register(sub)
    return parser


def _player_main(argv) -> int:
    from hop_ros.nodes.player import main
    return main(argv)


def _recorder_main(argv) -> int:
    from hop_ros.nodes.recorder import main
    return main(argv)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return int(args.func(args) or 0)
    except (ModelInputError, BagError, CliError) as exc:
        print(f'hop-ros: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # a file or directory the user named cannot be read or written
        where = f'{exc.filename}: ' if exc.filename else ''
        print(f'hop-ros: error: {where}{exc.strerror or exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print('hop-ros: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
