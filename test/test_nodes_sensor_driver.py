"""
sensor_driver in-process over real DDS, on a fake IIO tree filled from a recorded run.

The offline runner records E1 with MBC7 (``pneumatic_experiment --bag``, one
second); its sensor values are turned into ADC codes through the calibration
(16-bit ADS8688-like and 12-bit signed ADCs, sysfs files; 16 bit through the
buffered character device, a FIFO standing in for /dev/iio:deviceN) and written
sample by sample into a fake tree in a temporary folder.  The node, told to sample
with ``sample_once(t_k)`` (the hook of a composed rig stack), publishes; a listener
node in the same process receives over DDS.  Checked: the topics, types, stamps,
frames and order plant_sim publishes, the values within half an ADC step of the
run (rounding), effort = the model's actuator force of the published pressures;
faults (unreadable file, out of span, stuck code) withhold the sample with an
ERROR and recover, a sealed chamber at rest is not stuck; the realtime timer and
the lockstep /clock follower sample on their own; bad parameters are refused.
"""

import math
import os
import subprocess
import sys
import time

from harness import graph_env, pick_domain_id
import numpy as np
from pneumatic_pwm_ctrl.bag.reader import read_bag, series
from pneumatic_pwm_ctrl.core.loop import graph as spec
from pneumatic_pwm_ctrl.core.params import RigParams, SENSOR_NAMES
from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
from pneumatic_pwm_ctrl.hardware.fake_iio import ADC12, ADC16, FakeIIODevice
import pytest

DT_NS = 2_000_000
TOPICS = ('pressure_p', 'pressure_n', 'load_cell', 'joint_states')
#: Safety limit of a wait for DDS delivery (not a timing assertion).
DELIVERY_LIMIT = 60.0


