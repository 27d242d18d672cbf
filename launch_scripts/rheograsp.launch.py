"""ROS 2 launch file for users with a ROS 2 install (Jazzy):

    ros2 launch launch_scripts/rheograsp.launch.py namespace:=/left config:=config/node.toml

Runs the `rheograsp node` binary (argument `rheograsp`, default: on PATH) with
the given config and namespace. The node honours ROS_DOMAIN_ID,
ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_LOCALHOST_ONLY from the environment the
launch passes on. With a non-default RMW set `ros.service_mapping` in the
config: "cyclone" for rmw_cyclonedds_cpp, "enhanced" for rmw_fastrtps_cpp.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration

HERE = os.path.dirname(os.path.abspath(__file__))


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value=os.path.join(HERE, "..", "config", "node.toml"),
                              description="node configuration (TOML)"),
        DeclareLaunchArgument("namespace", default_value="/", description="ROS namespace of the node"),
        DeclareLaunchArgument("rheograsp", default_value="rheograsp", description="path of the rheograsp binary"),
        ExecuteProcess(
            cmd=[LaunchConfiguration("rheograsp"), "node",
                 "--config", LaunchConfiguration("config"),
                 "--namespace", LaunchConfiguration("namespace")],
            output="screen",
        ),
    ])
