"""Fly one flight case with a full ROS 2 install: plant, controller, recorder and the live scene.

    ros2 launch adaptive_smc flight_case.launch.py case:=/path/to/case3_wall_adaptive.yaml

Arguments: ``case`` (the case's params file; default: the shipped case 3), ``bag`` (recorder
output directory), ``sim`` (``true``: the plant publishes /clock and runs in lockstep with the
controller, every node on sim time; ``false``: wall clock). The same as ``adaptive-smc fly``
without the analysis step; analyse afterwards with ``adaptive-smc analyze <bag> --out <dir>``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    case = LaunchConfiguration("case")
    bag = LaunchConfiguration("bag")
    sim = LaunchConfiguration("sim")
    default_case = PathJoinSubstitution(
        [FindPackageShare("adaptive_smc"), "config", "case3_wall_adaptive.yaml"])
    sim_time = {"use_sim_time": sim}
    return LaunchDescription([
        DeclareLaunchArgument("case", default_value=default_case,
                              description="flight-case params file (config/case*.yaml)"),
        DeclareLaunchArgument("bag", default_value="bags/flight",
                              description="recorder output directory"),
        DeclareLaunchArgument("sim", default_value="true",
                              description="sim time + lockstep (true) or wall clock (false)"),
        Node(package="adaptive_smc", executable="plant", name="plant", output="screen",
             parameters=[case, {"clock.mode": "sim", "lockstep": True}],
             condition=IfCondition(sim)),
        Node(package="adaptive_smc", executable="plant", name="plant", output="screen",
             parameters=[case, {"clock.mode": "wall"}], condition=UnlessCondition(sim)),
        Node(package="adaptive_smc", executable="controller", name="controller",
             output="screen", parameters=[case, sim_time]),
        Node(package="adaptive_smc", executable="recorder", name="recorder", output="screen",
             parameters=[case, sim_time, {"output": bag}]),
        Node(package="adaptive_smc", executable="scene", name="scene", output="screen",
             parameters=[case, sim_time]),  # markers and /tf for RViz / Foxglove, live
    ])
