import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'hop_ros'

# Node executables: installed to lib/hop_ros (setup.cfg) so `ros2 run hop_ros <name>` finds them.
NODES = {
    'simulator': 'hop_ros.nodes.simulator:main',
    'actuator': 'hop_ros.nodes.actuator:main',
    'activation_pattern': 'hop_ros.nodes.activation_pattern:main',
    'analysis': 'hop_ros.nodes.analysis:main',
    'recorder': 'hop_ros.nodes.recorder:main',
    'player': 'hop_ros.nodes.player:main',
    'visualizer': 'hop_ros.nodes.visualizer:main',
    'bridge': 'hop_ros.nodes.bridge:main',
}


def share_tree(folder):
    """data_files entries installing every file under ``folder`` to share/hop_ros/<same path>."""
    entries = []
    for path in sorted({os.path.dirname(f) for f in glob(f'{folder}/**/*', recursive=True)
                        if os.path.isfile(f)}):
        files = sorted(f for f in glob(f'{path}/*') if os.path.isfile(f))
        entries.append((f'share/{package_name}/{path}', files))
    return entries


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['tests', 'tests.*', 'bench']),
    # What ament needs: the package marker in the index, package.xml in share/hop_ros, and the
    # data the nodes load at run time (config/, msg_docs/) beside it.
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'LICENSE']),
        *share_tree('config'),
        *share_tree('msg_docs'),
    ],
    package_data={'hop_ros': ['py.typed']},
    # Unpinned here; requirements.txt / requirements-jazzy.txt pin them (and ROS 2 itself).
    install_requires=['setuptools', 'numpy', 'scipy', 'PyYAML', 'numba', 'mcap',
                      'mcap-ros2-support', 'tqdm', 'matplotlib'],
    zip_safe=True,
    maintainer='hop_ros developers',
    maintainer_email='hop_ros@example.org',
    description='Hopping with an inverse Hill-type muscle: model core and ROS 2 nodes.',
    license='Apache-2.0',
    python_requires='>=3.11',
    entry_points={
        'console_scripts': ['hop-ros = hop_ros.cli:main']
        + [f'{name} = {target}' for name, target in NODES.items()],
    },
)
