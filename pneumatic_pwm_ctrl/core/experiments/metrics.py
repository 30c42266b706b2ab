"""
The paper's metrics (MODEL.md s.14): RMS error, TNSS, switches, overshoot, steady/transient split.

One meaning per name (the runner's JSON, the bag report and the run summary): the
position metrics (``rms_mm``, ``rms_percent``, ``overshoot_mm``, ``max_overshoot_mm``,
the split's ``steady_*`` / ``transient_*``) are of the MEASURED position, the LVDT
signal the controller sees and the only one a rig's bag holds; the simulator's true
position gives the same keys prefixed ``true_`` (offline runs only).

* RMS tracking error in mm and in % of the reference amplitude (Tables VI, IX, X).
* TNSS: total switches of the four valves per second; a switch is one valve changing
  state (Sec. III footnote 1).
* Overshoot: after each step, the peak excursion past the new level (Table VIII).
* Steady/transient split (Tables VII-VIII): a step's transient ends at the first time
  after which |e| stays inside ``band`` (default 10 % of the step) for ``hold`` seconds
  (default 0.2 s); the rest of the step is steady state.  Steps that never settle are
  transient throughout.  Oscillation = mean over steps of the peak-to-peak steady error.
* At rest (:func:`rest_metrics`): per step, reached or not, and the error RMS,
  peak-to-peak and drift over its last second.
* Teleoperation (:func:`teleop_metrics`, E7): position RMS in free motion and in
  contact, contact force error, master vibration above 5 Hz (:func:`highpass_rms`),
  switches; the offline runner, the reproduction and the bag summary all call it.
* Safe state (:func:`safe_state_metrics`, MODEL.md s.14): the samples in which the
  controller's safety layer, not the law, set the duty (controller_state ``fault``
  != 0), as time, % of the run, trips (entries) and the first trip's time, per
  actuator; :func:`control_result` says whether the run is a control result at all.
"""

from typing import Optional

import numpy as np
from numpy.typing import ArrayLike


#: The keys of a position run (measured position) and their true-position twins.
POSITION_KEYS = ('rms_mm', 'rms_percent', 'tnss_hz', 'total_switches', 'overshoot_mm',
                 'max_overshoot_mm')
TRUE_KEYS = ('true_rms_mm', 'true_rms_percent', 'true_overshoot_mm', 'true_max_overshoot_mm')
#: The keys of a teleoperation run (:func:`teleop_metrics`).
TELEOP_KEYS = ('position_rms_mm', 'position_rms_free_mm', 'position_rms_contact_mm',
               'contact_force_rms_n', 'free_force_rms_n', 'peak_env_force_n',
               'master_vibration_rms_mm', 'master_vibration_free_rms_mm',
               'slave_vibration_rms_mm', 'master_switches', 'slave_switches', 'total_switches',
               'tnss_hz', 'contact_fraction')
#: The teleoperation keys that depend on the positions (the others count switches and
#: forces): an offline run also reports these of the simulator's true positions, as
#: ``true_<key>`` (teleop_truth_metrics).
TELEOP_POSITION_KEYS = ('position_rms_mm', 'position_rms_free_mm', 'position_rms_contact_mm',
                        'contact_force_rms_n', 'free_force_rms_n', 'master_vibration_rms_mm',
                        'master_vibration_free_rms_mm', 'slave_vibration_rms_mm',
                        'contact_fraction')
#: Every run also reports its simulated and wall time (s).
RUN_KEYS = ('simulated_s', 'wall_s')


def rms(e: np.ndarray) -> float:
    """Root mean square of an array."""
    e = np.asarray(e, dtype=float)
    return float(np.sqrt(np.mean(e * e))) if e.size else float('nan')


def switch_counts(valves: np.ndarray) -> np.ndarray:
    """Switches per valve for an (N, 4) array of valve states (starting from closed)."""
    v = np.asarray(valves, dtype=np.int16)
    if v.size == 0:
        return np.zeros(4, dtype=int)
    first = np.abs(v[0])
    return (first + np.abs(np.diff(v, axis=0)).sum(axis=0)).astype(int)


def total_switches(valves: np.ndarray) -> int:
    """Total valve switches of all four valves."""
    return int(switch_counts(valves).sum())


def tnss(valves: np.ndarray, duration: float) -> float:
    """Total number of switches per second (Hz)."""
    return total_switches(valves) / duration if duration > 0 else float('nan')


