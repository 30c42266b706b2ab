"""
The running graph as the ros2 CLI shows it: nodes, topics, services, parameters.

Starts the single loop (realtime, own domain id; the default composition: the loop
and the recorder in one process, every message handed over) and lists it through
rclpy's graph API from a helper node (get_node_names_and_namespaces,
get_topic_names_and_types, get_service_names_and_types_by_node, and each node's
list_parameters service); the names and types must be those of docs/GRAPH.md, which is
generated from the same tables (checked up to date here too): a composed process shows
the same graph as one process per node.
"""

from pathlib import Path
import subprocess
import sys
import time

from harness import GraphRun
from pneumatic_pwm_ctrl.core.loop import graph as spec
import rclpy

REPO = Path(__file__).resolve().parents[1]
NS = '/actuator'
NODES = {f'{NS}/plant_sim': 'plant_sim', f'{NS}/reference_generator': 'reference_generator',
         f'{NS}/position_controller': 'position_controller',
         f'{NS}/pwm_scheduler': 'pwm_scheduler', '/bag_recorder': 'bag_recorder'}


def test_graph_doc_is_current():
    proc = subprocess.run([sys.executable, str(REPO / 'scripts' / 'gen_graph_doc.py'),
                           '--check'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


def _expected_topics():
    out = {}
    for fqn, kind in NODES.items():
        ns = fqn.rsplit('/', 1)[0]
        for t in spec.NODES[kind]['topics']:
            if t.when not in ('always', 'publish_state') or '<' in t.name:
                continue
            name = t.name if t.name.startswith('/') else f'{ns}/{t.name}'
            out[name] = t.type
    return out


def _list_graph(domain_id, timeout=90.0):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter_client import AsyncParameterClient
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        node = rclpy.create_node('_introspection', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + timeout
        names = set()
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.2)
            names = {f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()}
            topics = dict(node.get_topic_names_and_types())
            if set(NODES) <= names and set(_expected_topics()) <= set(topics):
                break
        services = {}
        for fqn in NODES:
            ns, _, name = fqn.rpartition('/')
            services[fqn] = dict(node.get_service_names_and_types_by_node(name, ns or '/'))
        params = {}
        for fqn in NODES:
            client = AsyncParameterClient(node, fqn)
            assert client.wait_for_services(timeout_sec=30.0), f'{fqn}: no parameter services'
            future = client.list_parameters()
            ex.spin_until_future_complete(future, timeout_sec=30.0)
            params[fqn] = sorted(future.result().result.names)
        node.destroy_node()
        return names, topics, params, services
    finally:
        rclpy.try_shutdown(context=ctx)


def test_running_graph_matches_graph_md(tmp_path):
    args = ['--clock', 'realtime', '--duration', '40', '--bag', str(tmp_path / 'bag')]
    with GraphRun(REPO, 'position_loop.sh', args) as run:
        names, topics, params, services = _list_graph(run.domain_id)
    # `ros2 node list`
    assert set(NODES) <= names, sorted(names)
    # `ros2 topic list -t`
    for name, msgtype in _expected_topics().items():
        assert name in topics, f'{name} missing from {sorted(topics)}'
        assert topics[name] == [msgtype], (name, topics[name])
    for name in ('/parameter_events', '/rosout'):
        assert name in topics
    # `ros2 param list <node>`
    for fqn, kind in NODES.items():
        assert params[fqn] == spec.node_param_names(kind), fqn
    # `ros2 service list -t`: every node's services, named and typed as GRAPH.md says
    for fqn, kind in NODES.items():
        want = {s.name.replace('~', fqn): [s.type] for s in spec.node_services(kind)}
        assert services[fqn] == want, (fqn, sorted(services[fqn]), sorted(want))
