"""The package as ROS sees it: colcon build, the venv's ament index, package.xml, pins, licence.

``ros2 run hop_ros <exe>`` runs ``get_package_prefix('hop_ros')/lib/hop_ros/<exe>``. The colcon
tests build a copy of the source into a temporary workspace (the checkout is never written to),
check that path for every node, and start one installed executable; the ament_develop tests check
the same layout for the editable install of scripts/setup.sh. package.xml must name every ROS
package the code uses, each pinned for both distros; requirements.txt (Kilted) and
requirements-jazzy.txt pin exactly and differ only in ROS 2.
"""

from __future__ import annotations

import ast
import importlib.util
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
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


# --- the editable install in the venv's ament index (scripts/setup.sh) -------------------------

def load_ament_develop():
    spec = importlib.util.spec_from_file_location('ament_develop',
                                                  ROOT / 'scripts' / 'ament_develop.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def console_scripts() -> list[str]:
    return ['hop-ros', *node_executables()]


def test_ament_develop_links_what_ros2_run_and_ament_read(tmp_path):
    ament_develop = load_ament_develop()
    prefix = tmp_path / 'prefix'
    (prefix / 'bin').mkdir(parents=True)
    for name in console_scripts():   # what pip install -e writes
        (prefix / 'bin' / name).write_text('#!/bin/sh\n')
        (prefix / 'bin' / name).chmod(0o755)
    stale = prefix / 'lib' / 'hop_ros' / 'gone'   # an executable setup.py no longer lists
    stale.parent.mkdir(parents=True)
    stale.write_text('')

    ament_develop.develop(prefix)
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'hop_ros'
    assert marker.resolve() == ROOT / 'resource' / 'hop_ros'
    share = prefix / 'share' / 'hop_ros'
    # Links into the working tree: an edit of a config file needs no reinstall.
    for path in ('package.xml', 'LICENSE', 'config/actuator.yaml',
                 'config/patterns/hill_hill.yaml', 'msg_docs/hopper_state.md'):
        assert (share / path).resolve() == ROOT / path, path
    def files(root):
        return {p.relative_to(root) for p in root.rglob('*.yaml')}
    assert files(share / 'config' / 'patterns') == files(ROOT / 'config' / 'patterns')
    lib = prefix / 'lib' / 'hop_ros'
    assert sorted(p.name for p in lib.iterdir()) == sorted(console_scripts())
    for name in console_scripts():
        assert (lib / name).resolve() == (prefix / 'bin' / name).resolve()
        assert os.access(lib / name, os.X_OK)

    ament_develop.develop(prefix)   # again: the same links, nothing doubled
    assert sorted(p.name for p in lib.iterdir()) == sorted(console_scripts())


def test_ament_develop_refuses_a_prefix_without_the_editable_install(tmp_path):
    ament_develop = load_ament_develop()
    with pytest.raises(SystemExit, match='pip install -e'):
        ament_develop.develop(tmp_path)


@pytest.mark.skipif(not (Path(sys.prefix) / '.hop_ros-installed').is_file(),
                    reason='this Python is not a venv made by scripts/setup.sh')
def test_setup_venv_has_hop_ros_in_its_ament_index(monkeypatch):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    monkeypatch.setenv('AMENT_PREFIX_PATH', sys.prefix)
    assert get_package_prefix('hop_ros') == sys.prefix
    assert Path(get_package_share_directory('hop_ros'), 'config', 'simulator.yaml').resolve() \
        == ROOT / 'config' / 'simulator.yaml'
    for name in node_executables():
        exe = Path(sys.prefix) / 'lib' / 'hop_ros' / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    # The wheels' own packages are found through the same prefix.
    assert get_package_prefix('sensor_msgs') == sys.prefix


# --- package.xml, requirements, licence ---------------------------------------------------------

REQUIREMENTS = {'kilted': ROOT / 'requirements.txt', 'jazzy': ROOT / 'requirements-jazzy.txt'}
PIN = re.compile(r'([A-Za-z0-9][A-Za-z0-9._-]*)(\[[A-Za-z0-9,_-]+\])?==([A-Za-z0-9.+!-]+)')


def read_pins(path: Path) -> dict[str, str]:
    """{normalised name: version} of a requirements file; every entry must be an exact pin."""
    pins = {}
    for number, raw in enumerate(path.read_text(encoding='utf-8').splitlines(), 1):
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        match = PIN.fullmatch(line)
        assert match, f'{path.name}:{number}: {raw!r} is not an exact pin name==version'
        name = re.sub(r'[-_.]+', '-', match.group(1)).lower()
        assert name not in pins, f'{path.name}:{number}: {name} pinned twice'
        pins[name] = match.group(3)
    return pins


def ros_pins(pins: dict[str, str]) -> dict[str, str]:
    return {name: version for name, version in pins.items() if name.startswith('ros-')}


def test_requirements_pin_exactly_and_differ_only_in_ros():
    kilted, jazzy = (read_pins(REQUIREMENTS[d]) for d in ('kilted', 'jazzy'))
    other = {name: v for name, v in kilted.items() if name not in ros_pins(kilted)}
    assert other == {name: v for name, v in jazzy.items() if name not in ros_pins(jazzy)}
    # One distro per file: Kilted is rclpy 9.1, Jazzy 7.1 (its ros-jazzy-* meta-packages pull
    # the distro-neutral ros-* names, which are pinned too).
    assert kilted['ros-rclpy'].startswith('9.1.') and not any(
        n.startswith('ros-jazzy-') for n in kilted)
    assert jazzy['ros-jazzy-rclpy'] == '7.1.6' and jazzy['ros-rclpy'] == '7.1.6'
    assert '[fastrtps]' in REQUIREMENTS['jazzy'].read_text(encoding='utf-8')


def imported_modules() -> set[str]:
    """Top-level modules imported by hop_ros, plus packages named in 'pkg/msg/Type' strings."""
    names = set()
    for path in (ROOT / 'hop_ros').rglob('*.py'):
        text = path.read_text(encoding='utf-8')
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Import):
                names.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names.add(node.module.split('.')[0])
        names.update(re.findall(r"""['"]([a-z][a-z0-9_]*)/(?:msg|srv|action)/[A-Z]\w*['"]""",
                                text))
    return names