def step_segments(t: np.ndarray, ref_y: np.ndarray, min_step: float = 1e-6,
                  y0: Optional[float] = None) -> list:
    """
    Return [(start, end, from_level, to_level)] index ranges of the steps in ref_y.

    With ``y0`` (the initial position) the run's first segment counts as a step from
    y0 when it differs from the first level by more than min_step.
    """
    ref_y = np.asarray(ref_y)
    jumps = np.flatnonzero(np.abs(np.diff(ref_y)) > min_step) + 1
    bounds = list(jumps) + [len(ref_y)]
    segs = [(int(a), int(b), float(ref_y[a - 1]), float(ref_y[a]))
            for a, b in zip(bounds[:-1], bounds[1:])]
    if y0 is not None and len(ref_y) and abs(ref_y[0] - y0) > min_step:
        segs.insert(0, (0, int(bounds[0]), float(y0), float(ref_y[0])))
    return segs


def overshoots(t: np.ndarray, y: np.ndarray, ref_y: np.ndarray) -> list:
    """Overshoot (m, >= 0) after each step: max of (y - level) * sign(step)."""
    y = np.asarray(y)
    out = []
    for a, b, lo, hi in step_segments(t, ref_y, y0=y[0] if len(y) else None):
        direction = np.sign(hi - lo)
        out.append(max(0.0, float(np.max((y[a:b] - hi) * direction))))
    return out


def steady_transient_split(t: np.ndarray, y: np.ndarray, ref_y: np.ndarray, valves: np.ndarray,
                           band_fraction: float = 0.1, hold: float = 0.2) -> dict:
    """Tables VII-VIII metrics with the rule of the module docstring."""
    t = np.asarray(t)
    e = np.asarray(y) - np.asarray(ref_y)
    v = np.asarray(valves, dtype=np.int16)
    sw = np.concatenate([[0], np.abs(np.diff(v, axis=0)).sum(axis=1)])
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    steady = np.zeros(len(t), dtype=bool)
    ptp, over = [], []
    for a, b, lo, hi in step_segments(t, ref_y, y0=float(np.asarray(y)[0])):
        band = band_fraction * abs(hi - lo)
        outside = np.flatnonzero(np.abs(e[a:b]) > band)
        settle = a if outside.size == 0 else a + int(outside[-1]) + 1
        need = max(1, int(round(hold / dt))) if dt else 1
        if b - settle >= need:
            steady[settle:b] = True
            ptp.append(float(np.ptp(e[settle:b])))
        over.append(max(0.0, float(np.max((np.asarray(y)[a:b] - hi) * np.sign(hi - lo)))))
    trans = ~steady
    n_steady, n_trans = steady.sum(), trans.sum()
    return {
        'steady_rms_mm': rms(e[steady]) * 1e3 if n_steady else float('nan'),
        'steady_mean_abs_mm': float(np.mean(np.abs(e[steady]))) * 1e3 if n_steady
        else float('nan'),
        'steady_oscillation_mm': float(np.mean(ptp)) * 1e3 if ptp else float('nan'),
        'steady_tnss_hz': float(sw[steady].sum() / (n_steady * dt)) if n_steady else float('nan'),
        'steady_fraction': float(n_steady / len(t)) if len(t) else float('nan'),
        'transient_overshoot_mm': float(np.mean(over)) * 1e3 if over else float('nan'),
        'transient_tnss_hz': float(sw[trans].sum() / (n_trans * dt)) if n_trans else float('nan'),
        'settle_rule': f'|e| <= {band_fraction:g} x step for the rest of the step, '
                       f'>= {hold:g} s',
    }


def settles(t: np.ndarray, y: np.ndarray, ref_y: np.ndarray, band: float) -> list:
    """For each step, True if |e| ends inside ``band`` (m) and stays until the next step."""
    e = np.asarray(y) - np.asarray(ref_y)
    res = []
    for a, b, _, _ in step_segments(t, ref_y, y0=float(np.asarray(y)[0])):
        outside = np.flatnonzero(np.abs(e[a:b]) > band)
        res.append(bool(outside.size == 0 or outside[-1] < (b - a) - 1))
    return res


def tracking_metrics(t: np.ndarray, y: np.ndarray, ref_y: np.ndarray, amplitude: float,
                     prefix: str = '') -> dict:
    """
    Return rms_mm, rms_percent, overshoot_mm (mean over steps), max_overshoot_mm of y.

    ``prefix`` goes in front of every key ('true_' for the simulator's true position).
    """
    e = np.asarray(y) - np.asarray(ref_y)
    ov = overshoots(t, y, ref_y)
    r = rms(e)
    return {
        f'{prefix}rms_mm': r * 1e3,
        f'{prefix}rms_percent': 100.0 * r / amplitude if amplitude else float('nan'),
        f'{prefix}overshoot_mm': float(np.mean(ov)) * 1e3 if ov else 0.0,
        f'{prefix}max_overshoot_mm': float(np.max(ov)) * 1e3 if ov else 0.0,
    }


