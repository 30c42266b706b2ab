"""
Tune the SC3/SC7 thresholds once on E1 (docs/EXPERIMENTS.md): grid, criterion, result.

Fixed (the lead's stated assumptions in core/params.py SCParams): surface
s = e'' + 2 w e' + w^2 e (``sc.integral`` false), w = 60 rad/s, dwell 40 ms; the
estimator defaults (y'' by differentiation of the filtered position).

Grid: eps in ``EPS_GRID`` (m/s^2) x beta in ``BETA_GRID`` with beta >= 2 eps (beta = eps
would delete the half-mode band and make SC7 identical to SC3).  SC3 does not use beta,
so it runs once per eps.  Every point runs on E1 with the seeds ``SEEDS``.

Criterion, in three stages, from what the paper says of its own rig and nothing that
is later judged (no E2/E3 numbers, no switching rate):

1. Comparable E1 RMS (Table VI: "the RMS values of the tracking error for each
   controller are very close"; docs/EXPERIMENTS.md):

       J(eps, beta) = max(|RMS_SC3 - RMS_MBC|, |RMS_SC7 - RMS_MBC|) / RMS_MBC <= J_MAX,
       RMS_MBC = (RMS_MBC3 + RMS_MBC7) / 2, all RMS values seed means,

   J_MAX = 3.2 %, the spread of the paper's own four E1 RMS values (6.2-6.4 mm).  This
   alone does not pick eps: most of the grid passes, because the E1 RMS is made by
   the 4 cm step transients, which the thresholds hardly change.
2. Bounded rest behaviour of the order of the paper's Table VII, the same limits the
   closed-loop test puts on every law (test/test_closed_loop.py imports them): at
   rest, over the last 1 s of each E1 step (core.experiments.metrics.rest_metrics; seed means),
   the mean over the steps of the error RMS <= 2 x 0.8 mm, every step's RMS <= 3 x
   0.8 mm and peak-to-peak <= 1.5 x 5.3 mm (0.8 and 5.3 mm: Table VII's largest
   steady RMS and oscillation, MBC3 and MBC7), and no drift away from the level over
   1 mm (``REST_LIMITS``), for SC3 and SC7.  One envelope for all laws, not the SC
   rows of Table VII: those would build "SC is more precise at rest than MBC" (C5)
   into the tuning.  A limit cycle at rest is allowed (the paper's SC3 switches
   148 Hz at rest): no switching rate enters.
3. Among the points passing 1 and 2, the smallest J (the paper's stated criterion);
   ties: the smaller eps, then the smaller beta.  If no point passes 2, the point of
   stage 1 whose worst rest ratio (metric / limit) is smallest.

The report shows J, the rest metrics and the SC switching for the whole grid, and the
comparisons under other thresholds (the ``sc_*`` ablations).
"""

import itertools

import numpy as np

from .paper import TABLE_VI, TABLE_VII

EPS_GRID = (0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0)
BETA_GRID = (5.0, 10.0, 20.0, 30.0, 50.0, 70.0, 100.0, 150.0)
SEEDS = (0, 1, 2)
MIN_BETA_RATIO = 2.0
_PAPER_E1 = [TABLE_VI[c]['rms_mm'] for c in TABLE_VI]
#: Stage 1: the spread of the paper's own four E1 RMS values, (6.4 - 6.2) / 6.325.
J_MAX = round((max(_PAPER_E1) - min(_PAPER_E1)) / float(np.mean(_PAPER_E1)), 3)
#: Stage 2 (and the closed-loop test): limits at rest from Table VII's largest values.
_RMS = max(TABLE_VII[c]['steady_rms_mm'] for c in TABLE_VII)
_PTP = max(TABLE_VII[c]['steady_oscillation_mm'] for c in TABLE_VII)
REST_LIMITS = {'rest_rms_mean_mm': round(2.0 * _RMS, 3), 'rest_rms_mm': round(3.0 * _RMS, 3),
               'rest_ptp_mm': round(1.5 * _PTP, 3), 'rest_drift_mm': 1.0}
