"""Fly a PX4 or ArduPilot vehicle (or its SITL) with a full ROS 2 install: controller + bridge.

    ros2 launch adaptive_smc mavlink_flight.launch.py params:=sitl_px4
    ros2 launch adaptive_smc mavlink_flight.launch.py params:=/path/to/my_vehicle.yaml

Arguments: ``params`` (a params file with ``controller`` and ``mavlink_bridge`` sections, or
the bare name of a shipped one in ``share/adaptive_smc/config/mavlink/``; default:
``sitl_ardupilot`` — anything else stops the launch with one line naming what is allowed) and
``odom`` (the controller's odometry topic: ``vehicle/odom`` flies on the autopilot's own
estimate, as in SITL; ``odom`` on a mocap source). docs/mavlink.md has the SITL recipes.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from adaptive_smc.resources import config_dir, resolve_params_file


def _nodes(context) -> list[Node]:
    params = str(resolve_params_file("params", LaunchConfiguration("params").perform(context),
                                     config_dir() / "mavlink"))
    odom = LaunchConfiguration("odom")
    return [
        Node(package="adaptive_smc", executable="mavlink_bridge", name="mavlink_bridge",
             output="screen", parameters=[params]),
        Node(package="adaptive_smc", executable="controller", name="controller",
             output="screen", parameters=[params], remappings=[("odom", odom)]),
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value="sitl_ardupilot",
                              description="params file with controller + mavlink_bridge, or a "
                                          "shipped one's name (config/mavlink/*.yaml)"),
        DeclareLaunchArgument("odom", default_value="vehicle/odom",
                              description="the controller's odometry topic"),
        OpaqueFunction(function=_nodes),
    ])
