"""
The master force loop on E7 (issue 14): before / after, 3 and 7 modes, hand sensitivity.

    python bench/teleop_master.py [--seeds 0 1 2] [--sweep-seeds 0 1] [--jobs 2]
                                  [--out docs/teleop_master.md] [--figures docs/figures]

Runs the offline E7 pair (core.loop.experiment.run) for the named variants below with 3 and
7 modes, the one-at-a-time sweep of the operator's hand (mass, damping, stiffness) over
its literature range for the default law and for the paper's bands, checks the force
step per sample of core/laws/force.py against simulated one-sample pulses, and writes the
markdown report (with the command, the machine load and the times) and the figures
(docs/figures/teleop_master.png: Fig. 15 style, the default; teleop_master_before.png:
the same for the master as it was before).  Metrics: core.experiments.metrics.teleop_metrics.
About 140 runs of 20 s, 1-2 minutes on two cores.  Deterministic (seeded noise).
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
import datetime
import json
import os
import subprocess
import sys
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from pneumatic_pwm_ctrl.analysis.forceloop import force_quantum  # noqa: E402
from pneumatic_pwm_ctrl.analysis.plots import active_modes, teleop_run_figure  # noqa: E402
from pneumatic_pwm_ctrl.core.experiments.metrics import highpass  # noqa: E402
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario  # noqa: E402
from pneumatic_pwm_ctrl.core.laws.force import (force_steps, ForceController,  # noqa: E402
                                                pulse_open_time, surface_step_gain)
from pneumatic_pwm_ctrl.core.laws.model import ActuatorModel  # noqa: E402
from pneumatic_pwm_ctrl.core.loop.experiment import run  # noqa: E402
from pneumatic_pwm_ctrl.core.params import (ForceParams, OperatorParams,  # noqa: E402
                                            RigParams, SamplingParams)
from pneumatic_pwm_ctrl.core.teleop.operator import OperatorIntent  # noqa: E402

OLD_HAND = {'operator': {'stiffness': 300.0, 'damping': 10.0},
            'master_plant': {'coupled_mass': 0.0}}
PAPER_BANDS = {'band_rule': 'fixed', 'epsilon': 0.5, 'beta': 1.7, 'dwell': 0.04}
#: name -> (description, overrides).  'before' is the main branch before issue 14.
VARIANTS = {
    'before': ("before issue 14: y'' from the force balance, massless hand 300 N/m, "
               "10 N s/m, the paper's bands 0.5 / 1.7 N", {
                   'estimator': {'acceleration_source': 'force_balance'},
                   **OLD_HAND, 'force': PAPER_BANDS}),
    'old_hand_paper_bands': ("y'' by differentiation (new default), the old massless hand, "
                             "the paper's bands", {**OLD_HAND, 'force': PAPER_BANDS}),
    'paper_bands': ("the new hand, the paper's bands 0.5 / 1.7 N and 40 ms dwell "
                    "(force.band_rule fixed): the paper's own law", {'force': PAPER_BANDS}),
    'old_hand_force_step': ('the old massless hand, bands sized by the force step '
                            '(force.band_rule force_step)',
                            {**OLD_HAND, 'force': {'band_rule': 'force_step'}}),
    'default': ('the new defaults: hand of van Beek et al. 2015, bands sized by the force '
                'step per sample', {}),
}
#: The hand's literature range (core/params.py OperatorParams and PlantParams.coupled_mass
#: sources); 'mass' is the master plant's coupled_mass, the others operator fields.
SWEEP = {'mass': (0.2, 0.55, 1.0, 1.5), 'damping': (3.0, 6.5, 15.0, 30.0),
         'stiffness': (100.0, 135.0, 300.0, 600.0, 1000.0)}
SWEEP_LAWS = {'default': {}, 'paper_bands': {'force': PAPER_BANDS}}
#: The band rule's margin (force.band_margin): below 1 the relay may dither.
MARGINS = (0.25, 0.5, 0.75, 1.0, 1.5)
KEYS = ('master_vibration_free_rms_mm', 'master_vibration_rms_mm', 'position_rms_free_mm',
        'position_rms_contact_mm', 'contact_force_rms_n', 'free_force_rms_n',
        'peak_env_force_n', 'master_switches', 'slave_switches', 'total_switches',
        'position_rms_mm', 'contact_fraction', 'slave_vibration_rms_mm')


def intent_lag(sc, r):
    """Return the RMS (mm) of x_i - y_m in free motion: how far the master lags the hand."""
    op = sc.build('operator')
    intent = OperatorIntent(op, sc.duration)
    xi = np.array([intent.sample(t)[0] for t in r.t])
    ym = r.actuators['master'].data['y_true']
    free = r.actuators['slave'].data['y_true'] <= sc.build('slave_plant').wall_position
    return float(np.sqrt(np.mean((xi - ym)[free] ** 2))) * 1e3


def one(job):
    """Run one E7 job (name, overrides, controller, seed); return its metrics."""
    name, overrides, controller, seed = job
    sc = load_scenario('E7').with_overrides(overrides)
    r = run(sc, controller, seed)
    out = {k: r.metrics[k] for k in KEYS}
    out['intent_lag_free_mm'] = intent_lag(sc, r)
    free = r.actuators['slave'].data['y_true'] <= sc.build('slave_plant').wall_position
    modes = active_modes(r.actuators['master'].data['valves'])
    out['master_active_free_fraction'] = float((modes[free] != 1).mean())
    hp = highpass(r.actuators['master'].data['y_true'], r.t[1] - r.t[0])
    spec = np.abs(np.fft.rfft(hp))
    out['master_vibration_hz'] = float(np.fft.rfftfreq(len(hp), r.t[1] - r.t[0])[np.argmax(spec)])
    return name, controller, seed, out


def arrays(overrides, controller, seed=0):
    """Return the plot arrays of one E7 run."""
    sc = load_scenario('E7').with_overrides(overrides)
    r = run(sc, controller, seed)
    pick = ('y_true', 'y', 'force', 'valves')
    return {'t': r.t,
            'master': {k: r.actuators['master'].data[k] for k in pick},
            'slave': {k: r.actuators['slave'].data[k] for k in pick},
            'wall_position': sc.build('slave_plant').wall_position}


def _mean(res, name, ctrl, key):
    vals = [m[key] for (n, c, _), m in res.items() if n == name and c == ctrl]
    vals = [v for v in vals if v is not None and np.isfinite(v)]
    return float(np.mean(vals)) if vals else float('nan')


def _f(v, nd=2):
    return '-' if v is None or not np.isfinite(v) else f'{v:.{nd}f}'


def force_step_check():
    """Return rows: mode, model force step per sample (N), simulated pulse step (N)."""
    model = ActuatorModel()
    rig = RigParams()
    t_open = pulse_open_time(SamplingParams().period, rig.opening_delay, rig.closing_delay)
    steps = force_steps(model, 0.0, 2e5, 2e5, t_open)
    rows = []
    for mode in (2, 3, 4, 5, 6, 7):
        sim_end, sim_peak = force_quantum(mode)
        rows.append((mode, steps[mode], abs(sim_end), sim_peak))
    return t_open, rows


def bands_now():
    """Return the default law's bands at 2 / 2 bar mid-stroke for 3 and 7 modes."""
    out = {}
    for n in (3, 7):
        fc = ForceController(n, ForceParams(band_rule='force_step'))
        out[n] = fc.bands(0.0, 2e5, 2e5, 0)
    return out


