"""
Issue 21.8: the bag report never fails on a readable bag and keeps outsiders out.

A bag without samples, one whose series are degenerate (NaN and huge positions,
a lone sample, controller_state without samples), and random junk in the sample
topics all give a summary (``kind`` None and a ``note`` where no metric can be
computed), exit status 0 and no numpy warning.  What the recorder set aside
(custom_data ``pneumatic_pwm_ctrl/set_aside``, messages from outside the graph) is
counted, named with its publishers, and changes none of the metrics.
"""

import json
import subprocess
import sys
import warnings

from hypothesis import given, HealthCheck, settings, strategies as st
from pneumatic_pwm_ctrl.analysis.summary import summarize
from pneumatic_pwm_ctrl.bag import messages as msg
from pneumatic_pwm_ctrl.bag.from_run import write_run_bag
from pneumatic_pwm_ctrl.bag.reader import SET_ASIDE_KEY
from pneumatic_pwm_ctrl.bag.writer import BagWriter
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run
import pytest
import yaml

DT_NS = 2_000_000


def _main(bag):
    out = subprocess.run([sys.executable, '-W', 'error::RuntimeWarning', '-m',
                          'pneumatic_pwm_ctrl.analysis.summary', '--json', '--figure', '',
                          str(bag)], capture_output=True, text=True, timeout=120)
    return out.returncode, out.stdout, out.stderr


def test_a_bag_without_samples_gets_a_note_not_an_error(tmp_path):
    bag = tmp_path / 'empty'
    with BagWriter(bag, {'bag_recorder': {'bag_path': str(bag)}}) as w:
        w.write('/clock', 0, msg.clock(0))
    out = summarize(str(bag))
    assert out['kind'] is None and out['samples'] == 0 and 'no metrics' in out['note']
    rc, stdout, stderr = _main(bag)
    assert rc == 0, stderr
    assert json.loads(stdout)['kind'] is None and 'summary: no metrics' in stderr


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(-1e300, 1e300)), min_size=0, max_size=12),
       st.integers(0, 12))
def test_junk_series_never_fail_the_summary(tmp_path_factory, ys, n_state):
    """Whatever the positions and however many controller states, a dict comes back."""
    bag = tmp_path_factory.mktemp('junk') / 'bag'
    with BagWriter(bag, {'bag_recorder': {'bag_path': 'x'}}) as w:
        for k, y in enumerate(ys):
            t = k * DT_NS
            w.write('/actuator/joint_states', t, msg.joint_state(t, [y], [0.0], [0.0]))
            w.write('/actuator/reference', t, msg.reference(t, 0.01, 0.0, 0.0, 0.0))
            w.write('/actuator/valve_command', t, msg.valve_command([k % 2, 0, 0, 0]))
        for k in range(n_state):
            w.write('/actuator/controller_state', k * DT_NS,
                    msg.controller_state([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(k % 6)]))
    with warnings.catch_warnings():
        warnings.simplefilter('error', RuntimeWarning)
        out = summarize(str(bag))
    assert isinstance(out, dict) and out['bag'] == str(bag)
    assert out['kind'] in (None, 'position')
    assert (out['kind'] is None) == ('note' in out)


@pytest.fixture(scope='module')
def e1_bag(tmp_path_factory):
    sc = load_scenario('E1')
    sc.duration = 2.0
    result = run(sc, 'MBC7', 0)
    bag = tmp_path_factory.mktemp('e1') / 'bag'
    write_run_bag(str(bag), result)
    return bag


def test_what_was_set_aside_is_counted_named_and_kept_out(tmp_path, e1_bag):
    """The same run with an outsider's 1000 set-aside messages: same metrics, named."""
    clean = summarize(str(e1_bag))
    polluted = tmp_path / 'bag'
    sc = load_scenario('E1')
    sc.duration = 2.0
    write_run_bag(str(polluted), run(sc, 'MBC7', 0))
    aside = {'/actuator/reference': {'messages': 1000, 'publishers': ['/fuzzer']}}
    meta = polluted / 'metadata.yaml'
    info = yaml.safe_load(meta.read_text())
    info['rosbag2_bagfile_information'].setdefault('custom_data', {})[SET_ASIDE_KEY] = \
        json.dumps(aside)
    meta.write_text(yaml.safe_dump(info))
    out = summarize(str(polluted))
    assert out['set_aside_messages'] == 1000 and out['set_aside'] == aside
    for key, value in clean.items():
        if key not in ('bag', 'figure'):
            assert out[key] == value, key
    rc, stdout, stderr = _main(polluted)
    assert rc == 0
    assert '1000 message(s) from outside the graph set aside' in stderr
    assert '/actuator/reference: 1000 from /fuzzer' in stderr
