"""ament_python package reckf_ros.

Runtime dependencies for ROS users are in package.xml (rosdep keys). For the
pip route (no ROS install: rclpy from PyPI wheels) they are declared once,
here, as extras: ``pip install -e .[ros,test]``.
"""
from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'reckf_ros'


def bag_data_files():
    """Every fixture bag directory, installed under share/reckf_ros/bags/."""
    files = []
    for bag in sorted(glob('bags/*/')):
        name = os.path.basename(os.path.normpath(bag))
        content = [f for f in glob(os.path.join(bag, '*')) if os.path.isfile(f)]
        files.append((os.path.join('share', package_name, 'bags', name), content))
    return files


CORE = ['numpy>=1.24', 'pyyaml>=6', 'rosbags>=0.10', 'matplotlib>=3.7', 'tqdm>=4.60']

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
        (os.path.join('share', package_name, 'launch'), glob('launch/*.launch.py')),
    ] + bag_data_files(),
    install_requires=['setuptools'],
    extras_require={
        # what ROS users get from their distribution, from PyPI instead
        'ros': CORE + ['ros-jazzy-rclpy[fastrtps]', 'ros-jazzy-common-interfaces'],
        'core': CORE,
        'test': ['pytest>=7', 'pytest-xdist>=3',      # scripts/test runs on every core
                 'hypothesis>=6', 'filterpy>=1.4', 'scipy>=1.10',
                 'colcon-core', 'colcon-ros', 'colcon-python-setup-py', 'wheel',
                 'distributed>=2024.1'],       # the fleet test starts a local cluster
        # estimate --scheduler ADDRESS: bags on a running Dask distributed cluster
        'fleet': ['distributed>=2024.1'],
    },
    zip_safe=True,
    maintainer='reckf_ros developers',
    maintainer_email='reckf_ros@example.com',
    description='Online mass and centre-of-gravity estimation (dual RECKF) for ROS 2',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'mass_node = reckf_ros.nodes.mass_node:main',
            'cg_node = reckf_ros.nodes.cg_node:main',
            'play_bag = reckf_ros.offline.play_bag:main',
            'simulate = reckf_ros.simulate:main',
            'evaluate = reckf_ros.offline.evaluate:main',
            'estimate = reckf_ros.offline.estimate:main',
        ],
    },
)