def _param(name, value):
    from rclpy.parameter import Parameter
    return Parameter(name, value=value)


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Record 1 s of E1 / MBC7 with the offline runner; return its sensor series."""
    from pneumatic_pwm_ctrl.cli.experiment import main
    bag = tmp_path_factory.mktemp('run') / 'e1'
    assert main(['--scenario', 'E1', '--controller', 'MBC7', '--duration', '1.0',
                 '--bag', str(bag)]) == 0
    data = read_bag(bag)
    out = {}
    t, out['p_p'] = series(data, '/actuator/pressure_p', lambda m: m.fluid_pressure)
    _, out['p_n'] = series(data, '/actuator/pressure_n', lambda m: m.fluid_pressure)
    _, out['force'] = series(data, '/actuator/load_cell', lambda m: m.wrench.force.x)
    _, out['y'] = series(data, '/actuator/joint_states', lambda m: m.position[0])
    _, out['v'] = series(data, '/actuator/joint_states', lambda m: m.velocity[0])
    _, out['tau'] = series(data, '/actuator/joint_states', lambda m: m.effort[0])
    out['t_ns'] = t
    assert len(t) == 500 and np.all(np.diff(t) == DT_NS)
    return out


class Listener:
    """A node receiving the four sensor topics: [(stamp ns, frame_id, message)] each."""

    def __init__(self, qos):
        from geometry_msgs.msg import WrenchStamped
        from rclpy.node import Node
        from sensor_msgs.msg import FluidPressure, JointState
        self.node = Node('sensor_listener')
        self.got = {t: [] for t in TOPICS}
        types = {'pressure_p': FluidPressure, 'pressure_n': FluidPressure,
                 'load_cell': WrenchStamped, 'joint_states': JointState}
        for topic in TOPICS:
            self.node.create_subscription(types[topic], topic,
                                          lambda m, topic=topic: self._on(topic, m), qos)

    def _on(self, topic, msg):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.got[topic].append((stamp, msg.header.frame_id, msg))

    def count(self):
        return min(len(v) for v in self.got.values())


def _spin_until(executor, done, limit=DELIVERY_LIMIT):
    end = time.monotonic() + limit
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    assert done(), 'DDS delivery did not complete'


def _executor(*nodes):
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor()
    for n in nodes:
        ex.add_node(n)
    return ex


def _driver(sys_root, dev_root=None, clock_mode='lockstep', sample_clock='external',
            **sensors):
    from pneumatic_pwm_ctrl.nodes.sensor_driver import SensorDriver
    overrides = [_param('clock_mode', clock_mode), _param('sample_clock', sample_clock),
                 _param('sensors.sysfs_root', sys_root)]
    if dev_root is not None:
        overrides.append(_param('sensors.dev_root', dev_root))
    overrides += [_param(f'sensors.{k}', v) for k, v in sensors.items()]
    return SensorDriver(parameter_overrides=overrides)


def _codes(fake, params, values):
    """Return {channel: code} of SI values (position, P_P, P_N, force) via the calibration."""
    out = {}
    for name, value in zip(SENSOR_NAMES, values):
        ch, offset, gain, *_ = params.sensor(name)
        out[ch] = fake.code_for_volts((value - offset) / gain)
    return out


def _write(fake, codes):
    for ch, code in codes.items():
        fake.write_raw(ch, code)


@pytest.fixture
def roots(tmp_path):
    sys_root, dev_root = tmp_path / 'sys', tmp_path / 'dev'
    sys_root.mkdir()
    dev_root.mkdir()
    return str(sys_root), str(dev_root)


@pytest.mark.parametrize('case', ['16 bit sysfs', '12 bit sysfs', '16 bit buffered'])
def test_replays_a_recorded_run_within_half_an_adc_step(ros, recorded, roots, case):
    from pneumatic_pwm_ctrl.core.laws.model import ActuatorModel
    from pneumatic_pwm_ctrl.nodes.common import lockstep_qos
    sys_root, dev_root = roots
    buffered = 'buffered' in case
    fake = FakeIIODevice(sys_root, dev_root=dev_root if buffered else None,
                         **(ADC16 if case.startswith('16') else ADC12))
    node = _driver(sys_root, dev_root, buffered=buffered)
    listener = Listener(lockstep_qos())
    ex = _executor(node, listener.node)
    params = node.p.groups['sensors']
    lo, hi = fake.code_range()
    n = len(recorded['t_ns'])
    try:
        assert (node.reader.buffered, node.reader.path) == (buffered, fake.path)
        _spin_until(ex, lambda: node.pub_js.get_subscription_count() > 0)
        for k in range(n):
            codes = _codes(fake, params, [recorded[f][k] for f in ('y', 'p_p', 'p_n',
                                                                   'force')])
            assert all(lo < c < hi for c in codes.values())       # never clipped
            if buffered:
                fake.push_scan(codes)
            else:
                _write(fake, codes)
            assert node.sample_once(int(recorded['t_ns'][k])), node.faults
            if k % 50 == 49:
                _spin_until(ex, lambda: listener.count() >= k + 1)
        _spin_until(ex, lambda: listener.count() >= n)
    finally:
        ex.shutdown()
        listener.node.destroy_node()
        node.close()
        node.destroy_node()
        fake.close()
    got = listener.got
    assert node.counters['samples'] == n and not node.faults
    for topic in TOPICS:
        assert [s for s, _, _ in got[topic]] == list(recorded['t_ns'])
        assert {f for _, f, _ in got[topic]} == {''}
    step = {name: abs(params.sensor(name)[2]) * fake.lsb_volts() for name in SENSOR_NAMES}
    pub = {
        'p_p': np.array([m.fluid_pressure for _, _, m in got['pressure_p']]),
        'p_n': np.array([m.fluid_pressure for _, _, m in got['pressure_n']]),
        'force': np.array([m.wrench.force.x for _, _, m in got['load_cell']]),
        'y': np.array([m.position[0] for _, _, m in got['joint_states']]),
        'v': np.array([m.velocity[0] for _, _, m in got['joint_states']]),
        'tau': np.array([m.effort[0] for _, _, m in got['joint_states']]),
    }
    for field, name in (('y', 'position'), ('p_p', 'pressure_p'), ('p_n', 'pressure_n'),
                        ('force', 'load_cell')):
        err = np.max(np.abs(pub[field] - recorded[field]))
        assert err <= step[name] * (0.5 + 1e-6), (field, err, step[name])
    assert {m.variance for _, _, m in got['pressure_p']} == {params.pressure_p_noise ** 2}
    assert all(list(m.name) == ['piston'] for _, _, m in got['joint_states'])
    model = ActuatorModel(RigParams())
    assert np.array_equal(pub['tau'], [model.actuator_force(p, q)
                                       for p, q in zip(pub['p_p'], pub['p_n'])])
    mp = RigParams()
    tau_step = (mp.area_p * step['pressure_p'] + mp.area_n * step['pressure_n']) / 2
    assert np.max(np.abs(pub['tau'] - recorded['tau'])) <= tau_step * (1 + 1e-6)
    # velocity: a filtered difference of the LVDT follows the simulator's true y'
    v_err = np.sqrt(np.mean((pub['v'][10:] - recorded['v'][10:]) ** 2))
    assert v_err < 0.2 * np.sqrt(np.mean(recorded['v'][10:] ** 2)), v_err


def test_sample_order_is_plant_sims(ros, roots):
    sys_root, _ = roots
    fake = FakeIIODevice(sys_root, **ADC16)
    node = _driver(sys_root)
    params = node.p.groups['sensors']
    order = []
    for topic in TOPICS:
        pub = getattr(node, {'pressure_p': 'pub_pp', 'pressure_n': 'pub_pn',
                             'load_cell': 'pub_lc', 'joint_states': 'pub_js'}[topic])
        pub.publish = lambda msg, topic=topic: order.append(
            (topic, msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec))
    try:
        for k in range(3):
            _write(fake, _codes(fake, params, (0.001 * k, 2e5 + k * 1e3, 3e5, 0.1 * k)))
            assert node.sample_once(k * DT_NS)
        assert order == [(t, k * DT_NS) for k in range(3) for t in TOPICS]
    finally:
        node.close()
        node.destroy_node()


def _capture(node):
    """Count published sensor messages; collect (level, values) of /diagnostics."""
    sent, diag = [], []
    for name in ('pub_pp', 'pub_pn', 'pub_lc', 'pub_js'):
        getattr(node, name).publish = lambda msg, name=name: sent.append(name)

    def on_diag(arr):
        st = arr.status[0]
        diag.append((st.level[0] if isinstance(st.level, bytes) else st.level,
                     {kv.key: kv.value for kv in st.values}, st.message))
    node._diag_pub.publish = on_diag
    return sent, diag


def test_faults_withhold_the_sample_and_recover(ros, roots):
    sys_root, _ = roots
    fake = FakeIIODevice(sys_root, **ADC16)
    node = _driver(sys_root)
    params = node.p.groups['sensors']
    sent, diag = _capture(node)
    rng = np.random.default_rng(5)
    good = (0.01, 2e5, 3e5, 1.0)

    def noisy(values=good):
        return _codes(fake, params, [v + s * rng.standard_normal() for v, s in
                                     zip(values, (2e-5, 300.0, 300.0, 0.05))])
    k = 0

    def sample(codes):
        nonlocal k
        _write(fake, codes)
        k += 1
        return node.sample_once(k * DT_NS)
    try:
        assert sample(noisy()) and len(sent) == 4
        # unreadable channel file
        fake.write_text(params.pressure_n_channel, '')
        k += 1
        assert not node.sample_once(k * DT_NS) and len(sent) == 4
        assert list(node.faults) == ['pressure_n_unreadable']
        assert diag[-1][0] == 2 and diag[-1][1]['faults'] == 'pressure_n_unreadable'
        assert 'in_voltage2_raw' in diag[-1][2]
        assert sample(noisy()) and len(sent) == 8 and not node.faults
        assert diag[-1][0] == 0
        # a value outside the LVDT's span (10 V = 60 mm)
        codes = noisy()
        codes[params.position_channel] = fake.code_for_volts(10.0)
        assert not sample(codes) and len(sent) == 8
        assert list(node.faults) == ['position_out_of_span'] and diag[-1][0] == 2
        assert sample(noisy()) and not node.faults
        # a stuck load cell: the same code from now on
        frozen = fake.code_for_volts(2.0 / params.load_cell_gain)   # 40 codes off
        results = []
        for _ in range(params.stuck_window + 2):
            codes = noisy()
            codes[params.load_cell_channel] = frozen
            results.append(sample(codes))
        w = params.stuck_window
        assert results == [True] * (w - 1) + [False] * 3
        assert list(node.faults) == ['load_cell_stuck'] and diag[-1][0] == 2
        assert 'stuck_check: load_cell' in diag[-1][1]
        assert sample(noisy()) and not node.faults
        assert node.counters['withheld_samples'] == 5
    finally:
        node.close()
        node.destroy_node()


def test_sealed_chamber_at_rest_publishes_every_sample(ros, roots):
    sys_root, _ = roots
    fake = FakeIIODevice(sys_root, **ADC16)
    node = _driver(sys_root)
    params = node.p.groups['sensors']
    sent, _ = _capture(node)
    plant = PneumaticPlant(seed=8)
    plant.command(0.0, (0, 0, 0, 0))
    try:
        for k in range(600):
            plant.advance((k + 1) * 0.002, 0.0)
            m = plant.measure()
            _write(fake, _codes(fake, params, (m.y, m.p_p, m.p_n, m.force)))
            assert node.sample_once(k * DT_NS), node.faults
        assert len(sent) == 2400 and node.counters['withheld_samples'] == 0
    finally:
        node.close()
        node.destroy_node()


def test_realtime_timer_samples_on_its_own(ros, roots):
    from pneumatic_pwm_ctrl.nodes.common import realtime_qos
    sys_root, _ = roots
    fake = FakeIIODevice(sys_root, **ADC16)
    node = _driver(sys_root, clock_mode='realtime', sample_clock='auto')
    params = node.p.groups['sensors']
    listener = Listener(realtime_qos())
    ex = _executor(node, listener.node)
    rng = np.random.default_rng(2)
    try:
        end = time.monotonic() + DELIVERY_LIMIT
        while listener.count() < 20 and time.monotonic() < end:
            _write(fake, _codes(fake, params, (1e-3 * rng.standard_normal(),
                                               2e5 + 1e3 * rng.standard_normal(), 2e5, 0.0)))
            ex.spin_once(timeout_sec=0.01)
        assert listener.count() >= 20
        now = node.wall_ns()
    finally:
        ex.shutdown()
        listener.node.destroy_node()
        node.close()
        node.destroy_node()
    stamps = [s for s, _, _ in listener.got['joint_states']]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert 0 <= now - stamps[-1] < 60 * 1_000_000_000
    n = listener.count()
    for topic in TOPICS:         # one stamp per sample on all four topics
        assert [s for s, _, _ in listener.got[topic][:n]] == stamps[:n]


def test_lockstep_follows_clock(ros, roots):
    from rosgraph_msgs.msg import Clock
    from pneumatic_pwm_ctrl.nodes.common import lockstep_qos, set_stamp
    sys_root, _ = roots
    fake = FakeIIODevice(sys_root, **ADC16)
    node = _driver(sys_root, sample_clock='auto')
    params = node.p.groups['sensors']
    listener = Listener(lockstep_qos())
    pub = listener.node.create_publisher(Clock, '/clock', lockstep_qos())
    ex = _executor(node, listener.node)
    try:
        _spin_until(ex, lambda: node.count_publishers('/clock') > 0
                    and node.pub_js.get_subscription_count() > 0)
        for k in (0, 1, 1, 2, 3):                  # a repeated /clock is sampled once
            _write(fake, _codes(fake, params, (1e-3 * k, 2e5 + 500 * k, 2e5, 0.0)))
            msg = Clock()
            set_stamp(msg.clock, k * DT_NS)
            pub.publish(msg)
            _spin_until(ex, lambda: node._last_k == k)
        msg = Clock()
        set_stamp(msg.clock, 4 * DT_NS + 7)        # off the sample grid: rejected
        pub.publish(msg)
        _spin_until(ex, lambda: node.counters['rejected'] == 1)
        _spin_until(ex, lambda: listener.count() >= 4)
    finally:
        ex.shutdown()
        listener.node.destroy_node()
        node.close()
        node.destroy_node()
    assert [s for s, _, _ in listener.got['joint_states']] == [0, DT_NS, 2 * DT_NS, 3 * DT_NS]
    assert [round(m.position[0], 4) for _, _, m in listener.got['joint_states']] == \
        [0.0, 0.001, 0.002, 0.003]


def test_parameters_from_the_table_and_live_calibration(ros, roots):
    sys_root, _ = roots
    fake = FakeIIODevice(sys_root, **ADC16)
    node = _driver(sys_root)
    params = node.p.groups['sensors']
    try:
        assert sorted(node._parameters) == spec.node_param_names('sensor_driver')
        d = node.describe_parameter('sensors.pressure_p_gain')
        assert '[Pa/V]' in d.description and not d.read_only
        assert node.describe_parameter('sensors.position_channel').read_only
        _write(fake, _codes(fake, params, (0.0, 2e5, 2e5, 10.0)))
        assert node.sample_once(0) and math.isclose(node.m_lc.wrench.force.x, 10.0,
                                                    abs_tol=0.01)
        res = node.set_parameters([_param('sensors.load_cell_gain', 50.0)])[0]
        assert res.successful, res.reason
        _write(fake, _codes(fake, params, (1e-4, 2.01e5, 2e5, 10.0)))   # old calibration
        assert node.sample_once(DT_NS) and math.isclose(node.m_lc.wrench.force.x, 20.0,
                                                        abs_tol=0.02)
        for bad in (_param('sensors.load_cell_gain', 0.0),
                    _param('sensors.position_min', 1.0),
                    _param('sensors.position_channel', 5)):
            assert not node.set_parameters([bad])[0].successful
        assert node.p.groups['sensors'].load_cell_gain == 50.0
    finally:
        node.close()
        node.destroy_node()


def test_refused_at_start_without_the_device(tmp_path):
    env = graph_env(pick_domain_id())
    proc = subprocess.run(
        [sys.executable, '-m', 'pneumatic_pwm_ctrl.nodes.sensor_driver', '--ros-args',
         '-p', f'sensors.sysfs_root:={tmp_path}', '-p', 'clock_mode:=realtime'],
        capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL, env=env,
        cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('sensor_driver: error: no IIO device'), \
        proc.stderr
