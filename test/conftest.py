"""
Shared fixtures and settings: ``ros``, test order, the hypothesis profile.

``ros`` is an rclpy context for in-process node tests; hypothesis runs without a
per-example deadline.

Own domain id (pick_domain_id) and localhost discovery, so in-process nodes never
meet another run's graph; shut down at the end of the module.  The fast set runs
first: the modules that start graphs of processes or build installs come last.
"""

import os

from harness import pick_domain_id
from hypothesis import settings
import pytest

# No per-example deadline: the first call of a kernel compiles it (seconds on a cold
# numba cache, as on a fresh clone), and wall-clock limits are noise on this machine.
settings.register_profile('pneumatic', deadline=None)
settings.load_profile('pneumatic')


@pytest.fixture(scope='module')
def ros():
    """Initialise rclpy for the module's in-process nodes (never spun)."""
    import rclpy
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    rclpy.init(domain_id=pick_domain_id())
    yield
    rclpy.try_shutdown()


#: Modules that start graphs of node processes or build installs: they run last.
HEAVY = ('test_install_layout', 'test_graph_', 'test_bag_clock', 'test_faults_graph',
         'test_node_cli', 'test_nodes_sensor_driver')


def pytest_collection_modifyitems(session, config, items):
    """Run the unit tests and properties first, the graph runs after them."""
    def heavy(item):
        return any(item.module.__name__.startswith(h) for h in HEAVY)
    items.sort(key=heavy)
