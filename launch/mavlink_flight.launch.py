"""Fly a PX4 or ArduPilot vehicle (or its SITL) with a full ROS 2 install: controller + bridge.

    ros2 launch adaptive_smc mavlink_flight.launch.py params:=/path/to/sitl_ardupilot.yaml

Arguments: ``params`` (a params file with ``controller`` and ``mavlink_bridge`` sections;
default: the shipped ArduPilot SITL file, config/mavlink/sitl_ardupilot.yaml) and ``odom``
(the controller's odometry topic: ``vehicle/odom`` flies on the autopilot's own estimate, as in
SITL; ``odom`` on a mocap source). docs/mavlink.md has the SITL recipes.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    params = LaunchConfiguration("params")
    odom = LaunchConfiguration("odom")
    default_params = PathJoinSubstitution(
        [FindPackageShare("adaptive_smc"), "config", "mavlink", "sitl_ardupilot.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value=default_params,
                              description="params file with controller + mavlink_bridge"),
        DeclareLaunchArgument("odom", default_value="vehicle/odom",
                              description="the controller's odometry topic"),
        Node(package="adaptive_smc", executable="mavlink_bridge", name="mavlink_bridge",
             output="screen", parameters=[params]),
        Node(package="adaptive_smc", executable="controller", name="controller",
             output="screen", parameters=[params], remappings=[("odom", odom)]),
    ])
