"""
Simulated rigs for checking the identification: drawn parameters, runs, records.

A drawn rig (issue 16): every valve's C within +-50 % of the default, b 0.2-0.5,
opening delay 0.5-2.5 ms (closing 0.1-0.4 ms), dead volumes x0.3-x3, Coulomb friction
0-3 N with static friction 1-1.5x it; simulated with effects the fitted model leaves
out (a conductance ramp, a finer integration step) and the default sensor noise.
"""

import numpy as np

from .data import Record
from .fit import RIG_FIELDS
from ..core.experiments.scenarios import load_scenario
from ..core.loop.experiment import run
from ..core.params import RigParams

#: Closed-loop validation: MBC7 on E1 (steps: its TNSS is ill-conditioned, +-10 % for 1 %
#: of static friction) and E5 (sine: well-conditioned).
VALIDATION_SCENARIOS = ('E1', 'E5')
#: What the fitted model leaves out.
UNMODELLED = {'conductance_ramp': 4e-4, 'integration_step': 1e-5}
IDENT_SCENARIO = 'identification.yaml'


def draw_rig(rng):
    """Return the values (rig and plant field names) of one drawn rig."""
    d = RigParams()
    fc = float(rng.uniform(0.0, 3.0))
    rig = {f'conductance_{i}': float(d.conductance_1 * rng.uniform(0.5, 1.5))
           for i in range(1, 5)}
    rig.update(critical_ratio=float(rng.uniform(0.2, 0.5)),
               opening_delay=float(rng.uniform(0.5e-3, 2.5e-3)),
               closing_delay=float(rng.uniform(0.1e-3, 0.4e-3)),
               dead_volume_p=float(d.dead_volume_p * rng.uniform(0.3, 3.0)),
               dead_volume_n=float(d.dead_volume_n * rng.uniform(0.3, 3.0)),
               coulomb_friction=fc, static_friction=fc * float(rng.uniform(1.0, 1.5)))
    return rig


def scenario_path():
    """Return the path of config/identification.yaml (source tree or installed share)."""
    import os
    here = os.path.dirname(os.path.abspath(__file__))
    src = os.path.join(here, '..', '..', 'config', IDENT_SCENARIO)
    if os.path.isfile(src):
        return src
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory('pneumatic_pwm_ctrl'), 'config',
                        IDENT_SCENARIO)


def groups_of(values):
    """Split {field: value} into the {'rig': ..., 'plant': ...} groups that hold them."""
    return {'rig': {k: v for k, v in values.items() if k in RIG_FIELDS},
            'plant': {k: v for k, v in values.items() if k not in RIG_FIELDS}}


def run_rig(rig, scenario=None, controller='EXCITE', seed=0, duration=None, unmodelled=True,
            model=None):
    """
    Run a scenario (default: the identification) on a rig's values; return the RunResult.

    The controllers' model is the rig with the ``model`` group's overrides: ``model``
    ({rig field: value}) sets them; the default is the package's rig defaults for every
    drawn field (what a law knows of a rig before it is identified).
    """
    sc = load_scenario(scenario or scenario_path())
    groups = groups_of(dict(rig, **(UNMODELLED if unmodelled else {})))
    defaults = RigParams()
    groups['model'] = dict({k: getattr(defaults, k) for k in groups['rig']}, **(model or {}))
    sc = sc.with_overrides(groups)
    if duration:
        sc.duration = duration
    return run(sc, controller, seed)


def record_of(result, name='actuator'):
    """Return the measured signals of a RunResult as a Record (what a bag would hold)."""
    d = result.actuators[name].data
    dt = float(result.t[1] - result.t[0])
    return Record(f'{result.scenario} {result.controller}', dt, d['y'].copy(),
                  d['p_p'].copy(), d['p_n'].copy(), d['force'].copy(),
                  np.asarray(d['valves'], np.uint8).copy())


#: Targets of issue 16 per parameter: (kind, tolerance).
TARGETS = {'conductance': ('rel', 0.05), 'critical_ratio': ('abs', 0.05),
           'delay_difference': ('abs', 0.2e-3), 'dead_volume': ('rel', 0.25),
           'coulomb_friction': ('rel_or_abs', (0.20, 0.2))}


