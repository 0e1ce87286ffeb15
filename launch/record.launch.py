"""One finger (or a hand) recorded into a bag: prosthesis.launch.py with the required record:=BAG.

    ros2 launch prosthesis_stack record.launch.py record:=runs/my_bag [storage:=sqlite3] [...]

In lockstep the recorder joins the handshake, so the bag holds every step; Ctrl-C closes the bag.
"""

import os

from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource

from launch import LaunchDescription


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("record", description="bag directory to create (it must not exist)"),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(
            os.path.join(os.path.dirname(__file__), "prosthesis.launch.py"))),
    ])
