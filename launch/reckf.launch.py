"""Both estimators with their commented configs, optionally for a fixture bag.

    ros2 launch reckf_ros reckf.launch.py
    ros2 launch reckf_ros reckf.launch.py params_file:=/path/to/vehicle.yaml
    ros2 launch reckf_ros reckf.launch.py joint_states:=/joint_states use_sim_time:=true

``params_file`` (a standard ros__parameters file with mass_node and cg_node
sections, e.g. a bag's params.yaml) is loaded after the package configs, so it
overrides them. ``joint_states`` remaps both JointState inputs onto one topic
(ros2_control's joint_state_broadcaster); leave it empty for separate
``wheel_torque``/``wheel_speed`` topics.

A ``params_file`` that does not exist stops the launch before any node starts
(launch_ros itself only warns and starts the nodes on the package configs). A
node that exits, e.g. one that refuses its parameters at start, shuts the whole
launch down, so cg_node never runs on without mass_node.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _shutdown_when_exits(node, name):
    """On ``name``'s exit, whatever its code, the whole launch shuts down."""
    def on_exit(event, context):
        return [EmitEvent(event=Shutdown(
            reason=f'{name} exited with code {event.returncode}: stopping the launch'))]
    return RegisterEventHandler(OnProcessExit(target_action=node, on_exit=on_exit))


def _nodes(context):
    share = get_package_share_directory('reckf_ros')
    extra = LaunchConfiguration('params_file').perform(context)
    if extra and not os.path.isfile(extra):
        # launch reports the exception and exits non-zero, before any node starts
        raise RuntimeError(f'params_file:={extra}: no such file')
    joint_states = LaunchConfiguration('joint_states').perform(context)
    sim_time = LaunchConfiguration('use_sim_time').perform(context).lower() == 'true'
    remaps = ([('wheel_torque', joint_states), ('wheel_speed', joint_states)]
              if joint_states else [])
    actions = []
    for name in ('mass_node', 'cg_node'):
        params = [os.path.join(share, 'config', f'{name}.yaml')]
        if extra:
            params.append(extra)
        params.append({'use_sim_time': sim_time})
        node = Node(package='reckf_ros', executable=name, name=name,
                    parameters=params, remappings=remaps, output='screen')
        actions += [_shutdown_when_exits(node, name), node]   # the handler before the start
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value='',
                              description='vehicle params file (overrides the package configs)'),
        DeclareLaunchArgument('joint_states', default_value='',
                              description='one JointState topic with velocity and effort'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock (e.g. play_bag --clock)'),
        OpaqueFunction(function=_nodes),
    ])
