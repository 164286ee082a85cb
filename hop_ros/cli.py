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


def _cmd_analyze(args) -> int:
    from hop_ros.model.activation import load_pattern
    from hop_ros.model.analysis import analyze_pattern
    from hop_ros.model.params import load_params

    pat = load_pattern(args.file)
    params = load_params(args.params) if args.params else None
    fl, fv = args.fl or pat.fl, args.fv or pat.fv
    release = args.release_height if args.release_height is not None else pat.release_height
    bar = _StageBar(True if args.progress else None)
    try:
        result = analyze_pattern(fl, fv, pat.genes, release, params, grid_step=pat.grid_step,
                                 control_period=args.control_period, progress=bar.report)
    finally:
        bar.close()
    d = result.to_dict()
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        print(f'M[{fl},{fv}] pattern {args.file}')
        for name in ('yfix', 'S', 'CEL', 'f', 'P'):
            v = d[name]
            print(f'  {name:<5} {v:.4f}' if v is not None else f'  {name:<5} -')
        points = ', '.join(f'{p["y"]:.4f} m (S = {p["S"]:.3f})' for p in d['fixed_points'])
        print(f'  fixed points: {points or "none"}')
        conv = d['converges_from']
        print(f'  converges from every release height {conv["heights"][0]:.2f} ... '
              f'{conv["heights"][-1]:.2f} m: {"yes" if conv["all"] else "no"}')
    return 0


class _StageBar:
    """analyze_pattern's progress as one bar on stderr: the stage, and how far it is.

    enabled=None: only on an interactive terminal (quiet in logs and pipes); True: always.
    """

    def __init__(self, enabled: bool | None) -> None:
        from hop_ros.model.analysis import ANALYSIS_STAGES

        self._stages = ANALYSIS_STAGES
        self._bar = None
        self._shown = (None, -1.0)
        if enabled is False:
            return
        try:
            from tqdm import tqdm
        except ImportError:  # the bar is a convenience, never a reason to fail
            return
        self._bar = tqdm(total=len(ANALYSIS_STAGES), desc='analyze', file=sys.stderr,
                         leave=False, disable=None if enabled is None else False,
                         dynamic_ncols=True, bar_format='{desc} {bar}')

    def report(self, stage: str, done: int, total: int) -> None:
        import time

        if self._bar is None:
            return
        now = time.monotonic()
        last_stage, last_time = self._shown
        if stage == last_stage and now - last_time < 0.2:
            return
        self._shown = (stage, now)
        self._bar.n = self._stages.index(stage)
        self._bar.set_description_str(f'analyze: {stage}' + (f' {done}/{total}' if total > 1
                                                            else ''), refresh=False)
        self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _cmd_reproduce(args) -> int:
    from hop_ros.reproduce import format_choices, format_tables, model_choices, reproduce

    if args.unconstrained != 'hold' and not args.optimize:
        raise CliError(f'--unconstrained {args.unconstrained}: only meaningful with --optimize '
                       f'(the committed patterns are made with hold)')
    rep = reproduce(optimize=args.optimize, seed=args.seed, repetitions=args.repetitions,
                    progress=None if args.progress else False, unconstrained=args.unconstrained,
                    save_dir=Path(args.save_patterns) if args.save_patterns else None)
    print(format_tables(rep))
    choices = model_choices()
    print(format_choices(choices))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(dict(rep.to_dict(), model_choices=choices),
                                              indent=2), encoding='utf-8')
        print(f'JSON: {args.json}')
    if args.figures:
        from hop_ros.figures import all_figures
        paths = all_figures(rep, Path(args.figures))
        print('figures: ' + ', '.join(str(p) for p in paths))
    return 0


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
    p.add_argument('--params', help='parameter YAML (default: config/params.yaml)')
    p.add_argument('--json', action='store_true', help='print JSON')
    p.add_argument('--progress', action='store_true', help='show a progress bar even if not a tty')
    p.set_defaults(func=_cmd_analyze)

    p = sub.add_parser('reproduce', help='Tables 2 and 3 beside the paper\'s, and Figures 2-5')
    p.add_argument('--optimize', action='store_true',
                   help='re-run the GA (3 repetitions per model, best kept) instead of using the '
                        'committed patterns')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--repetitions', type=int, default=3)
    p.add_argument('--save-patterns', help='with --optimize: write the patterns to this directory')
    p.add_argument('--unconstrained', choices=UNCONSTRAINED_CHOICES, default='hold',
                   help='with --optimize: what to do with genes no stance used (default hold)')
    p.add_argument('--json', help='write the results as JSON to this file')
    p.add_argument('--figures', help='write PNG figures to this directory')
    p.add_argument('--progress', action='store_true')
    p.set_defaults(func=_cmd_reproduce)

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