def errors(rig, plant):
    """Return {name: (true, estimate, error, within target)} of an identified rig."""
    out = {}
    for name, true in rig.items():
        if name in ('opening_delay', 'closing_delay', 'static_friction'):
            continue
        est = getattr(plant, name)
        kind, tol = next(v for k, v in TARGETS.items() if name.startswith(k))
        if kind == 'rel':
            err = est / true - 1.0
            ok = abs(err) <= tol
        elif kind == 'abs':
            err = est - true
            ok = abs(err) <= tol
        else:
            err = est - true
            ok = abs(err) <= max(tol[0] * true, tol[1])
        out[name] = (true, est, err, ok)
    d_true = rig['opening_delay'] - rig['closing_delay']
    d_est = plant.opening_delay - plant.closing_delay
    out['delay_difference'] = (d_true, d_est, d_est - d_true,
                               abs(d_est - d_true) <= TARGETS['delay_difference'][1])
    return out


def strip_parameters(result):
    """Return a copy of a RunResult whose bag would store no plant parameters."""
    from dataclasses import replace
    return replace(result, params={})


def evaluate_rig(seed, executor=None, workdir=None, quiet=True, validation_seeds=(1, 2, 3, 4)):
    """
    Draw rig ``seed``, identify it from a parameter-free bag, validate; return a row dict.

    Validation: E1 with MBC7 on the true rig (the first validation seed's bag: its
    valve commands replayed on the identified simulator, pressure RMS) and MBC7 on E1
    and E5 on the identified simulator against the true rig: RMS and TNSS, each the
    mean over ``validation_seeds`` (sensor-noise seeds; one E1 run's TNSS varies by
    +-10 % from seed to seed on one plant, about 80 switches in 12 s).  The law is the
    same on both: its model is the identified rig (what a user loads with the file).
    The identification run itself uses the default model.
    """
    import os
    import tempfile
    import time
    from .data import load_record
    from .fit import identify
    from .replay import replay
    from ..bag.from_run import write_run_bag
    rig = draw_rig(np.random.default_rng(seed))
    tmp = tempfile.mkdtemp(prefix=f'rig{seed}_', dir=workdir)
    t0 = time.perf_counter()
    ident_run = run_rig(rig, seed=seed)
    bag = os.path.join(tmp, 'identification')
    write_run_bag(bag, strip_parameters(ident_run))
    t_sim = time.perf_counter() - t0
    t0 = time.perf_counter()
    load = os.getloadavg()[0]
    plant, report = identify([load_record(bag)], executor, quiet=quiet)
    t_ident = time.perf_counter() - t0
    row = {'seed': seed, 'errors': errors(rig, plant), 'identify_s': t_ident,
           'load': load, 'simulate_s': t_sim, 'pressure_fit_kpa': report['pressure_fit']
           ['rms_kpa']}
    # validation run on the true rig, recorded as a bag, replayed
    from .output import IDENTIFIED
    ident_values = {k: getattr(plant, k) for k in IDENTIFIED}
    for scen in VALIDATION_SCENARIOS:
        ident_rig = {k: v for k, v in ident_values.items() if k in RIG_FIELDS}
        true_runs = [run_rig(rig, scen, 'MBC7', s, model=ident_rig) for s in validation_seeds]
        sim_runs = [run_rig(ident_values, scen, 'MBC7', s, unmodelled=False, model=ident_rig)
                    for s in validation_seeds]
        for key in ('rms_mm', 'tnss_hz'):
            row[f'{scen}_true_{key}'] = float(np.mean([r.metrics[key] for r in true_runs]))
            row[f'{scen}_sim_{key}'] = float(np.mean([r.metrics[key] for r in sim_runs]))
        if scen == VALIDATION_SCENARIOS[0]:
            vbag = os.path.join(tmp, 'validation')
            write_run_bag(vbag, strip_parameters(true_runs[0]))
            vrec = load_record(vbag)
            val = replay(plant, vrec)
            open_loop = replay(plant, vrec, segment=None)
            row.update(val_pressure_kpa=val['pressure_rms_pa'] / 1e3,
                       val_full_pressure_kpa=val['full_pressure_rms_pa'] / 1e3,
                       val_open_loop_pressure_kpa=open_loop['full_pressure_rms_pa'] / 1e3,
                       val_open_loop_position_mm=open_loop['position_rms_m'] * 1e3)
    row.update(plant=ident_values, rig=rig,
               static_friction=(rig['static_friction'], plant.static_friction))
    return row