def exec_depends() -> set[str]:
    root = ET.parse(ROOT / 'package.xml').getroot()
    return {e.text.strip() for e in root.findall('exec_depend')}


def test_package_xml_names_every_ros_package_the_code_uses(monkeypatch):
    from ament_index_python.packages import get_packages_with_prefixes

    parts = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(parts + [sys.prefix]))
    ament = set(get_packages_with_prefixes())
    assert {'rclpy', 'std_msgs', 'sensor_msgs'} <= ament, 'no ament index to check against'
    used = {name for name in imported_modules() if name in ament} - {'hop_ros'}
    assert {'rclpy', 'sensor_msgs', 'std_srvs'} <= used   # the scan sees the code
    assert used <= exec_depends(), f'missing exec_depend: {sorted(used - exec_depends())}'


def test_every_ros_exec_depend_is_pinned_for_both_distros():
    ament_names = {d for d in exec_depends() if not d.startswith('python3-') and '-' not in d}
    assert {'rclpy', 'diagnostic_msgs', 'visualization_msgs'} <= ament_names
    for path in REQUIREMENTS.values():
        pins = read_pins(path)
        # ros-<pkg> in either file is that file's distro (the rclpy check above); Jazzy's
        # top-level wheels are the ros-jazzy-<pkg> meta-packages.
        wheels = {d: d.replace('_', '-') for d in ament_names}
        missing = sorted(d for d, w in wheels.items()
                         if f'ros-{w}' not in pins and f'ros-jazzy-{w}' not in pins)
        assert not missing, f'{path.name} pins no wheel for {missing}'


def test_licence_is_apache_2_everywhere():
    text = (ROOT / 'LICENSE').read_text(encoding='utf-8')
    assert 'Apache License' in text and 'Version 2.0, January 2004' in text
    assert 'END OF TERMS AND CONDITIONS' in text
    root = ET.parse(ROOT / 'package.xml').getroot()
    licence = root.find('license')
    assert licence.text.strip() == 'Apache-2.0' and licence.get('file') == 'LICENSE'
    assert "license='Apache-2.0'" in (ROOT / 'setup.py').read_text(encoding='utf-8')
