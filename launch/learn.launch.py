"""ros2 launch aibo_gait_ros learn.launch.py [robot:=ers7] [scenario:=forward] [optimizer:=paper]
[evaluations:=200] [robots:=1] [realtime:=false] [out:=results/learn] [seed:=0]
[restart_every:=4] [field:=false] [executor:=events] [fitness_odometry:=swing]

Starts the same nodes with the same parameters as ``aibo-gait learn`` (both build them from
``aibo_gait_ros.graph.build_graph``). For users with a full ROS 2 installation; the launch
package is not on PyPI, so ``aibo-gait learn`` starts the graph itself.
"""
from __future__ import annotations

from aibo_gait_ros.graph import LearnOptions, NodeSpec, build_graph

def _flag(text: str) -> bool:
    return str(text).lower() in ('1', 'true', 'yes')


ARGUMENTS = {                       # launch argument -> (LearnOptions field, type)
    'robot': ('robot', str), 'scenario': ('scenario', str), 'optimizer': ('optimizer', str),
    'evaluations': ('evaluations', int), 'robots': ('robots', int),
    'realtime': ('realtime', _flag),
    'executor': ('executor', str), 'fitness_odometry': ('fitness_odometry', str),
    'field': ('field_protocol', _flag),
    'out': ('out_dir', str), 'seed': ('seed', int), 'restart_every': ('restart_every', int),
}


def options_from(values: dict[str, str]) -> LearnOptions:
    """LearnOptions from launch-argument strings (defaults for those not given)."""
    kw = {field: conv(values[arg]) for arg, (field, conv) in ARGUMENTS.items() if arg in values}
    return LearnOptions(**kw)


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

    defaults = LearnOptions()

    def make_nodes(context):
        values = {a: LaunchConfiguration(a).perform(context) for a in ARGUMENTS}
        return [Node(**node_kwargs(s)) for s in build_graph(options_from(values))]

    args = [DeclareLaunchArgument(a, default_value=str(getattr(defaults, f)).lower()
                                  if isinstance(getattr(defaults, f), bool)
                                  else str(getattr(defaults, f)))
            for a, (f, _conv) in ARGUMENTS.items()]
    return LaunchDescription(args + [OpaqueFunction(function=make_nodes)])
