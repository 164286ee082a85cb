"""Put the editable hop_ros of this venv into the venv's ament index (what ``ros2 run`` reads).

``pip install -e .`` installs no data_files and puts the console scripts in ``bin/``, but
``ros2 run hop_ros <exe>`` runs ``<prefix>/lib/hop_ros/<exe>`` of the prefix whose
``share/ament_index/resource_index/packages/hop_ros`` it finds, and ``ros2 pkg`` and
``get_package_share_directory`` read ``<prefix>/share/hop_ros``. This links, as
``colcon build --symlink-install`` does, every data_files entry of setup.py to the working tree
and every console script of setup.py into ``lib/hop_ros`` (to pip's wrapper in ``bin/``), so
edits need no reinstall. Run with the venv's Python after ``pip install -e .`` (scripts/setup.sh
does); it replaces what it made before and touches nothing else.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'hop_ros'


def read_setup(root: Path):
    """setup.py's Distribution (data_files, entry_points), read as colcon reads it."""
    import setuptools  # noqa: F401 - its distutils, not the deprecated stdlib copy
    from distutils.core import run_setup

    cwd = os.getcwd()
    os.chdir(root)  # setup.py globs relative paths
    try:
        return run_setup(str(root / 'setup.py'), script_args=['--dry-run'], stop_after='init')
    finally:
        os.chdir(cwd)


def console_scripts(dist) -> list[str]:
    entries = (dist.entry_points or {}).get('console_scripts', [])
    return sorted(entry.split('=', 1)[0].strip() for entry in entries)


def link(target: Path, at: Path) -> None:
    at.parent.mkdir(parents=True, exist_ok=True)
    if at.is_symlink() or at.exists():
        at.unlink()
    at.symlink_to(target)


def develop(prefix: Path, root: Path = ROOT) -> list[Path]:
    """Create the links under ``prefix``; returns them."""
    dist = read_setup(root)
    made = []
    # What an earlier run made (a data file or a node may have gone since).
    for stale in (prefix / 'share' / PACKAGE, prefix / 'lib' / PACKAGE):
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale)
    for dest, sources in dist.data_files or []:
        for source in sources:
            src = (root / source).resolve()
            if not src.is_file():
                raise SystemExit(f'ament_develop: {source} (a data_files entry of setup.py) '
                                 f'is missing')
            at = prefix / dest / src.name
            link(src, at)
            made.append(at)
    for name in console_scripts(dist):
        wrapper = prefix / 'bin' / name
        if not wrapper.is_file():
            raise SystemExit(f'ament_develop: {wrapper} missing: run pip install -e . first')
        at = prefix / 'lib' / PACKAGE / name
        link(Path('..') / '..' / 'bin' / name, at)
        made.append(at)
    return made


def main() -> int:
    prefix = Path(sys.prefix)
    if sys.prefix == sys.base_prefix:
        print('ament_develop: run this with a virtual environment\'s Python (it writes into '
              'its prefix)', file=sys.stderr)
        return 2
    made = develop(prefix)
    print(f'setup: {PACKAGE} linked into the ament index of {prefix} ({len(made)} entries)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