MBCS = ('MBC3', 'MBC7')


def c16_text(res):
    """Return what the C16 verdicts mean (numbers from this run)."""
    def m(name, c, k):
        return _mean(res, name, c, k)

    ok = {n: c16(res, n)[2] for n in VARIANTS}

    def verdict(name):
        return 'holds' if ok[name] else 'does not hold'
    return (
        'How C16 comes out depends on the master law, and where it holds it does not hold '
        f"for the paper's reason. Before issue 14 it {verdict('before')}: the master's "
        f"cycle (spectral peak {m('before', 'MBC3', 'master_vibration_hz'):.0f} / "
        f"{m('before', 'MBC7', 'master_vibration_hz'):.0f} Hz) is copied by the slave in "
        "both mode counts. With the new hand and the paper's bands it "
        f"{verdict('paper_bands')}: the master dithers in both "
        f"({m('paper_bands', 'MBC3', 'master_switches'):.0f} -> "
        f"{m('paper_bands', 'MBC7', 'master_switches'):.0f} switches) and most of the "
        f"change is the slave's ({m('paper_bands', 'MBC3', 'slave_switches'):.0f} -> "
        f"{m('paper_bands', 'MBC7', 'slave_switches'):.0f}; MBC7 switches less than MBC3 "
        'on the same kind of master motion). With the default law it '
        f"{verdict('default')}, but the 3-mode master hardly moves "
        f"({m('default', 'MBC3', 'master_switches'):.0f} switches, lag "
        f"{m('default', 'MBC3', 'intent_lag_free_mm'):.1f} mm, contact on "
        f"{100 * m('default', 'MBC3', 'contact_fraction'):.1f} % of the run): the total is "
        f"the slave's ({m('default', 'MBC3', 'slave_switches'):.0f} -> "
        f"{m('default', 'MBC7', 'slave_switches'):.0f}) and the position RMS compares a "
        'slave tracking a nearly still master with one tracking a stepping master. What '
        "the default does show is the paper's own explanation of the 7-mode gain (Sec. "
        'V-C: "since the actuation resolution is higher, the system remains longer in '
        'steady state mode"): the half modes halve the smallest force step, hence the '
        'dead band the relay needs.')


