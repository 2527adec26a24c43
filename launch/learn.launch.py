"""ros2 launch aibo_gait_ros learn.launch.py [robot:=ers7] [max_evaluations:=200] [robots:=1] ...

Starts the same nodes with the same parameters as ``aibo-gait learn``: both take their options
from ``aibo_gait_ros.learn.options.LearnOptions`` (the launch arguments are its fields, with the
same names and defaults) and build the graph with ``aibo_gait_ros.learn.graph.build_graph``.
For users with a full ROS 2 installation; the launch package is not on PyPI, so
``aibo-gait learn`` starts the graph itself.
"""
from __future__ import annotations

from aibo_gait_ros.learn.graph import NodeSpec, build_graph, graph_part
from aibo_gait_ros.learn.options import from_launch, launch_arguments


def node_kwargs(spec: NodeSpec) -> dict:
    """The keyword arguments of launch_ros.actions.Node for one node of the graph."""
    return {
        'package': 'aibo_gait_ros', 'executable': spec.executable,
        'namespace': spec.namespace or '', 'name': spec.executable,
        'parameters': [dict(spec.parameters)], 'remappings': list(spec.remappings),
        'output': 'screen',
    }


def generate_launch_description():
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    arguments = launch_arguments()

    def make_nodes(context):
        values = {a: LaunchConfiguration(a).perform(context) for a in arguments}
        opts = from_launch(values)
        # part:=robots on a robot machine beside `aibo-gait learn --part manager` elsewhere
        return [Node(**node_kwargs(s)) for s in graph_part(build_graph(opts), opts)]

    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default) for name, default in arguments.items()]
        + [OpaqueFunction(function=make_nodes)])
