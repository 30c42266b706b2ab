r"""
node_container: several of this package's nodes in one process, on one executor.

    ros2 run pneumatic_pwm_ctrl node_container /master/plant_sim /master/force_controller \
        /master/pwm_scheduler --ros-args --params-file run.yaml

Each positional argument is a fully qualified node name ``/NAMESPACE/KIND`` (KIND one
of the executables of this package; ``/KIND`` for the root namespace).  Every node
keeps its name, namespace, parameters, topics and services, so ``ros2 node list``,
``ros2 topic hz``, ``ros2 param set`` and the recorder see the same graph as with one
process per node.  Parameters come from ``--params-file`` files keyed by the fully
qualified node names (``/master/plant_sim: ros__parameters: ...``, or ``/**`` for
all); a ``-p NAME:=VALUE`` applies to every hosted node.  Do not pass ``-r __ns:=``:
it would move every node.

The process ends when a hosted node finishes (a plant after its duration) or on
SIGINT / SIGTERM.  rclpy has no component containers and these wheels have no
composition_interfaces, so ``ros2 component load`` does not apply: the set of nodes
is given at start.  The realtime options (--rt-priority, --cpus, --mlock, --gc) act
on the whole process.
"""

import sys

from .node_cli import node_factory, parse_cli
from .spin import spin_nodes


def parse_fqn(fqn):
    """Return (kind, namespace) of '/ns/kind' (namespace '/' for '/kind')."""
    if not fqn.startswith('/') or fqn.endswith('/'):
        raise ValueError(f'{fqn!r}: give a fully qualified node name /NAMESPACE/KIND')
    namespace, _, kind = fqn.rpartition('/')
    return kind, namespace or '/'


def main(argv=None):
    """Host the nodes named on the command line; exit with the first node error code."""
    argv, opts = parse_cli('node_container', __doc__.strip().splitlines()[0], argv,
                           kind='node_container',
                           positional=(('nodes',), {'nargs': '+', 'metavar': '/NS/KIND'}))
    try:
        specs = [parse_fqn(n) for n in opts.nodes]
        factories = [(node_factory(kind), ns, kind) for kind, ns in specs]
    except ValueError as exc:
        print(f'node_container: error: {exc}', file=sys.stderr)
        return 2
    return spin_nodes(factories, 'node_container', argv, opts)


if __name__ == '__main__':
    sys.exit(main())