def c16(res, name):
    """Return (switch change, RMS change, holds) from MBC3 to MBC7 (C16's rule)."""
    s3, s7 = (_mean(res, name, c, 'total_switches') for c in ('MBC3', 'MBC7'))
    r3, r7 = (_mean(res, name, c, 'position_rms_mm') for c in ('MBC3', 'MBC7'))
    ds, dr = s7 / s3 - 1.0, r7 / r3 - 1.0
    return ds, dr, (ds <= -0.10 and dr <= -0.055), (s3, s7, r3, r7)


def main(argv=None):
    """Run everything, write the report and the figures."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    p.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    p.add_argument('--sweep-seeds', type=int, nargs='+', default=[0, 1])
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--out', default=os.path.join(REPO, 'docs', 'teleop_master.md'))
    p.add_argument('--figures', default=os.path.join(REPO, 'docs', 'figures'))
    p.add_argument('--json', help='also write the raw metrics as JSON')
    args = p.parse_args(argv)
    t0 = time.time()
    load0 = os.getloadavg()[0]
    jobs = [(n, ov, c, s) for n, (_, ov) in VARIANTS.items() for c in ('MBC3', 'MBC7')
            for s in args.seeds]
    for law, ov in SWEEP_LAWS.items():
        for field, values in SWEEP.items():
            for v in values:
                o = json.loads(json.dumps(ov))
                if field == 'mass':
                    o.setdefault('master_plant', {})['coupled_mass'] = v
                else:
                    o.setdefault('operator', {})[field] = v
                jobs += [(f'sweep:{law}:{field}:{v:g}', o, c, s) for c in ('MBC3', 'MBC7')
                         for s in args.sweep_seeds]
    for mg in MARGINS:
        jobs += [(f'margin:{mg:g}', {'force': {'band_margin': mg}}, c, s)
                 for c in ('MBC3', 'MBC7') for s in args.sweep_seeds]
    res = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for i, (n, c, s, m) in enumerate(pool.map(one, jobs)):
            res[(n, c, s)] = m
            if (i + 1) % 20 == 0:
                print(f'[teleop_master] {i + 1}/{len(jobs)} runs, {time.time() - t0:.0f} s',
                      file=sys.stderr, flush=True)
    run_wall = time.time() - t0
    load1 = os.getloadavg()[0]
    os.makedirs(args.figures, exist_ok=True)
    fig_new = os.path.join(args.figures, 'teleop_master.png')
    fig_old = os.path.join(args.figures, 'teleop_master_before.png')
    teleop_run_figure([dict(arrays({}, c), label=f'{c[-1]} modes, new defaults (seed 0)')
                       for c in ('MBC3', 'MBC7')], fig_new,
                      suptitle='E7 after issue 14: hand 0.55 kg / 6.5 N s/m / 135 N/m, '
                               'bands sized by the force step per sample')
    teleop_run_figure([dict(arrays(VARIANTS['before'][1], c),
                            label=f'{c[-1]} modes, before issue 14 (seed 0)')
                       for c in ('MBC3', 'MBC7')], fig_old,
                      suptitle='E7 before issue 14: massless hand 300 N/m, 10 N s/m, the '
                               "paper's bands 0.5 / 1.7 N")
    text = report(res, args, run_wall, load0, load1, len(jobs), fig_new, fig_old)
    with open(args.out, 'w') as fh:
        fh.write(text)
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump({' '.join(map(str, k)): v for k, v in res.items()}, fh, indent=1)
    print(f'wrote {args.out}, {fig_new}, {fig_old} ({time.time() - t0:.0f} s)')
    return 0


def _commit():
    try:
        out = subprocess.run(['git', '-C', REPO, 'rev-parse', '--short', 'HEAD'],
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(['git', '-C', REPO, 'status', '--porcelain', '--',
                                'pneumatic_pwm_ctrl'], capture_output=True, text=True).stdout
        return out + (' (with local changes)' if dirty.strip() else '')
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'


def pneumatic_stiffness(y=0.0, p_p=2e5, p_n=2e5):
    """Return K = k (A_P^2 P_P / V_P + A_N^2 P_N / V_N) of the sealed cylinder (N/m)."""
    mp = RigParams()
    vp = mp.area_p * (mp.stroke / 2 + y) + mp.dead_volume_p
    vn = mp.area_n * (mp.stroke / 2 - y) + mp.dead_volume_n
    return mp.polytropic * (mp.area_p ** 2 * p_p / vp + mp.area_n ** 2 * p_n / vn)


def interpretation(res, bands, step_rows, op):
    """Return the markdown lines that read the tables (numbers from this run)."""
    def m(name, c, k):
        return _mean(res, name, c, k)

    def act(name, c):
        return m(name, c, 'master_switches')

    def stiff(key, law='default'):
        return [m(f'sweep:{law}:stiffness:{v:g}', c, key) for v in SWEEP['stiffness']
                if v >= 300 for c in ('MBC3', 'MBC7')]
    kp = pneumatic_stiffness()
    full = step_rows[-1][1]
    half = min(r[1] for r in step_rows if r[0] in (2, 3, 4, 5))
    jump_full = full / (kp + op.stiffness) * 1e3
    jump_half = half / (kp + op.stiffness) * 1e3
    reach = op.stiffness * OperatorParams().amplitude
    return [
        '## Reading the tables', '',
        f"* **The paper's bands limit-cycle.** With the old massless hand the master "
        f"oscillates ({m('before', 'MBC3', 'master_vibration_free_rms_mm'):.2f} / "
        f"{m('before', 'MBC7', 'master_vibration_free_rms_mm'):.2f} mm RMS above 5 Hz in "
        "free motion, 3 / 7 modes); with the hand's mass on the handle the load cell sees "
        'part of every actuator force step at once and the relay dithers almost every '
        f"sample ({act('paper_bands', 'MBC3'):.0f} / {act('paper_bands', 'MBC7'):.0f} "
        'master switches in 20 s, the valves in an active mode on '
        f"{100 * m('paper_bands', 'MBC3', 'master_active_free_fraction'):.0f} / "
        f"{100 * m('paper_bands', 'MBC7', 'master_active_free_fraction'):.0f} % of the "
        'free-motion samples): '
        f"{m('paper_bands', 'MBC3', 'master_vibration_free_rms_mm'):.2f} / "
        f"{m('paper_bands', 'MBC7', 'master_vibration_free_rms_mm'):.2f} mm above 5 Hz.",
        f'* **Sized bands stop it.** With eps and beta sized by the force step per sample '
        f"the master switches {act('default', 'MBC3'):.0f} / {act('default', 'MBC7'):.0f} "
        'times and rests in M1 between isolated pulses (active on '
        f"{100 * m('default', 'MBC3', 'master_active_free_fraction'):.1f} / "
        f"{100 * m('default', 'MBC7', 'master_active_free_fraction'):.1f} % of the "
        'free-motion samples); the vibration above 5 Hz falls to '
        f"{m('default', 'MBC3', 'master_vibration_free_rms_mm'):.3f} / "
        f"{m('default', 'MBC7', 'master_vibration_free_rms_mm'):.3f} mm. What remains above "
        '5 Hz is not a cycle but the pulses themselves: in M1 the sealed cylinder is a '
        f'spring of K = k (A^2 P_P / V_P + A^2 P_N / V_N) = {kp:.0f} N/m (mid-stroke, 2 / 2 '
        'bar), so one pulse moves the master by about dtau / (K + k_h) = '
        f'{jump_full:.1f} mm (M6/M7) or {jump_half:.1f} mm (smallest half mode): it moves in '
        'steps.',
        f"* **The price is a dead band of the actuator's resolution.** A force error below "
        f'eps ({bands[3][0]:.1f} N with 3 modes, {bands[7][0]:.1f} N with 7 at 2 / 2 bar) '
        'is not corrected. The default hand pulls with at most about k_h x 14 mm = '
        f'{reach:.1f} N on the free master, so the 3-mode master almost never gets a pulse '
        f"({act('default', 'MBC3'):.0f} switches), lags the operator's intent by "
        f"{m('default', 'MBC3', 'intent_lag_free_mm'):.1f} mm RMS (the intent moves about "
        f'10 mm RMS) and never reaches the wall; 7 modes halve the dead band and the master '
        f"follows in steps (lag {m('default', 'MBC7', 'intent_lag_free_mm'):.1f} mm, "
        f"contact on {100 * m('default', 'MBC7', 'contact_fraction'):.1f} % of the run). "
        "With the paper's bands the master follows better on average (lag "
        f"{m('paper_bands', 'MBC3', 'intent_lag_free_mm'):.1f} / "
        f"{m('paper_bands', 'MBC7', 'intent_lag_free_mm'):.1f} mm) because it dithers. "
        'With one mode per 2 ms sample, 1.3 ms valves and this cylinder the master cannot '
        'be both free of a relay limit cycle and finer than its force step: the band '
        'margin table shows the trade-off (master switches at margin '
        + ', '.join(f"{mg:g}: {act(f'margin:{mg:g}', 'MBC3'):.0f} / "
                    f"{act(f'margin:{mg:g}', 'MBC7'):.0f}" for mg in MARGINS) + ').',
        '* **The hand decides how it feels.** Stiffness dominates the sweep: from 300 N/m '
        'up the hand pushes through the dead band, the master reaches the wall on '
        f'{100 * min(stiff("contact_fraction")):.0f}-{100 * max(stiff("contact_fraction")):.0f} '
        '% of the run and moves in steps, with '
        f'{min(stiff("master_vibration_free_rms_mm")):.2f}-'
        f'{max(stiff("master_vibration_free_rms_mm")):.2f} mm above 5 Hz (the paper\'s law: '
        f'{min(stiff("master_vibration_free_rms_mm", "paper_bands")):.2f}-'
        f'{max(stiff("master_vibration_free_rms_mm", "paper_bands")):.2f} mm) and '
        f'{min(stiff("master_switches")):.0f}-{max(stiff("master_switches")):.0f} master '
        "switches (the paper's law: "
        f'{min(stiff("master_switches", "paper_bands")):.0f}-'
        f'{max(stiff("master_switches", "paper_bands")):.0f}). Mass and damping: see the '
        'sweep.',
        "* **The slave's own rest cycle.** The slave's MBC uses the new default y'' (by "
        'differentiation), which limit-cycles at rest (E1: docs/reproduction.md, '
        'test/test_closed_loop.py): around a master that stands still it vibrates '
        f"{m('default', 'MBC3', 'slave_vibration_rms_mm'):.2f} / "
        f"{m('default', 'MBC7', 'slave_vibration_rms_mm'):.2f} mm RMS above 5 Hz with "
        f"{m('default', 'MBC3', 'slave_switches'):.0f} / "
        f"{m('default', 'MBC7', 'slave_switches'):.0f} switches (before: "
        f"{m('before', 'MBC3', 'slave_vibration_rms_mm'):.2f} / "
        f"{m('before', 'MBC7', 'slave_vibration_rms_mm'):.2f} mm, following the master's "
        "cycle). The paper's own MBC oscillates at rest too (Table VII: 5.1-5.3 mm p-p, "
        '31-43 Hz).', '']


def report(res, args, run_wall, load0, load1, n_jobs, fig_new, fig_old):
    """Return the markdown of docs/teleop_master.md."""
    fp, op = ForceParams(), OperatorParams()
    hand_mass = load_scenario('E7').build('master_plant').coupled_mass
    rel = os.path.relpath
    docs = os.path.dirname(os.path.abspath(args.out))
    t_open, step_rows = force_step_check()
    bands = bands_now()
    g = surface_step_gain(ForceParams())
    out = ['# The master force loop (E7): before and after', '',
           f'Generated by `python bench/teleop_master.py` on '
           f'{datetime.datetime.now():%Y-%m-%d %H:%M} at commit {_commit()}: {n_jobs} runs '
           f'of 20 s in {run_wall:.0f} s on {args.jobs} worker processes (machine load '
           f'average {load0:.1f} at the start, {load1:.1f} at the end). Seeds '
           f'{args.seeds} (tables: means), sweep seeds {args.sweep_seeds}. Do not edit by '
           'hand: rerun the command.', '',
           'Metrics (core.experiments.metrics.teleop_metrics, true positions): '
           '**master vibration** = '
           'RMS of the true master position above 5 Hz (4th-order Butterworth high-pass '
           'run forward and backward, so |H|^2: 0.5 at 5 Hz, 0.996 at 10 Hz, 6.5e-4 at '
           "2 Hz; the operator's intended motion is 0.75 Hz with a 0.5 Hz push), over the "
           'free-motion samples (y_s <= 14.5 mm) and over the run; **position RMS** of '
           'y_s - y_m in free motion and in contact; **contact force error** = RMS in '
           "contact of F_h + F_env (hand force on the master load cell plus the wall's "
           'force on the slave: 0 when the hand feels the wall exactly); **free force** = '
           'RMS of the hand force in free motion (0 for a transparent master); **master '
           "lag** = RMS in free motion of x_i - y_m, the operator's intended position "
           "(core.teleop.operator.OperatorIntent) minus the master's (0 for a transparent master; "
           'computed here, not by teleop_metrics, which has no intent); switches of the four '
           'valves of each actuator.', '',
           "## The operator's hand", '',
           f"F_h = k_h (x_i - y_m) + b_h (x_i' - y_m') on a hand mass m_h that grips the "
           f'handle: m_h = {hand_mass:g} kg, b_h = {op.damping:g} N s/m, k_h = '
           f'{op.stiffness:g} N/m (core/params.py OperatorParams). Source: van Beek, '
           'Bergmann Tiest, Mugge and Kappers 2015, "Haptic perception of force magnitude '
           'and its relation to postural arm dynamics in 3D", Sci. Rep. 5:18004, Fig. 3: '
           'an arm holding the handle of a haptic device, mass-damper-spring fit M = '
           '0.554 kg, B = 6.45 N s/m, K = 135 N/m (one trial of one participant, posture '
           'maintained). Tsuji, Morasso, Goto and Ito 1995 (hand impedance during '
           'maintained posture, Biol. Cybern. 72), Dolan, Friedman and Nagurka 1993 '
           '(IEEE SMC 23(3)), Hajian and Howe 1997 (fingertip), Kuchenbecker, Park and '
           'Niemeyer 2003 (wrist) and Speich et al. 2005 (hand on a telemanipulator) '
           'identify the same second-order model; their numbers were not at hand (the '
           'search tool returned abstracts only), so the ranges below are an ASSUMPTION '
           '(fingers to forearm, relaxed to co-contracted grip) and swept.', '',
           'The hand mass moves with the piston beyond the load cell '
           "(the master's plant.coupled_mass, which E7 sets): the master moves 0.9 + m_h "
           'kg and its load '
           "cell reads the hand's spring-damper force minus m_h y'' (Table XI: the "
           "master's tau_Ext is tau_h).", '',
           '## The force step per sample and the bands', '',
           f'One isolated 2 ms sample of mode Mi is open T_open = {1e3 * t_open:.1f} ms (1.3 '
           'ms opening, 0.2 ms closing delay) and moves the actuator force by M b_i '
           "T_open ((B3): tau' = M y'''). From the controller's model at 2 / 2 bar, "
           'mid-stroke, against a simulated one-sample pulse of the plant '
           '(analysis/forceloop.force_quantum, piston free, no friction or noise):', '',
           '| mode | model M b_i T_open (N) | simulated, end of pulse (N) | simulated, peak (N) |',
           '|---|---|---|---|']
    out += [f'| M{m} | {a:.2f} | {b:.2f} | {c:.2f} |' for m, a, b, c in step_rows]
    out += ['', f's_f of (B1) as implemented (10 Hz Butterworth, two backward differences, '
            f'w_f = {fp.omega:g} rad/s, xi = {fp.xi:g}) peaks at g = {g:.2f} times a force '
            "step (core.laws.force.surface_step_gain). The paper's bands (eps 0.5 N, beta 1.7 "
            'N) are smaller than g times any one-sample step, so from just outside the M1 '
            "band the relay's weakest action jumps across it: it cannot come to rest, "
            'and dithers. The rule of core/laws/force.py (force.band_rule force_step, the '
            'default): eps = max(0.5 N, g dtau_inner / 2), beta = max(1.7 N, g dtau_full '
            '- eps), from the model at the measured pressures every sample (dtau_inner: '
            'M6/M7 with 3 modes, the half modes of the profile with 7). At 2 / 2 bar: '
            f'3 modes eps {bands[3][0]:.2f} N; 7 modes eps {bands[7][0]:.2f} N, beta '
            f'{bands[7][1]:.2f} N. The load cell sees at once only m_h / (M + m_h) of an '
            "actuator force step and the rest through the hand's spring; the rule takes "
            'the whole step (the controller does not know the hand), so it is '
            'conservative.', '']
    cols = ('master vib. free (mm)', 'master vib. run (mm)', 'pos. RMS free (mm)',
            'pos. RMS contact (mm)', 'contact force err. (N)', 'free force (N)',
            'master lag free (mm)', 'peak env. force (N)', 'master sw.', 'slave sw.',
            'contact fraction', 'slave vib. run (mm)')
    out += ['## Before and after (seed means)', '',
            '| variant | modes | ' + ' | '.join(cols) + ' |',
            '|---|---|' + '---|' * len(cols)]
    for name, (desc, _) in VARIANTS.items():
        for c in ('MBC3', 'MBC7'):
            v = [_mean(res, name, c, k) for k in KEYS]
            lag = _mean(res, name, c, 'intent_lag_free_mm')
            out.append(f'| `{name}` | {c[-1]} | ' + ' | '.join(
                [_f(v[0], 3), _f(v[1], 3), _f(v[2]), _f(v[3]), _f(v[4]), _f(v[5]), _f(lag),
                 _f(v[6], 1), _f(v[7], 0), _f(v[8], 0), _f(v[11], 3), _f(v[12], 3)]) + ' |')
    out += ['']
    out += [f'* `{n}`: {d}' for n, (d, _) in VARIANTS.items()]
    out += ['', f'![E7 after]({rel(fig_new, docs)})', '', f'![E7 before]({rel(fig_old, docs)})',
            '']
    out += interpretation(res, bands, step_rows, op)
    out += ['## C16: 7 modes against 3', '',
            'Paper: 4792 -> 3782 switches (-21 %), position RMS -11 %. Rule of the '
            'reproduction: switches -10 % or more and position RMS -5.5 % or more.', '',
            '| variant | switches 3 -> 7 | master | slave | position RMS 3 -> 7 (mm) | C16 |',
            '|---|---|---|---|---|---|']
    for name in VARIANTS:
        ds, dr, ok, (s3, s7, r3, r7) = c16(res, name)
        ms = ' -> '.join(f'{_mean(res, name, c, "master_switches"):.0f}' for c in MBCS)
        ss = ' -> '.join(f'{_mean(res, name, c, "slave_switches"):.0f}' for c in MBCS)
        out.append(f'| `{name}` | {s3:.0f} -> {s7:.0f} ({100 * ds:+.0f} %) | {ms} | {ss} | '
                   f'{r3:.2f} -> {r7:.2f} ({100 * dr:+.0f} %) | '
                   f'{"holds" if ok else "does not hold"} |')
    out += ['', c16_text(res), '']
    out += ['', '## The band margin: holding against dithering', '',
            'force.band_margin scales the sized bands (default 1; sweep seeds '
            f'{args.sweep_seeds}, the default hand). 3 modes / 7 modes per cell.', '',
            '| margin | master vib. free (mm) | master lag free (mm) | free force (N) | '
            'pos. RMS free (mm) | contact force err. (N) | master sw. | contact fraction |',
            '|---|---|---|---|---|---|---|---|']
    for mg in MARGINS:
        name = f'margin:{mg:g}'
        cells = []
        for k, nd in (('master_vibration_free_rms_mm', 3), ('intent_lag_free_mm', 2),
                      ('free_force_rms_n', 2), ('position_rms_free_mm', 2),
                      ('contact_force_rms_n', 2), ('master_switches', 0),
                      ('contact_fraction', 3)):
            a, b = (_mean(res, name, c, k) for c in ('MBC3', 'MBC7'))
            cells.append(f'{_f(a, nd)} / {_f(b, nd)}')
        out.append(f'| {mg:g} | ' + ' | '.join(cells) + ' |')
    out += ['', '## Sensitivity to the hand (one parameter at a time, the others at the '
            'default)', '']
    scols = ('master vib. free (mm)', 'pos. RMS free (mm)', 'pos. RMS contact (mm)',
             'contact force err. (N)', 'free force (N)', 'master lag free (mm)', 'master sw.',
             'contact fraction')
    skeys = ('master_vibration_free_rms_mm', 'position_rms_free_mm', 'position_rms_contact_mm',
             'contact_force_rms_n', 'free_force_rms_n', 'intent_lag_free_mm', 'master_switches',
             'contact_fraction')
    for law in SWEEP_LAWS:
        out += [f'Law `{law}` (3 modes / 7 modes per cell):', '',
                '| hand parameter | value | ' + ' | '.join(scols) + ' |',
                '|---|---|' + '---|' * len(scols)]
        for field, values in SWEEP.items():
            for v in values:
                name = f'sweep:{law}:{field}:{v:g}'
                cells = []
                for k in skeys:
                    a, b = (_mean(res, name, c, k) for c in ('MBC3', 'MBC7'))
                    nd = 0 if k == 'master_switches' else (3 if k in (
                        'contact_fraction', 'master_vibration_free_rms_mm') else 2)
                    cells.append(f'{_f(a, nd)} / {_f(b, nd)}')
                out.append(f'| {field} | {v:g} | ' + ' | '.join(cells) + ' |')
        out += ['']
    return '\n'.join(out) + '\n'


if __name__ == '__main__':
    sys.exit(main())