REST_TEXT = (f'mean RMS <= {REST_LIMITS["rest_rms_mean_mm"]:g} mm, every step RMS <= '
             f'{REST_LIMITS["rest_rms_mm"]:g} mm and p-p <= {REST_LIMITS["rest_ptp_mm"]:g} '
             f'mm, drift <= {REST_LIMITS["rest_drift_mm"]:g} mm')
#: What the report calls a limit cycle at rest (descriptive only: not part of the rule).
LIMIT_CYCLE_HZ = 50.0


def grid():
    """Return the (eps, beta) points of the scan."""
    return [(e, b) for e, b in itertools.product(EPS_GRID, BETA_GRID)
            if b >= MIN_BETA_RATIO * e]


def jobs(make_job, seeds=SEEDS):
    """Return the Jobs of the scan (key ('TUNE', ctrl, 'default', param, seed))."""
    out = []
    for s in seeds:
        for c in ('MBC3', 'MBC7'):
            out.append(make_job(('TUNE', c, 'default', None, s), 'E1', c, s))
        for e in EPS_GRID:
            out.append(make_job(('TUNE', 'SC3', 'default', (e, None), s), 'E1', 'SC3', s,
                                {'sc': {'epsilon': e, 'beta': max(e, BETA_GRID[-1])}}))
        for e, b in grid():
            out.append(make_job(('TUNE', 'SC7', 'default', (e, b), s), 'E1', 'SC7', s,
                                {'sc': {'epsilon': e, 'beta': b}}))
    return out


def _rest_ratio(mean, ctrl, param):
    """Return the worst ratio metric / limit of the rest limits at one scan point."""
    return max(mean(ctrl, param, k) / lim for k, lim in REST_LIMITS.items())


def evaluate(mean):
    """
    Return the scan table and the choice.

    ``mean(ctrl, param, metric)`` gives the seed-mean of a metric of a scan run
    (param None for MBC, (eps, None) for SC3, (eps, beta) for SC7); the runs need
    ``rms_mm``, ``tnss_hz``, ``steady_tnss_hz`` and the ``rest_*`` keys of
    analysis.metrics.position_metrics.
    """
    rms_mbc = 0.5 * (mean('MBC3', None, 'rms_mm') + mean('MBC7', None, 'rms_mm'))
    rows = []
    for e, b in grid():
        p3, p7 = (e, None), (e, b)
        r3, r7 = mean('SC3', p3, 'rms_mm'), mean('SC7', p7, 'rms_mm')
        j = max(abs(r3 - rms_mbc), abs(r7 - rms_mbc)) / rms_mbc
        ratio = max(_rest_ratio(mean, 'SC3', p3), _rest_ratio(mean, 'SC7', p7))
        rows.append({'epsilon': e, 'beta': b, 'J': j, 'rms_sc3_mm': r3, 'rms_sc7_mm': r7,
                     'tnss_sc3_hz': mean('SC3', p3, 'tnss_hz'),
                     'tnss_sc7_hz': mean('SC7', p7, 'tnss_hz'),
                     'steady_tnss_sc3_hz': mean('SC3', p3, 'steady_tnss_hz'),
                     'rest_tnss_sc3_hz': mean('SC3', p3, 'rest_tnss_hz'),
                     'rest_tnss_sc7_hz': mean('SC7', p7, 'rest_tnss_hz'),
                     'rest_rms_sc3_mm': mean('SC3', p3, 'rest_rms_mean_mm'),
                     'rest_ptp_sc3_mm': mean('SC3', p3, 'rest_ptp_mean_mm'),
                     'rest_rms_sc7_mm': mean('SC7', p7, 'rest_rms_mean_mm'),
                     'rest_ptp_sc7_mm': mean('SC7', p7, 'rest_ptp_mean_mm'),
                     'rest_rms_worst_sc3_mm': mean('SC3', p3, 'rest_rms_mm'),
                     'rest_rms_worst_sc7_mm': mean('SC7', p7, 'rest_rms_mm'),
                     'rest_ptp_worst_sc3_mm': mean('SC3', p3, 'rest_ptp_mm'),
                     'rest_ptp_worst_sc7_mm': mean('SC7', p7, 'rest_ptp_mm'),
                     'rest_ratio': ratio, 'stage1': j <= J_MAX, 'stage2': ratio <= 1.0})
    ok1 = [r for r in rows if r['stage1']]
    ok2 = [r for r in ok1 if r['stage2']]
    if ok2:
        best = min(ok2, key=lambda r: (r['J'], r['epsilon'], r['beta']))
    else:   # nothing bounded enough at rest: the least unbounded point of stage 1
        best = min(ok1 or rows, key=lambda r: (r['rest_ratio'], r['J']))
    return {
        'rms_mbc_mm': rms_mbc,
        'rms_mbc3_mm': mean('MBC3', None, 'rms_mm'),
        'rms_mbc7_mm': mean('MBC7', None, 'rms_mm'),
        'tnss_mbc3_hz': mean('MBC3', None, 'tnss_hz'),
        'tnss_mbc7_hz': mean('MBC7', None, 'tnss_hz'),
        'rows': rows,
        'best': best,
        'n_within_2pct': len(ok1),      # key kept for the report: points passing stage 1
        'n_stage1': len(ok1),
        'n_stage2': len(ok2),
        'n_points': len(rows),
        'j_max': J_MAX,
        'rest_limits': REST_LIMITS,
        'criterion': (f'J = max(|RMS_SC3 - RMS_MBC|, |RMS_SC7 - RMS_MBC|) / RMS_MBC <= '
                      f"{100 * J_MAX:g} % on E1 (seed means, beta >= 2 eps; the paper's own "
                      'E1 spread); then at rest (last 1 s of each E1 step, SC3 and SC7) '
                      f"{REST_TEXT} (2x, 3x, 1.5x Table VII's largest; a limit cycle is "
                      'allowed); then the smallest J'),
    }