def switching_metrics(valves: np.ndarray, duration: float) -> dict:
    """Return tnss_hz and total_switches of an (N, 4) valve series lasting duration s."""
    return {'tnss_hz': tnss(valves, duration), 'total_switches': total_switches(valves)}


def sample_duration(t: np.ndarray) -> float:
    """Return the time a series of samples t covers: N sample periods."""
    t = np.asarray(t)
    return float(t[-1] - t[0] + (t[1] - t[0])) if len(t) > 1 else 0.0


def position_metrics(t: np.ndarray, y: np.ndarray, ref_y: np.ndarray, valves: np.ndarray,
                     amplitude: float, y_true: Optional[np.ndarray] = None) -> dict:
    """
    Compute the runner's keys from the measured position y (module docstring).

    rms_mm, rms_percent, overshoot_mm, max_overshoot_mm, tnss_hz, total_switches;
    with ``y_true`` also true_rms_mm, true_rms_percent, true_overshoot_mm and
    true_max_overshoot_mm.
    """
    out = tracking_metrics(t, y, ref_y, amplitude)
    out.update(switching_metrics(valves, sample_duration(t)))
    if y_true is not None:
        out.update(tracking_metrics(t, y_true, ref_y, amplitude, prefix='true_'))
    return out


def amplitude_from_reference(ref_y: ArrayLike) -> float:
    """
    Return the amplitude (m) a reference implies: the median step size if it jumps.

    A reference with jumps (steps, the sawtooth's return) gives the median jump size
    (E1 40 mm, E2 15 mm, E3 and E4 70 mm); a smooth one gives half its peak-to-peak
    range (the E5 sine: 20 mm).  These are the scenarios' ``amplitude`` values.  A jump
    is a sample-to-sample change above 20 x the median one and 0.1 mm, and at least a
    tenth of the largest (so the ramps of a table of steps and ramps are not jumps).
    """
    ref_y = np.asarray(ref_y, dtype=float)
    if ref_y.size < 2:
        return float('nan')
    jumps = np.abs(np.diff(ref_y))
    big = jumps[jumps > max(1e-4, 20 * np.median(jumps))]
    big = big[big >= 0.1 * big.max()] if big.size else big
    if big.size:
        return float(np.median(big))
    return float(np.ptp(ref_y) / 2)


