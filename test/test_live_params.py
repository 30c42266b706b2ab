"""
A live parameter change reaches everything derived from it (issue 10).

For every field a running node may change (core.params metadata ``live``) of every
group the position loop's and the pair's blocks use: a loop whose blocks took the
changed group through ``set_params`` before the first sample must run exactly like a
loop built with the changed value from the start.  A block that kept a second copy of
a parameter (a law's surface bandwidth, a model in a stiffness map, pre-scaled noise)
runs the old value and fails this.  The comparison is exact, over the whole trace.
"""

import math

import numpy as np
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import LoopRunner
from pneumatic_pwm_ctrl.core.loop.wiring import position_loop, teleop_pair
from pneumatic_pwm_ctrl.core.params import check_groups, GROUPS, ParameterError
import pytest

DURATION = 0.4      # s: a step, PWM periods, the soft limit's and the profile's rules


def _candidates(cls, name, default):
    """Yield changed values of a field, most telling first (all inside its range)."""
    m = cls.metadata(name)
    if isinstance(default, bool):
        yield not default
        return
    if isinstance(default, str):
        for c in m['choices'] or ():
            if c != default:
                yield c
        return
    if isinstance(default, tuple):
        yield tuple(0.5 * v for v in default)
        return
    lo, hi = m['lo'], m['hi']
    if m['inherit']:                       # a model override: depart from the rig
        base = GROUPS['rig']().to_dict()[name]
        lo, default = max(lo, 0.0), base
    if isinstance(default, int):
        for v in (default + 1, default - 1):
            if lo <= v <= hi:
                yield v
        return
    for v in (default * 1.25, default * 0.8, lo + 0.37 * (min(hi, 1e9) - lo)):
        if lo <= v <= hi and v != default and math.isfinite(v):
            yield float(v)


def _changes(loop_name):
    """Yield (group, field, value) of every live field of the loop's groups, changed."""
    loop = position_loop('MBC9') if loop_name == 'position' else teleop_pair(7)
    scenario = load_scenario('E1' if loop_name == 'position' else 'E7')
    groups = scenario.groups('/slave' if loop_name == 'pair' else None)
    used = set()
    from pneumatic_pwm_ctrl.core.loop import graph
    for part in loop.parts:
        used.update(graph.NODES[part.kind]['groups'])
    for g in sorted(used):
        cls = GROUPS[g]
        for name in cls.live_fields():
            for value in _candidates(cls, name, getattr(groups[g], name)):
                try:
                    check_groups(dict(groups, **{g: groups[g].with_changes(**{name: value})}))
                except ParameterError:
                    continue
                yield g, name, value
                break


def _run(loop, scenario, changed=None, group=None):
    """Run the loop of ``scenario``; with ``changed``, every block takes ``group`` of it."""
    runner = LoopRunner(loop, scenario)
    if changed is not None:
        for part, block in runner.blocks.items():
            block.set_params({group: changed.groups(part.namespace)[group]})
    _, traces, _ = runner.run(DURATION)
    return traces


def _traces_equal(a, b):
    for ns in a:
        for key, v in a[ns].data.items():
            if not np.array_equal(v, b[ns].data[key], equal_nan=True):
                return f'{ns} {key}'
    return ''


@pytest.mark.parametrize('loop_name', ['position', 'pair'])
def test_every_live_parameter_reaches_what_derives_from_it(loop_name):
    if loop_name == 'position':
        base = load_scenario('E1')
        loops = {law: position_loop(law) for law in ('MBC7', 'MBC9', 'SC7')}
        # The laws a group's change can reach (every other group: the plain MBC7 loop).
        by_group = {'mbc': ('MBC7', 'MBC9'), 'stiffness': ('MBC9',), 'sc': ('SC7',)}
    else:
        base = load_scenario('E7')
        loops = {'pair': teleop_pair(7)}
        by_group = {}
    changes = list(_changes(loop_name))
    assert len(changes) > 20, changes          # the table really has live fields
    failures, effective = [], 0
    reference = {id(lp): _run(lp, base) for lp in loops.values()}
    for group, name, value in changes:
        for lp in (loops[k] for k in by_group.get(group, (next(iter(loops)),))):
            scenario = base.with_overrides({group: {name: value}})
            built = _run(lp, scenario)
            live = _run(lp, base, scenario, group)
            diff = _traces_equal(built, live)
            if diff:
                failures.append(f'{lp.name}/{lp.parts[2].params}: {group}.{name} = {value!r} '
                                f'differs in {diff}')
            if _traces_equal(built, reference[id(lp)]):
                effective += 1
    assert not failures, '\n'.join(failures)
    # The comparison means something: most changes do change the run.
    assert effective >= len(changes) // 3, (effective, len(changes))
