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

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['tests', 'tests.*', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/patterns', glob('config/patterns/*.yaml')),
        ('share/' + package_name + '/msg_docs', glob('msg_docs/*.md')),
    ],
    package_data={'hop_ros': ['py.typed']},
    install_requires=['setuptools', 'numpy', 'scipy', 'PyYAML'],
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
