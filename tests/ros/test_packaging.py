"""``colcon build`` of the package (colcon from pip) puts every node where ``ros2 run`` looks.

``ros2 run hop_ros <exe>`` runs ``get_package_prefix('hop_ros')/lib/hop_ros/<exe>``; this test
builds a copy of the source into a temporary workspace (the shared tree is never written to),
checks that path for every node, and starts one installed executable.
"""

from __future__ import annotations

import ast
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _suite_helpers import ROOT

BUILD_TIMEOUT = 180.0
# What the build needs; tests, bench, the venv and the git metadata stay behind.
SOURCE_ITEMS = ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'hop_ros', 'config',
                'msg_docs', 'README.md', 'LICENSE', 'requirements.txt')


def node_executables() -> list[str]:
    """The NODES of setup.py (read from the source, not imported: it calls setup())."""
    tree = ast.parse((ROOT / 'setup.py').read_text(encoding='utf-8'))
    for stmt in tree.body:
        if isinstance(stmt, ast.Assign) and any(getattr(t, 'id', '') == 'NODES'
                                                for t in stmt.targets):
            return sorted(ast.literal_eval(stmt.value))
    raise AssertionError('setup.py has no NODES mapping')


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory) -> Path:
    colcon = Path(sys.executable).with_name('colcon')
    if not colcon.exists():
        pytest.skip('colcon is not installed in this environment')
    ws = tmp_path_factory.mktemp('colcon_ws')
    src = ws / 'src' / 'hop_ros'
    src.mkdir(parents=True)
    for item in SOURCE_ITEMS:
        path = ROOT / item
        if path.is_dir():
            shutil.copytree(path, src / item,
                            ignore=shutil.ignore_patterns('__pycache__', '*.pyc', '*.nbi',
                                                          '*.nbc', '*.egg-info'))
        elif path.is_file():
            shutil.copy2(path, src / item)
    env = dict(os.environ)
    env.pop('COLCON_HOME', None)
    env['COLCON_HOME'] = str(ws / '.colcon')  # no user defaults/mixins leak into the build
    cmd = [str(colcon), '--log-base', str(ws / 'log'), 'build', '--base-paths', str(ws / 'src'),
           '--build-base', str(ws / 'build'), '--install-base', str(ws / 'install'),
           '--event-handlers', 'console_direct-']
    result = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True,
                            timeout=BUILD_TIMEOUT)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return ws / 'install'


def installed_env(install: Path) -> dict[str, str]:
    """What sourcing install/setup.bash gives, plus the venv in AMENT_PREFIX_PATH (ROS-NOTES)."""
    prefix = install / 'hop_ros'
    site = sorted(prefix.glob('lib/python3*/site-packages'))
    assert site, f'no site-packages under {prefix}'
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join([str(prefix), sys.prefix])
    env['PYTHONPATH'] = str(site[0])
    return env


def test_node_executables_sit_where_ros2_run_looks(colcon_install, monkeypatch):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    env = installed_env(colcon_install)
    monkeypatch.setenv('AMENT_PREFIX_PATH', env['AMENT_PREFIX_PATH'])
    prefix = Path(get_package_prefix('hop_ros'))
    assert prefix == colcon_install / 'hop_ros'
    names = node_executables()
    assert {'simulator', 'actuator', 'activation_pattern', 'analysis'} <= set(names)
    for name in names:
        exe = prefix / 'lib' / 'hop_ros' / name
        assert exe.is_file(), f'{exe} missing'
        assert os.access(exe, os.X_OK), f'{exe} is not executable'
    # The data the nodes load at run time is installed too.
    share = Path(get_package_share_directory('hop_ros'))
    assert (share / 'package.xml').is_file()
    assert (share / 'config' / 'analysis.yaml').is_file()
    assert sorted((share / 'config' / 'patterns').glob('*.yaml'))
    # The installed package (not the checkout) provides every node module.
    site = Path(env['PYTHONPATH'])
    for name in ('simulator', 'actuator', 'activation_pattern', 'analysis'):
        assert (site / 'hop_ros' / 'nodes' / f'{name}.py').is_file(), name


def test_installed_executable_starts_and_stops_cleanly(colcon_install, ros_domain, tmp_path):
    """The installed ``analysis`` runs from the install prefix and exits 0 on SIGINT."""
    from hop_ros import rosenv

    env = rosenv.ros_env(ros_domain, base=installed_env(colcon_install), override=True)
    exe = colcon_install / 'hop_ros' / 'lib' / 'hop_ros' / 'analysis'
    log = tmp_path / 'analysis.log'
    with open(log, 'wb') as fh:
        # cwd elsewhere, so the checkout cannot be imported by accident.
        proc = rosenv.start([str(exe), '--ros-args', '-p', 'min_pairs:=5'], env,
                            stdout=fh, stderr=subprocess.STDOUT, cwd=tmp_path)
    try:
        # Up means: the node's start-up line was logged (it then spins until SIGINT).
        deadline = time.monotonic() + 30.0
        ready = False
        while time.monotonic() < deadline and proc.poll() is None:
            text = log.read_bytes()
            if b'[analysis]: ready' in text:
                ready = True
                break
            time.sleep(0.1)
        assert ready and proc.poll() is None, log.read_text(errors='replace')
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0, log.read_text(errors='replace')
    finally:
        rosenv.stop(proc)
    assert 'Traceback' not in log.read_text(errors='replace')
    # And that environment imports the installed package, not the checkout.
    where = subprocess.run([sys.executable, '-c', 'import hop_ros.nodes.analysis as m; '
                            'print(m.__file__)'], env=env, cwd=tmp_path, capture_output=True,
                           text=True, timeout=60)
    assert where.stdout.strip().startswith(str(colcon_install)), where.stdout + where.stderr
