"""The plant alone (stepper_driver, brake, phalanx_dynamics, force_sensor, and sim_clock in lockstep), for your own
controller on motor/command, motor/enable and brake/command (docs/own_controller.md). prosthesis.launch.py with
controller:=false.

    ros2 launch prosthesis_stack plant.launch.py [mode:=realtime]                       free-running controller
    ros2 launch prosthesis_stack plant.launch.py participants:=/my_controller           lockstep participant
"""

import os

from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource

from launch import LaunchDescription


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("controller", default_value="false",
                              description="start grasp_controller too (true), or leave the plant to yours (false)"),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(
            os.path.join(os.path.dirname(__file__), "prosthesis.launch.py"))),
    ])
