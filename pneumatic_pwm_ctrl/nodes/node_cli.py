"""
The command line of a node process: the node kinds by name, --help, the ROS arguments.

:data:`NODE_FACTORIES` names every node kind's class (imported on use);
:func:`parse_cli` prints --help with the node's parameter table and the docs,
takes the process options (nodes/process_options.py) and checks the ROS arguments
before rcl sees them; :func:`warn_unknown_overrides` names a parameter override that
matches nothing.
"""

import argparse
import os
import sys

from .process_options import add_process_options


#: Node kind -> 'module:factory' below pneumatic_pwm_ctrl.nodes (imported on use, so a
#: process imports only the nodes it hosts).
NODE_FACTORIES = {
    'plant_sim': 'plant_sim:PlantSim',
    'valve_driver': 'valve_driver:make_node',
    'position_controller': 'position_controller:PositionController',
    'force_controller': 'force_controller:ForceControllerNode',
    'pwm_scheduler': 'pwm_scheduler:PwmSchedulerNode',
    'reference_generator': 'reference_generator:ReferenceGenerator',
    'teleop_coordinator': 'teleop_coordinator:TeleopCoordinator',
    'operator_sim': 'operator_sim:OperatorSim',
    'bag_recorder': 'bag_recorder:BagRecorder',
    'sensor_driver': 'sensor_driver:SensorDriver',
    'rig_clock': 'rig_clock:RigClock',
}


def node_factory(kind):
    """Return the class (or factory) of node kind ``kind``."""
    import importlib
    try:
        module, name = NODE_FACTORIES[kind].split(':')
    except KeyError:
        raise ValueError(f'unknown node kind {kind!r}: one of {", ".join(NODE_FACTORIES)}')
    return getattr(importlib.import_module(f'{__package__}.{module}'), name)


def _docs_dir():
    """Return the installed docs/ directory (share/pneumatic_pwm_ctrl/docs) or a hint."""
    try:
        from ament_index_python.packages import get_package_share_directory
        share = get_package_share_directory('pneumatic_pwm_ctrl')
    except (ImportError, LookupError, ValueError):
        return '<install prefix>/share/pneumatic_pwm_ctrl/docs'
    return os.path.join(share, 'docs')


def help_epilog(kind):
    """Return the --help epilog of node kind ``kind``: its parameter table and the docs."""
    from . import param_table
    from ..core.loop import graph
    docs = _docs_dir()
    text = ''
    if kind in graph.NODES:
        text = param_table.help_text(kind) + '\n\n'
    return (f'{text}topics, QoS and the parameter tables of every node:\n'
            f'  {os.path.join(docs, "GRAPH.md")}\n'
            f'messages, faults and diagnostics:\n  {os.path.join(docs, "INTERFACES.md")}')


def cli_error(prog, reason):
    """Print ``prog: error: reason`` (one line) and exit with status 2, like argparse."""
    print(f'{prog}: error: {reason}', file=sys.stderr, flush=True)
    raise SystemExit(2)


def parse_cli(prog, description, argv=None, kind=None, positional=None):
    """
    Handle --help, the process options, and check the ROS arguments.

    Return (argv for rclpy.init, options).  ``kind`` (default ``prog``) names the node
    in core.loop.graph.NODES whose parameters --help lists.  A params file that is missing
    or not YAML, or a malformed ``-p``, ends the process here with one line and
    status 2 (rcl would raise with a C-source trailer).
    """
    from rclpy.utilities import remove_ros_args

    from .ros_args import check_ros_args, rcl_error_line
    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(
        prog=prog, description=description, epilog=help_epilog(kind or prog),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    if positional:
        parser.add_argument(*positional[0], **positional[1])
    add_process_options(parser)
    reason = check_ros_args(argv)
    if reason:
        if '-h' in argv[1:] or '--help' in argv[1:]:
            parser.print_help()
            raise SystemExit(0)
        cli_error(prog, reason)
    try:
        rest = remove_ros_args(argv)[1:]
    except RuntimeError as exc:     # RCLInvalidROSArgsError: what check_ros_args missed
        cli_error(prog, rcl_error_line(exc))
    opts, _ = parser.parse_known_args(rest)
    return argv, opts


def warn_unknown_overrides(node, argv, kind):
    """Log one warning per parameter override of argv that matches no declared parameter."""
    from .ros_args import override_sources, unknown_overrides
    from ..core.loop import graph
    overrides = getattr(node, '_parameter_overrides', None)  # rclpy keeps unused ones here
    if not overrides:
        return []
    declared = {n for n in overrides if node.has_parameter(n)}
    explicit, specific = override_sources(argv, node.get_name(), node.get_fully_qualified_name())
    known = set()
    for other in graph.NODES:
        known.update(graph.node_param_names(other))
    names = unknown_overrides(overrides, declared, explicit, specific, known)
    for name in names:
        node.get_logger().warning(
            f'parameter override {name!r} matches no parameter of this node '
            f'({kind}): ignored (a typo? --help lists the parameters)')
    return names
