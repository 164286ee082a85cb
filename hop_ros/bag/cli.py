"""``hop-ros bag …``: info and recover, plus play/record handed to the player and recorder.

:func:`register` adds the ``bag`` command to the project CLI's subparsers; every handler is
stored as ``func`` and returns the exit status (0 ok, 2 for a bad bag or option, printed as one
line, never a traceback). The nodes are a layer above this package: the caller passes their
``main(argv)`` functions in (``hop_ros.cli`` does), and every argument after ``play``/``record``
goes to them untouched, options and ``--help`` included. ``python -m hop_ros.bag.cli …`` runs
info and recover standalone.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from hop_ros.bag.errors import BagError


def _guard(handler: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    def run(args: argparse.Namespace) -> int:
        try:
            return handler(args)
        except BagError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
    return run


def _info(args: argparse.Namespace) -> int:
    from hop_ros.bag.info import bag_info, format_info
    info = bag_info(args.bag, allow_truncated=args.allow_truncated)
    print(format_info(info))
    return 0


def _recover(args: argparse.Namespace) -> int:
    from hop_ros.bag.recover import recover_bag
    report = recover_bag(args.bag)
    print('\n'.join(report.lines()))
    return 0


NodeMain = Callable[[Sequence[str]], int]
# A prefix no argument starts with: the pass-through verbs see every option as a plain word,
# so `bag record -o DIR --help` reaches the recorder instead of argparse.
_NO_OPTIONS = '\x00'


def _pass_through(verbs, name: str, main: NodeMain, help_text: str) -> None:
    verb = verbs.add_parser(name, help=help_text, add_help=False, prefix_chars=_NO_OPTIONS)
    verb.add_argument('args', nargs=argparse.REMAINDER)
    verb.set_defaults(func=_guard(lambda args: main([name, *args.args])))


def register(subparsers, *, play: NodeMain | None = None,
             record: NodeMain | None = None) -> argparse.ArgumentParser:
    """Add ``bag info|recover`` (and ``play``/``record`` when their node mains are given)."""
    bag = subparsers.add_parser('bag', help='inspect, recover, play and record rosbag2 MCAP bags',
                                description='rosbag2-compatible MCAP bags')
    verbs = bag.add_subparsers(dest='bag_command', metavar='COMMAND', required=True)
    info = verbs.add_parser('info', help='topics, types, counts and duration of a bag')
    info.add_argument('bag', metavar='DIR', help='bag directory (or one .mcap file)')
    info.add_argument('--allow-truncated', action='store_true',
                      help='show the readable prefix of files a killed recorder left unfinished')
    info.set_defaults(func=_guard(_info))
    recover = verbs.add_parser(
        'recover', help='rebuild index and metadata.yaml of a bag whose recorder was killed',
        description='Copies the readable prefix of each unfinished .mcap into '
                    '<name>.recovered.mcap beside it and rewrites metadata.yaml; '
                    'original files are never modified.')
    recover.add_argument('bag', metavar='DIR', help='bag directory')
    recover.set_defaults(func=_guard(_recover))
    if play is not None:
        _pass_through(verbs, 'play', play, 'replay a bag (the player node\'s arguments)')
    if record is not None:
        _pass_through(verbs, 'record', record, 'record topics (the recorder node\'s arguments)')
    return bag


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='python -m hop_ros.bag.cli')
    subparsers = parser.add_subparsers(dest='command', required=True)
    register(subparsers)
    # Standalone, the 'bag' word is optional: `python -m hop_ros.bag.cli info DIR` works.
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in ('bag', '-h', '--help'):
        argv.insert(0, 'bag')
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == '__main__':
    sys.exit(main())
