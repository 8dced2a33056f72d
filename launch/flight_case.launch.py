"""Fly one flight case with a full ROS 2 install: plant, controller, recorder and the live scene.

    ros2 launch adaptive_smc flight_case.launch.py case:=case3_wall_adaptive
    ros2 launch adaptive_smc flight_case.launch.py case:=/path/to/my_case.yaml

Arguments: ``case`` (a params file, or the bare name of a shipped one in the package's
``share/adaptive_smc/config/``; default: case 3 — anything else stops the launch with one line
naming what is allowed, instead of running the nodes on their built-in defaults), ``bag``
(recorder output directory), ``sim`` (``true``: the plant publishes /clock and runs in lockstep
with the controller, every node on sim time; ``false``: wall clock). The same as
``adaptive-smc fly`` without the analysis step; analyse afterwards with
``adaptive-smc analyze <bag> --out <dir>``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from adaptive_smc.resources import config_dir, resolve_params_file


def _nodes(context) -> list[Node]:
    case = str(resolve_params_file("case", LaunchConfiguration("case").perform(context),
                                   config_dir()))
    sim = LaunchConfiguration("sim")
    bag = LaunchConfiguration("bag")
    sim_time = {"use_sim_time": sim}
    return [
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
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("case", default_value="case3_wall_adaptive",
                              description="flight-case params file, or a shipped case's name "
                                          "(case1_open_nonadaptive, case2_wall_nonadaptive, "
                                          "case3_wall_adaptive)"),
        DeclareLaunchArgument("bag", default_value="bags/flight",
                              description="recorder output directory"),
        DeclareLaunchArgument("sim", default_value="true",
                              description="sim time + lockstep (true) or wall clock (false)"),
        OpaqueFunction(function=_nodes),
    ])
