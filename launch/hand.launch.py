"""A hand: ``fingers`` fingers of prosthesis_stack in /finger1 ... /fingerN (prosthesis.launch.py, fingers:=5).

    ros2 launch prosthesis_stack hand.launch.py [fingers:=5] [namespace:=/finger] [...]   (--show-args: all)
"""

import os

from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource

from launch import LaunchDescription


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("fingers", default_value="5", description="number of fingers of the hand"),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(
            os.path.join(os.path.dirname(__file__), "prosthesis.launch.py"))),
    ])
