"""
One run, one summary: the offline runner's metrics equal those of its bag, to the digit.

The runner's JSON (core/loop/experiment.py) and the run summary of the bag it writes
(analysis/summary.py, the one pneumatic_graph prints) compute every metric with the
same functions (core/experiments/metrics.py) from the same measured signals, so every key the
summary reports equals the runner's exactly (``==`` on the floats).  The runner alone
adds the simulator's truth as ``true_*``.
"""

import math

from pneumatic_pwm_ctrl.analysis.summary import summarize
from pneumatic_pwm_ctrl.bag.from_run import write_run_bag
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run
import pytest

#: The link of the pair with a delay, jitter, loss and the TDPA (the case that differed).
LINK = {'teleop': {'delay': 0.02, 'jitter': 0.004, 'drop': 0.05, 'channel_seed': 3,
                   'passivity': 'tdpa'}}


@pytest.mark.parametrize('name, law, seconds, overrides', [
    ('E1', 'MBC7', 4.0, None), ('E5', 'SC3', 2.0, None), ('E3', 'MBC3', 2.0, None),
    ('E7', 'MBC7', 8.0, LINK), ('E7', 'MBC3', 9.0, None)])
def test_the_runner_and_the_summary_of_its_bag_agree_exactly(tmp_path, name, law, seconds,
                                                             overrides):
    sc = load_scenario(name)
    sc.duration = seconds
    if overrides:
        sc = sc.with_overrides(overrides)
    result = run(sc, law, 2)
    bag = tmp_path / 'bag'
    write_run_bag(str(bag), result)
    summary = summarize(str(bag))
    shared = sorted(set(summary) & set(result.metrics) - {'wall_s'})
    assert len(shared) >= 10, shared
    for key in shared:
        a, b = result.metrics[key], summary[key]
        if isinstance(a, float) and math.isnan(a):
            assert isinstance(b, float) and math.isnan(b), key
        else:
            assert a == b, (key, a, b)
    assert any(k.startswith('true_') for k in result.metrics)
    assert not any(k.startswith('true_') for k in summary)


def test_the_record_states_the_seeds_of_the_run_and_of_each_plant(tmp_path):
    """The pair of seed 3: master 3, slave 4, and the run's seed 3 (not the slave's)."""
    from pneumatic_pwm_ctrl.analysis.runview import run_seeds
    sc = load_scenario('E7')
    sc.duration = 9.0
    result = run(sc, 'MBC7', 3)
    assert result.plant_seeds == {'master': 3, 'slave': 4}
    write_run_bag(str(tmp_path / 'bag'), result)
    summary = summarize(str(tmp_path / 'bag'))
    assert summary['seed'] == 3 and summary['seeds'] == {'master': 3, 'slave': 4}
    # a graph bag: the plants' own parameters, whatever order the recorder stored them in
    graph = {'/bag_recorder': {'bag_path': 'x'}, '/slave/plant_sim': {'seed': 4},
             '/master/plant_sim': {'seed': 3, 'clock_owner': True}}
    assert run_seeds(graph) == (3, {'master': 3, 'slave': 4})
    assert run_seeds({'/actuator/plant_sim': {'seed': 7, 'clock_owner': True}}) == \
        (7, {'actuator': 7})
