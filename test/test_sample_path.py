"""
The sample path's parts without a graph.

The Fast DDS profile, the loop thread, the lockstep protocol run by hand-over, the
command guard's unnamed publishers.
"""

import threading
import time
import xml.etree.ElementTree as ET

from pneumatic_pwm_ctrl.core.loop.lockstep import LockstepPlant
from pneumatic_pwm_ctrl.nodes.command_guard import CommandSourceGuard, PENDING_GRACE, UNKNOWN
from pneumatic_pwm_ctrl.nodes.sample_path import dds_profile
from pneumatic_pwm_ctrl.nodes.sample_path.loop_thread import LoopThread
import pytest


# --- the Fast DDS profile ------------------------------------------------------------
def _properties(xml):
    root = ET.fromstring(xml)
    out = {}
    for elem in root.iter():
        if elem.tag.endswith('property'):
            name = next(c.text for c in elem if c.tag.endswith('name'))
            value = next(c.text for c in elem if c.tag.endswith('value'))
            out[name] = value
    return out


def _default_participants(xml):
    root = ET.fromstring(xml)
    return [e for e in root.iter() if e.tag.endswith('participant')
            and e.get('is_default_profile') == 'true']


def test_own_profile_sets_the_property_on_a_default_participant():
    xml = dds_profile.profile_xml()
    assert _properties(xml) == {dds_profile.PROPERTY: 'true'}
    assert len(_default_participants(xml)) == 1


USER_WITH_DEFAULT = f"""<?xml version="1.0"?>
<dds xmlns="{dds_profile.NS}"><profiles>
  <transport_descriptors><transport_descriptor><transport_id>udp</transport_id>
    <type>UDPv4</type></transport_descriptor></transport_descriptors>
  <participant profile_name="mine" is_default_profile="true"><rtps>
    <userTransports><transport_id>udp</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports>
    <propertiesPolicy><properties>
      <property><name>fastdds.other</name><value>1</value></property>
      <property><name>{dds_profile.PROPERTY}</name><value>false</value></property>
    </properties></propertiesPolicy>
  </rtps></participant>
</profiles></dds>"""


def test_a_users_profile_keeps_its_settings_and_gets_the_property():
    xml = dds_profile.profile_xml(USER_WITH_DEFAULT)
    props = _properties(xml)
    assert props == {'fastdds.other': '1', dds_profile.PROPERTY: 'true'}
    parts = _default_participants(xml)
    assert [p.get('profile_name') for p in parts] == ['mine']
    assert 'useBuiltinTransports' in xml and 'transport_descriptor' in xml


def test_a_users_profile_without_a_default_participant_gets_one():
    user = f'<profiles xmlns="{dds_profile.NS}"><participant profile_name="x"><rtps/>' \
           '</participant></profiles>'
    xml = dds_profile.profile_xml(user)
    parts = _default_participants(xml)
    assert len(parts) == 1 and parts[0].get('profile_name') == dds_profile.PROFILE
    assert _properties(xml) == {dds_profile.PROPERTY: 'true'}


@pytest.mark.parametrize('text', ['not xml <', '<html><body/></html>'])
def test_a_profile_that_is_not_fast_dds_xml_is_refused(text):
    with pytest.raises(ValueError):
        dds_profile.profile_xml(text)


def test_install_points_the_environment_at_a_file_and_restore_undoes_it(tmp_path):
    env = {'FASTRTPS_DEFAULT_PROFILES_FILE': str(tmp_path / 'mine.xml')}
    (tmp_path / 'mine.xml').write_text(USER_WITH_DEFAULT)
    path, note = dds_profile.install(env)
    assert env[dds_profile.ENV] == path != str(tmp_path / 'mine.xml')
    assert 'mine.xml' in note
    with open(path) as f:
        assert _properties(f.read())['fastdds.other'] == '1'
    dds_profile.restore(path, str(tmp_path / 'mine.xml'), env)
    assert env[dds_profile.ENV] == str(tmp_path / 'mine.xml')
    assert not (tmp_path / path).exists()


def test_another_rmw_gets_no_profile_and_no_hand_over():
    env = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    path, note = dds_profile.install(env)
    assert path is None and dds_profile.ENV not in env and 'over DDS' in note
    assert dds_profile.supported({}) and dds_profile.supported(
        {'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'})


# --- the loop thread -----------------------------------------------------------------
@pytest.fixture
def loop():
    lt = LoopThread(name='test_loop')
    lt.start()
    yield lt
    lt.stop()


def test_calls_run_on_the_loop_thread_in_order_and_return(loop):
    seen = []
    for i in range(50):
        loop.post(lambda i=i: seen.append((i, threading.get_ident())))
    assert loop.call(lambda: 7) == 7
    assert [i for i, _ in seen] == list(range(50))
    assert {t for _, t in seen} == {loop.ident} and loop.ident != threading.get_ident()


