"""Launch one finger of prosthesis_stack on a full ROS 2 Jazzy install (launch / launch_ros).

    ros2 launch prosthesis_stack prosthesis.launch.py namespace:=/finger mode:=lockstep

The same graph as ``prosthesis bringup`` (which is what this machine, without launch_ros, uses). Parameters come
from the shipped presets in share/prosthesis_stack/config plus an optional ``params_file``. Discovery stays on
loopback unless ROS_AUTOMATIC_DISCOVERY_RANGE is set in the environment.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = "prosthesis_stack"
PLANT = ("stepper_driver", "brake", "phalanx_dynamics", "force_sensor")
CONTROLLER = "grasp_controller"
PRESETS = ("finger.yaml", "motor_nema17_17hs4401.yaml", "brake.yaml", "sensor.yaml", "grasp.yaml")


def _nodes(context, *args, **kwargs):
    namespace = "/" + LaunchConfiguration("namespace").perform(context).strip("/")
    mode = LaunchConfiguration("mode").perform(context)
    extra = LaunchConfiguration("params_file").perform(context)
    with_controller = LaunchConfiguration("controller").perform(context).lower() == "true"
    config = os.path.join(get_package_share_directory(PACKAGE), "config")
    params = [os.path.join(config, name) for name in PRESETS] + ([extra] if extra else [])
    wiring = {"mode": mode, "use_sim_time": mode == "lockstep"}
    names = [*PLANT, CONTROLLER] if with_controller else list(PLANT)
    actions = []
    for name in names:
        node_params = [*params, wiring]
        if name == "stepper_driver":
            node_params.append({"wait_for_command": with_controller and mode == "lockstep"})
        actions.append(Node(package=PACKAGE, executable=name, namespace=namespace, parameters=node_params,
                            output="screen"))
    if mode == "lockstep":
        participants = [f"{namespace}/{n}" for n in names]
        actions.append(Node(package=PACKAGE, executable="sim_clock", parameters=[{"participants": participants}],
                            output="screen"))
    return actions


def generate_launch_description():
    return LaunchDescription([
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE",
                               os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")),
        DeclareLaunchArgument("namespace", default_value="/finger"),
        DeclareLaunchArgument("mode", default_value="lockstep", description="lockstep or realtime"),
        DeclareLaunchArgument("params_file", default_value="", description="extra ROS params-file"),
        DeclareLaunchArgument("controller", default_value="true", description="start grasp_controller"),
        OpaqueFunction(function=_nodes),
    ])