def rest_metrics(t: np.ndarray, y: np.ndarray, ref_y: np.ndarray,
                 valves: Optional[np.ndarray] = None, window: float = 1.0,
                 reach_fraction: float = 0.1) -> dict:
    """
    Return the error at rest after each step: reached, bounded, drifting.

    For each step of ``ref_y`` (:func:`step_segments`) at least 2 ``window`` long:
    ``reached`` if |e| comes inside ``reach_fraction`` x step (the 10 % band of the
    Tables VII-VIII split) at some time in the step; over the step's last ``window``
    seconds ("at rest") the RMS and peak-to-peak of e, the drift (mean of e over the
    window's second half minus its first half) and, with ``valves``, the switches per
    second.  Returns the worst step of each (max RMS, max p-p, max |drift|), the mean
    RMS and p-p, the count of steps and of steps reached, and the per-step rows.
    """
    t = np.asarray(t)
    y = np.asarray(y, dtype=float)
    e = y - np.asarray(ref_y, dtype=float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    n_win = int(round(window / dt)) if dt else 0
    v = None if valves is None else np.asarray(valves, dtype=np.int16)
    rows = []
    for a, b, lo, hi in step_segments(t, ref_y, y0=float(y[0]) if len(y) else None):
        if n_win < 2 or b - a < 2 * n_win:
            continue
        seg = e[b - n_win:b]
        half = n_win // 2
        row = {'t_start': float(t[a]), 'step_mm': (hi - lo) * 1e3,
               'reached': bool(np.min(np.abs(e[a:b])) <= reach_fraction * abs(hi - lo)),
               'rms_mm': rms(seg) * 1e3, 'ptp_mm': float(np.ptp(seg)) * 1e3,
               'drift_mm': float(abs(seg[half:].mean()) - abs(seg[:half].mean())) * 1e3}
        if v is not None:
            sw = np.abs(np.diff(v[b - n_win:b], axis=0)).sum()
            row['tnss_hz'] = float(sw) / (n_win * dt)
        rows.append(row)
    if not rows:
        return {'steps': 0, 'reached': 0, 'rows': []}
    out = {'steps': len(rows), 'reached': sum(r['reached'] for r in rows),
           'rest_rms_mm': max(r['rms_mm'] for r in rows),
           'rest_rms_mean_mm': float(np.mean([r['rms_mm'] for r in rows])),
           'rest_ptp_mm': max(r['ptp_mm'] for r in rows),
           'rest_ptp_mean_mm': float(np.mean([r['ptp_mm'] for r in rows])),
           'rest_drift_mm': max(r['drift_mm'] for r in rows),
           'window_s': window, 'rows': rows}
    if v is not None:
        out['rest_tnss_hz'] = float(np.mean([r['tnss_hz'] for r in rows]))
    return out


#: Master vibration: RMS of the position above this frequency (Hz); the operator's
#: intended motion (about 0.75 Hz, its windowing and the 0.5 Hz push) lies below it.
VIBRATION_CUTOFF_HZ = 5.0


def highpass_rms(x: np.ndarray, dt: float, cutoff: float = VIBRATION_CUTOFF_HZ,
                 order: int = 4) -> float:
    """
    Return the RMS of x above ``cutoff`` Hz: zero-phase Butterworth high-pass, then RMS.

    A 4th-order Butterworth applied forward and backward (scipy sosfiltfilt, so |H|^2:
    gain 0.5 at the cutoff, 0.996 at twice it, 6.5e-4 at 0.4 times it); the mean is
    removed first.  A pure sine of amplitude A well above the cutoff gives A / sqrt(2),
    well below it about 0.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 3 * (2 * order + 1) or not dt > 0:
        return float('nan')
    return rms(highpass(x, dt, cutoff, order))


def highpass(x: np.ndarray, dt: float, cutoff: float = VIBRATION_CUTOFF_HZ,
             order: int = 4) -> np.ndarray:
    """Return x high-passed as in :func:`highpass_rms` (the signal, not its RMS)."""
    from scipy.signal import butter, sosfiltfilt
    x = np.asarray(x, dtype=float)
    sos = butter(order, cutoff, btype='highpass', fs=1.0 / dt, output='sos')
    return sosfiltfilt(sos, x - x.mean())


def teleop_metrics(t: np.ndarray, master: dict, slave: dict, wall_position: float) -> dict:
    """
    Return the metrics of a force-position teleoperation run (E7) from plain arrays.

    ``master`` and ``slave`` are dicts of per-sample arrays: ``y`` (the measured
    position, m: the LVDT signal, the one a bag holds; one name, one meaning, as
    position_metrics), ``force`` (load cell, N along +y: on the master the hand's push,
    on the slave the wall's force) and ``valves`` ((N, 4) states).  The offline
    runner adds the simulator's truth with :func:`teleop_truth_metrics`.
    ``wall_position`` (m): the slave is in
    contact while y_s > wall_position.  Keys (no percentage of an amplitude: the
    operator's motion has none):

    * ``position_rms_mm``, ``position_rms_free_mm``, ``position_rms_contact_mm``: RMS of
      y_s - y_m over the run, in free motion, in contact.
    * ``contact_force_rms_n``: RMS in contact of F_h + F_env (master load cell plus
      slave load cell: zero when the hand feels exactly the wall's force);
      ``free_force_rms_n``: RMS of the hand force in free motion (zero for a
      transparent master); ``peak_env_force_n``: the largest wall force.
    * ``master_vibration_rms_mm``: RMS of the master position above 5 Hz
      (:func:`highpass_rms`), over the run; ``master_vibration_free_rms_mm`` over the
      free-motion samples only (same filtered signal); ``slave_vibration_rms_mm``.
    * ``master_switches``, ``slave_switches``, ``total_switches``, ``tnss_hz`` (both
      actuators, per second), ``contact_fraction`` (of the samples).
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return {}
    dt = float(t[1] - t[0])
    duration = len(t) * dt
    ym = np.asarray(master['y'], dtype=float)
    ys = np.asarray(slave['y'], dtype=float)
    e_p = ys - ym
    contact = ys > wall_position
    free = ~contact
    f_h = np.asarray(master['force'], dtype=float)
    f_env = np.asarray(slave['force'], dtype=float)
    e_f = f_h + f_env
    sw_m, sw_s = total_switches(master['valves']), total_switches(slave['valves'])
    nan = float('nan')
    vib_m = highpass(ym, dt) if len(ym) > 27 else np.full(len(ym), nan)
    return {
        'position_rms_mm': rms(e_p) * 1e3,
        'position_rms_free_mm': rms(e_p[free]) * 1e3 if free.any() else nan,
        'position_rms_contact_mm': rms(e_p[contact]) * 1e3 if contact.any() else nan,
        'contact_force_rms_n': rms(e_f[contact]) if contact.any() else nan,
        'free_force_rms_n': rms(f_h[free]) if free.any() else nan,
        'peak_env_force_n': float(max(0.0, -np.min(f_env))),
        'master_vibration_rms_mm': rms(vib_m) * 1e3,
        'master_vibration_free_rms_mm': rms(vib_m[free]) * 1e3 if free.any() else nan,
        'slave_vibration_rms_mm': highpass_rms(ys, dt) * 1e3,
        'master_switches': sw_m,
        'slave_switches': sw_s,
        'total_switches': sw_m + sw_s,
        'tnss_hz': (sw_m + sw_s) / duration,
        'contact_fraction': float(contact.mean()),
    }


def teleop_truth_metrics(t: np.ndarray, master: dict, slave: dict,
                         wall_position: float) -> dict:
    """Return ``true_<key>`` of TELEOP_POSITION_KEYS from the true positions ``y_true``."""
    truth = teleop_metrics(t, dict(master, y=master['y_true']), dict(slave, y=slave['y_true']),
                           wall_position)
    return {f'true_{k}': truth[k] for k in TELEOP_POSITION_KEYS if k in truth}


#: A run whose controller spent more than this share (%) of its samples in a safe
#: state (any actuator) is not a control result: its tracking metrics score the safety
#: layer, not the law (``pneumatic_experiment`` exits with status 3).
SAFE_STATE_LIMIT_PERCENT = 1.0
#: The keys of :func:`safe_state_metrics` (the pair's prefixed master_ / slave_).
SAFE_STATE_KEYS = ('safe_state_s', 'safe_state_percent', 'safe_state_trips', 'first_trip_s')


def safe_state_metrics(fault: np.ndarray, dt: float, prefix: str = '') -> dict:
    """
    Return the safe-state keys of one actuator from its per-sample fault codes.

    ``safe_state_s``: samples with fault != 0 times the sample period dt (s);
    ``safe_state_percent``: their share of the samples (%); ``safe_state_trips``: how
    often the safe state was entered (a run starting in it counts one);
    ``first_trip_s``: time of the first such sample from the run's start (None if
    none).  ``prefix`` goes in front of every key ('master_', 'slave_').
    """
    on = np.asarray(fault) != 0
    n = len(on)
    idx = np.flatnonzero(on)
    trips = int(np.count_nonzero(np.diff(on.astype(np.int8), prepend=np.int8(0)) == 1))
    return {
        f'{prefix}safe_state_s': float(len(idx) * dt),
        f'{prefix}safe_state_percent': 100.0 * len(idx) / n if n else None,
        f'{prefix}safe_state_trips': trips,
        f'{prefix}first_trip_s': float(idx[0] * dt) if len(idx) else None,
    }


def safe_state_causes(fault: np.ndarray, dt: float) -> dict:
    """
    Return {cause: seconds} of the safe-state samples of one actuator, by cause.

    ``fault``: per-sample codes (core.safety.guard.FAULT_CODES); only the causes present.
    For the summary's warning line: which watchdog or limit it was.
    """
    from ..safety.guard import FAULT_NAMES
    codes, counts = np.unique(np.asarray(fault), return_counts=True)
    return {FAULT_NAMES.get(int(c), f'code {int(c)}'): float(n * dt)
            for c, n in zip(codes, counts) if c != 0}


def control_result(metrics: dict) -> Optional[bool]:
    """
    Tell whether a run's metrics are a control result (see SAFE_STATE_LIMIT_PERCENT).

    False when any ``*safe_state_percent`` key exceeds the limit; True when every one
    is within it; None when the run carries no safe-state record (an old bag).
    """
    shares = [v for k, v in metrics.items() if k.endswith('safe_state_percent')]
    if not shares or any(v is None for v in shares):
        return None
    return all(v <= SAFE_STATE_LIMIT_PERCENT for v in shares)


def report_keys(kind: str, true: bool = False) -> tuple:
    """
    Return the metric keys a run of ``kind`` ('position' | 'teleop') reports, in order.

    The run's own metrics, its safe-state keys (per actuator for a pair), whether it is
    a control result, and its times; ``true`` adds the true-position twins (offline).
    """
    if kind == 'teleop':
        own = TELEOP_KEYS + tuple(f'{side}_{k}' for side in ('master', 'slave')
                                  for k in SAFE_STATE_KEYS)
    else:
        own = POSITION_KEYS + (TRUE_KEYS if true else ()) + SAFE_STATE_KEYS
    return own + ('control_result',) + RUN_KEYS