def test_an_error_in_a_call_reaches_the_caller(loop):
    def boom():
        raise KeyError('x')
    with pytest.raises(KeyError):
        loop.call(boom)
    assert loop.call(lambda: 'still serving') == 'still serving'


def test_wrapped_callbacks_keep_their_arity_and_wrap_once(loop):
    got = []
    w1 = loop.wrap(lambda m: got.append((m, threading.get_ident())), 1)
    w2 = loop.wrap(lambda a, b: (a, b, threading.get_ident()), 2)
    assert loop.wrap(w1, 1) is w1
    w1('msg')
    a, b, ident = w2(1, 2)
    assert got == [('msg', loop.ident)] and (a, b, ident) == (1, 2, loop.ident)


def test_ticks_keep_absolute_deadlines(loop):
    period = 0.005
    stamps = []
    t_add = time.monotonic_ns()             # the grid starts at or after this
    loop.call(loop.add_tick, period, lambda: stamps.append(time.monotonic_ns()))
    time.sleep(0.3)
    loop.call(loop.remove_tick, loop.ticks[0])
    n = len(stamps)
    assert 0.3 / period * 0.6 <= n <= 0.3 / period + 2
    # Absolute deadlines: the k-th tick is never earlier than the grid's start + k
    # periods (a late tick does not pull the later ones early; an overrun skips).
    # Measured from the grid, not from the first tick, which may itself be late.
    assert all(t >= t_add + k * period * 1e9 - 1e3 for k, t in enumerate(stamps))
    stats = loop.stats()
    assert stats['cycles'] == n and float(stats['cycle_exec_p99_us']) >= 0


def test_a_tick_that_overruns_skips_the_periods_it_missed(loop):
    period = 0.004
    calls = []

    def slow():
        calls.append(time.monotonic_ns())
        if len(calls) == 3:
            time.sleep(0.0105)      # past the next two deadlines and a half
    loop.call(loop.add_tick, period, slow)
    time.sleep(0.1)
    loop.call(loop.remove_tick, slow)
    assert loop.overruns >= 1 and loop.skipped >= 2
    gaps = [b - a for a, b in zip(calls, calls[1:])]
    assert max(gaps) >= 0.0115e9       # the skipped periods were not run late


def test_one_clock_per_process(loop):
    loop.call(loop.add_tick, 0.002, lambda: None)
    with pytest.raises(ValueError):
        loop.call(loop.add_tick, 0.004, lambda: None)


# --- the lockstep protocol when every message is a call -------------------------------
class HandOverPort:
    """A plant whose whole chain answers inside publish_sensors (one process)."""

    def __init__(self, plants=None, slice_samples=None):
        self.plant = None
        self.stepped = []
        self.published = []
        self.deferred = []
        self.slice = slice_samples
        self.n = 0

    def step(self, k, valves, f):
        self.stepped.append(k)

    def publish_clock(self, k):
        pass

    def publish_sensors(self, k):
        self.published.append(k)
        self.plant.on_valves((1, 0, 0, 1))     # the command comes back at once

    def publish_ready(self, k):
        pass

    def finish(self):
        pass

    def should_yield(self):
        self.n += 1
        return self.slice is not None and self.n % self.slice == 0

    def defer(self, fn):
        self.deferred.append(fn)


def test_a_run_by_hand_over_neither_recurses_nor_skips_a_sample():
    port = HandOverPort()
    plant = LockstepPlant(port, owner=True, n_total=20000)
    port.plant = plant
    plant.start()
    assert plant.done and plant.k == 20000
    assert port.published == list(range(20000)) and port.stepped == list(range(20000))


def test_a_long_run_in_one_process_yields_to_the_queue():
    port = HandOverPort(slice_samples=100)
    plant = LockstepPlant(port, owner=True, n_total=1000)
    port.plant = plant
    plant.start()
    runs = 0
    while port.deferred:
        port.deferred.pop(0)()
        runs += 1
    assert plant.done and runs == 9
    assert port.published == list(range(1000)) and port.stepped == list(range(1000))


class PairPorts:
    """Owner and follower in one process: /clock, sensors, ready and commands are calls."""

    def __init__(self):
        self.log = []

    def make(self, name):
        ports = self

        class Port:
            def step(self, k, valves, f):
                ports.log.append((name, 'step', k))

            def publish_clock(self, k):
                ports.log.append((name, 'clock', k))
                ports.follower.on_clock(k)

            def publish_sensors(self, k):
                ports.log.append((name, 'sensors', k))
                if name == 'owner':
                    # the coordinator answers the follower first, then the owner
                    ports.follower.on_valves((0, 1, 1, 0))
                    ports.owner.on_force(k, 1.0)
                    ports.owner.on_valves((1, 0, 0, 1))

            def publish_ready(self, k):
                ports.owner.on_peer_ready('/slave', k)

            def finish(self):
                ports.log.append((name, 'finish', None))
        return Port()


