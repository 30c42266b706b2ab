"""
core/topics.py is the one message table, and it tells the truth (issue 24).

Each field's ``where`` is the place the package's builders put that value (a message
built from distinct values and read back along the path), every endpoint of the node
table has its message's type, the law's outputs are controller_state's fields, and the
runner's trace and the bag round trip carry them under the same labels.
"""

import re

import numpy as np
from pneumatic_pwm_ctrl.bag import messages as M
from pneumatic_pwm_ctrl.core import topics
from pneumatic_pwm_ctrl.core.laws.position import ControlOutput
from pneumatic_pwm_ctrl.core.loop import graph
from pneumatic_pwm_ctrl.core.loop.experiment import ACTUATOR_FIELDS
import pytest

T_NS = 1_234_000_000


def _at(msg, where):
    """Follow 'a.b[0].c[2]' through a message object."""
    value = msg
    for part in where.split('.'):
        name, *idx = re.findall(r'[A-Za-z_]+|\[\d+\]', part)
        value = getattr(value, name)
        for i in idx:
            value = value[int(i[1:-1])]
    return value


def _built(topic, values):
    """Return a message of ``topic`` built by bag/messages.py from ``values`` (field order)."""
    v = values
    build = {
        'joint_states': lambda: M.joint_state(T_NS, [v[0]], [v[1]], [v[2]]),
        'pressure_p': lambda: M.fluid_pressure(T_NS, v[0]),
        'pressure_n': lambda: M.fluid_pressure(T_NS, v[0]),
        'load_cell': lambda: M.wrench_x(T_NS, v[0]),
        'external_force': lambda: M.wrench_x(T_NS, v[0]),
        'force_reference': lambda: M.wrench_x(T_NS, v[0]),
        'stiffness_setpoint': lambda: M.fluid_pressure(T_NS, v[0]),
        'reference': lambda: M.reference(T_NS, *v),
        'duty_cycle': lambda: M.duty_cycle(v),
        'valve_command': lambda: M.valve_command([int(x) % 2 for x in v]),
        'controller_state': lambda: M.controller_state(v),
    }
    return build[topic]() if topic in build else None


BUILT = ('joint_states', 'pressure_p', 'pressure_n', 'load_cell', 'external_force',
         'force_reference', 'stiffness_setpoint', 'reference', 'duty_cycle', 'valve_command',
         'controller_state')


@pytest.mark.parametrize('topic', BUILT)
def test_every_field_lies_where_the_table_says(topic):
    fields = topics.MESSAGES[topic].fields
    values = [0.5 + i for i in range(len(fields))]
    if topic == 'valve_command':
        values = [1, 0, 0, 1]
    msg = _built(topic, values)
    assert M.TYPESTORE.types[topics.MESSAGES[topic].type].__name__ == type(msg).__name__
    for f, value in zip(fields, values):
        assert float(_at(msg, f.where)) == value, (topic, f.name, f.where)


def test_every_recorded_type_is_in_the_typestore():
    assert set(M.TOPIC_TYPES) == {m.name for m in topics.MESSAGES.values() if m.recorded}
    assert set(M.TOPIC_TYPES.values()) <= set(M.TYPESTORE.fielddefs)


def test_every_endpoint_of_a_message_has_its_type_and_rate():
    seen = set()
    for node, spec in graph.NODES.items():
        for t in spec['topics']:
            base = t.name if t.name in topics.MESSAGES else t.name.rpartition('/')[2]
            if base in topics.MESSAGES and not t.name.startswith('~'):
                m = topics.MESSAGES[base]
                assert (t.type, t.rate) == (m.type, m.rate) or node == 'bag_recorder', (
                    node, t.name)
                seen.add(base)
    # every message of the table is someone's endpoint
    assert seen == set(topics.MESSAGES), set(topics.MESSAGES) - seen


def test_the_laws_outputs_are_controller_states_fields():
    assert ControlOutput._fields == ('duty',) + topics.LAW_STATE_FIELDS
    assert topics.CONTROLLER_STATE_LABELS == topics.LAW_STATE_FIELDS + ('fault',)
    assert set(topics.LAW_STATE_FIELDS) <= set(ACTUATOR_FIELDS)
    assert M.layout_labels(M.controller_state(np.zeros(7))) == list(
        topics.CONTROLLER_STATE_LABELS)
    assert topics.layout_label('duty_cycle') == 'mode:' + ','.join(f'M{i}' for i in range(1, 10))
    assert topics.UNSTAMPED == ('duty_cycle', 'valve_command', 'controller_state')
    assert topics.LATCHED == ('robot_description',)


def test_every_field_has_a_unit_or_is_a_label():
    for m in topics.MESSAGES.values():
        for f in m.fields:
            assert f.desc and f.where, (m.name, f.name)
            assert f.unit or m.stamp == 'latched' or m.name == '/diagnostics', (m.name, f.name)


def test_the_trace_records_each_value_under_its_label():
    from pneumatic_pwm_ctrl.core.loop.experiment import ActuatorTrace
    from pneumatic_pwm_ctrl.core.plant.measurement import Measurement
    trace = ActuatorTrace(2)
    meas = Measurement(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    out = ControlOutput([0.1 * i for i in range(9)], 7.0, 8.0, 9.0, 10.0, 11.0, 1)
    trace.record(1, meas, np.array([12.0, 13.0]), (14.0, 15.0, 16.0, 17.0), out,
                 (1, 0, 0, 1), 18.0, 3)
    d = {k: v[1] for k, v in trace.data.items()}
    assert (d['y'], d['p_p'], d['p_n'], d['force'], d['tau']) == (1.0, 2.0, 3.0, 4.0, 5.0)
    assert (d['y_true'], d['v_true'], d['external_force']) == (12.0, 13.0, 18.0)
    assert [d[k] for k in topics.LAW_STATE_FIELDS] == [7.0, 8.0, 9.0, 10.0, 11.0, 1.0]
    assert list(d['ref']) == [14.0, 15.0, 16.0, 17.0] and d['fault'] == 3
    assert list(d['duty']) == out.duty and list(d['valves']) == [1, 0, 0, 1]
    assert not trace.data['y'][0] and trace.data['valves'].dtype == np.uint8
