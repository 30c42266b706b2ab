"""
The paper's metrics of a RunView, with the keys of ``pneumatic_experiment --json``.

Definitions and code are those of :mod:`pneumatic_pwm_ctrl.core.experiments.metrics` (the offline
runner's), so one name means one thing in the runner's JSON, the bag report and the
docs.  Position runs:

* ``rms_mm`` / ``rms_percent``: RMS of e = y - y_d over the run, in mm and in % of the
  scenario amplitude, y the MEASURED position (joint_states: what the controller sees
  and what a rig's bag holds).
* ``overshoot_mm`` / ``max_overshoot_mm``: mean / largest over the steps of the peak
  excursion of the measured position past the new level.
* ``tnss_hz``: valve switches of all four valves per second; ``total_switches`` the
  count (a valve's first state counts from closed), counted on the valve_command series.
* Tables VII-VIII split (``steady_*``, ``transient_*``, measured position): a step's
  transient ends when |e| stays inside ``band_fraction`` x step (10 %) for the rest of
  the step, at least 0.2 s; the rest of the step is steady state.
* ``true_rms_mm``, ``true_rms_percent``, ``true_overshoot_mm``, ``true_max_overshoot_mm``:
  the same of the simulator's true position, where the view has it (a RunResult; a bag
  does not).  LVDT noise sigma_y moves the RMS by at most rms(noise) ~ sigma_y
  (Minkowski), typically by sigma_y^2 / (2 RMS), an overshoot (a maximum) by a few
  sigma_y.
* At rest (``rest_*``, core.experiments.metrics.rest_metrics): over the last 1 s of each step at
  least 2 s long, the worst and mean RMS and peak-to-peak of e, the worst drift (mean
  of the window's second half minus its first), the switches per second, and the
  fraction of steps whose error came inside 10 % of the step.

Teleoperation runs also get every key of core.experiments.metrics.teleop_metrics (position RMS in
free motion and in contact, master vibration above 5 Hz, free-motion hand force, ...).

* ``safe_state_s``, ``safe_state_percent``, ``safe_state_trips``, ``first_trip_s``
  (the pair: ``master_*``, ``slave_*``) and ``control_result``: the samples the
  controller's safety layer set the duty (controller_state ``fault`` != 0;
  core.experiments.metrics.safe_state_metrics); None for a bag without that field.

Teleoperation keys (``teleop_metrics``) are unchanged here: ``true`` picks the true
positions of a RunResult for them.
"""

import math

import numpy as np

from ..core.experiments import metrics as cm

RUNNER_KEYS = cm.POSITION_KEYS[:5] + cm.RUN_KEYS + ('control_result',)
TELEOP_KEYS = cm.TELEOP_KEYS + tuple(
    f'{side}_{k}' for side in ('master', 'slave') for k in cm.SAFE_STATE_KEYS)
POSITION_KEYS = cm.SAFE_STATE_KEYS
SPLIT_KEYS = ('steady_rms_mm', 'steady_mean_abs_mm', 'steady_oscillation_mm',
              'steady_tnss_hz', 'transient_overshoot_mm', 'transient_tnss_hz')
BAND_FRACTION = 0.1
HOLD_S = 0.2


def _switches(act):
    """Return (total switches, duration s) of an actuator's valve_command series."""
    if act.valves is None or len(act.valves) == 0:
        return None, None
    vt = act.valve_t if act.valve_t is not None else act.t
    dt = float(np.median(np.diff(vt))) if len(vt) > 1 else act.dt
    return cm.total_switches(act.valves), len(act.valves) * dt


def _duration(act):
    return act.n * act.dt if act.n > 1 else 0.0


def safe_state(act, prefix=''):
    """Return the safe-state keys of one actuator (None values without a fault record)."""
    if act.fault is None or act.n < 1:
        return {f'{prefix}{k}': None for k in cm.SAFE_STATE_KEYS}
    return cm.safe_state_metrics(act.fault, act.dt if act.n > 1 else 0.0, prefix)


def position_metrics(view, band_fraction=BAND_FRACTION, hold=HOLD_S):
    """Return the runner's keys plus the steady/transient split for a position run."""
    act = view.main
    out = {k: None for k in RUNNER_KEYS}
    out['simulated_s'] = _duration(act)
    out['wall_s'] = view.wall_s
    out.update(safe_state(act))
    out['control_result'] = cm.control_result(out)
    sw, dur = _switches(act)
    if sw is not None:
        out.update(cm.switching_metrics(act.valves, dur))
    if act.ref is None or act.n < 2:
        return out
    ref_y = act.ref[:, 0]
    ok = np.isfinite(ref_y)
    y, ref_y, t = act.y[ok], ref_y[ok], act.t[ok]
    if len(t) < 2:
        return out
    amp = view.amplitude if view.amplitude and math.isfinite(view.amplitude) else None
    out.update(cm.tracking_metrics(t, y, ref_y, amp))
    if out['rms_percent'] is not None and not math.isfinite(out['rms_percent']):
        out['rms_percent'] = None
    if act.y_true is not None:
        out.update(cm.tracking_metrics(t, act.y_true[ok], ref_y, amp, prefix='true_'))
    valves = act.valves_sampled()
    if valves is not None and cm.step_segments(t, ref_y):
        split = cm.steady_transient_split(t, y, ref_y, valves[ok], band_fraction, hold)
        out.update(split)
        out.update(rest_keys(cm.rest_metrics(t, y, ref_y, valves[ok])))
    return out


def rest_keys(rest):
    """Return the scalar ``rest_*`` keys of core.experiments.metrics.rest_metrics."""
    keys = ('rest_rms_mm', 'rest_rms_mean_mm', 'rest_ptp_mm', 'rest_ptp_mean_mm',
            'rest_drift_mm', 'rest_tnss_hz')
    out = {k: rest[k] for k in keys if k in rest}
    if rest.get('steps'):
        out['rest_reached_fraction'] = rest['reached'] / rest['steps']
    return out


def teleop_metrics(view, true=True):
    """Return core.experiments.metrics.teleop_metrics of a master/slave RunView (and its times)."""
    m, s = view.actuators['master'], view.actuators['slave']
    out = {k: None for k in cm.TELEOP_KEYS}
    out['simulated_s'] = _duration(m)
    out['wall_s'] = view.wall_s
    out.update(safe_state(m, 'master_'))
    out.update(safe_state(s, 'slave_'))
    out['control_result'] = cm.control_result(out)
    if m.n < 2 or m.force is None or s.force is None or m.valves is None or s.valves is None:
        return out
    n = min(m.n, s.n, len(m.valves), len(s.valves))
    ma = {'y': m.y[:n], 'force': m.force[:n], 'valves': m.valves[:n]}
    sa = {'y': s.y[:n], 'force': s.force[:n], 'valves': s.valves[:n]}
    pair = cm.teleop_metrics(m.t[:n], ma, sa, view.wall_position)
    if true and m.y_true is not None and s.y_true is not None:
        ma['y_true'], sa['y_true'] = m.y_true[:n], s.y_true[:n]
        pair.update(cm.teleop_truth_metrics(m.t[:n], ma, sa, view.wall_position))
    out.update({k: clean(v) for k, v in pair.items()})
    return out


def view_metrics(view, true=True):
    """Return the metrics of a RunView of either kind (``true``: teleoperation only)."""
    if view.kind == 'teleop':
        return teleop_metrics(view, true)
    return position_metrics(view)


def clean(v):
    """Return v as a JSON-safe value (numpy scalars to Python, NaN and inf to None)."""
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        v = float(v)
        return v if math.isfinite(v) else None
    return v