def test_a_pair_in_one_process_runs_sample_by_sample():
    pp = PairPorts()
    pp.owner = LockstepPlant(pp.make('owner'), owner=True, peers=['/slave'],
                             wait_force=True, n_total=500)
    pp.follower = LockstepPlant(pp.make('follower'), n_total=500)
    pp.owner.start()
    assert pp.owner.done and pp.follower.done
    for name in ('owner', 'follower'):
        steps = [k for n, what, k in pp.log if n == name and what == 'step']
        sensors = [k for n, what, k in pp.log if n == name and what == 'sensors']
        assert steps == list(range(500)) and sensors == list(range(500))
    # Nobody steps sample k before both published it.
    seen = set()
    for name, what, k in pp.log:
        if what == 'sensors':
            seen.add((name, k))
        if what == 'step':
            assert (name, k) in seen


# --- command guard: a publisher DDS has not named yet ----------------------------------
class _Info:
    def __init__(self, fqn):
        ns, _, self.node_name = fqn.rpartition('/')
        self.node_namespace = ns or '/'


class FakeNode:
    def __init__(self):
        self.publishers_now = []
        self.counters = {}
        self.faults = {}

    def resolve_topic_name(self, topic):
        return f'/a/{topic}'

    def steady_timer(self, period, fn):
        return None

    def get_publishers_info_by_topic(self, topic):
        return [_Info(n) for n in self.publishers_now]

    def set_fault(self, name, reason):
        self.faults[name] = reason

    def clear_fault(self, name):
        self.faults.pop(name, None)


def test_an_unnamed_publisher_is_pending_then_foreign(monkeypatch):
    node = FakeNode()
    guard = CommandSourceGuard(node, 'valve_command', '/a/pwm_scheduler')
    node.publishers_now = [f'/{UNKNOWN}/{UNKNOWN}']
    t = [100.0]
    monkeypatch.setattr(time, 'monotonic', lambda: t[0])
    assert guard.check() is False and guard.pending and not node.faults
    node.publishers_now = ['/a/pwm_scheduler']
    assert guard.check() is True and not guard.pending and not node.faults
    node.publishers_now = ['/a/pwm_scheduler', f'/{UNKNOWN}/{UNKNOWN}']
    guard.check()
    t[0] += PENDING_GRACE + 0.1
    assert guard.check() is False and 'foreign_publisher' in node.faults
    assert 'not named' in node.faults['foreign_publisher']


def test_an_outsider_on_a_handed_over_edge_is_named_not_obeyed():
    class Sub:
        outside = 'refuse'

        class route:
            publishers = ['the scheduler in this process']
    node = FakeNode()
    guard = CommandSourceGuard(node, 'valve_command', '/a/pwm_scheduler')
    guard.subscription = Sub()
    node.publishers_now = ['/a/pwm_scheduler', '/fuzzer']
    assert guard.check() is True and not node.faults
    assert guard.diagnostic_values() == {
        'foreign_publishers': '/a/valve_command: /fuzzer (set aside)'}
    Sub.outside = 'accept'
    assert guard.check() is False and 'foreign_publisher' in node.faults


def test_the_owner_stays_a_window_ahead_of_an_observer_and_waits_for_it_at_the_end():
    port = HandOverPort()
    plant = LockstepPlant(port, owner=True, n_total=2000, observers=['/rec'], window=300)
    port.plant = plant
    plant.start()
    assert len(port.published) == 300 and plant.waiting_for() == ['/rec']
    for _ in range(100):
        if len(port.published) == 2000:
            break
        reported = len(port.published) - 1 - 100      # the observer lags 100 samples
        plant.on_observed('/rec', reported)
        assert len(port.published) - 1 - reported <= 300
    assert port.published == list(range(2000))
    assert not plant.done and plant.waiting_for() == ['/rec']    # the end waits for it
    plant.on_observed('/rec', 1999)
    assert plant.done


def test_a_dropped_observer_is_not_waited_for():
    port = HandOverPort()
    plant = LockstepPlant(port, owner=True, n_total=1000, observers=['/rec'], window=50)
    port.plant = plant
    plant.start()
    assert not plant.done and plant.drop_observer('/rec')
    assert plant.done and port.published == list(range(1000))


def test_a_yielded_sample_is_published_once_whoever_asks_for_it_first():
    port = HandOverPort(slice_samples=7)
    plant = LockstepPlant(port, owner=True, n_total=300, observers=['/rec'], window=1000)
    port.plant = plant
    plant.start()
    while port.deferred:
        plant.on_observed('/rec', len(port.published) - 1)   # asks for the next too
        port.deferred.pop(0)()
    plant.on_observed('/rec', 299)
    assert plant.done and port.published == list(range(300))