def yaml_text(result, command='bench/reproduce_tune_sc.py'):
    """Return config/sc_thresholds.yaml (ROS-parameter YAML) for a tuning result."""
    b = result['best']
    return (
        '# SC3/SC7 switching thresholds, tuned once on E1 (docs/EXPERIMENTS.md).\n'
        f'# Regenerate: {command}   (procedure: pneumatic_pwm_ctrl/analysis/sctune.py)\n'
        f'# Criterion: {result["criterion"]}.\n'
        f'# Grid: eps {list(EPS_GRID)} m/s^2, beta {list(BETA_GRID)} m/s^2, seeds '
        f'{list(SEEDS)}.\n'
        f'# Result: J = {100 * b["J"]:.2f} %: SC3 {b["rms_sc3_mm"]:.3f} mm, '
        f'SC7 {b["rms_sc7_mm"]:.3f} mm vs MBC {result["rms_mbc_mm"]:.3f} mm RMS; '
        f'{result["n_stage1"]} of {result["n_points"]} grid points pass stage 1, '
        f'{result["n_stage2"]} stage 2; at rest SC3 {b["rest_rms_sc3_mm"]:.2f} mm RMS, '
        f'{b["rest_ptp_sc3_mm"]:.2f} mm p-p, {b["rest_tnss_sc3_hz"]:.0f} Hz; SC7 '
        f'{b["rest_rms_sc7_mm"]:.2f} mm, {b["rest_ptp_sc7_mm"]:.2f} mm, '
        f'{b["rest_tnss_sc7_hz"]:.0f} Hz.\n'
        '# Fixed: sc.integral false, sc.omega 60 rad/s, sc.dwell 0.04 s, estimator defaults\n'
        "#        (y'' by differentiation; core/params.py).\n"
        '# Use: pneumatic_experiment --params config/sc_thresholds.yaml, or\n'
        '#      --ros-args --params-file config/sc_thresholds.yaml\n'
        '/**:\n'
        '  ros__parameters:\n'
        '    sc:\n'
        f'      epsilon: {float(b["epsilon"])!r}\n'
        f'      beta: {float(b["beta"])!r}\n')
