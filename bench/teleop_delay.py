"""
E7 against the one-way delay of the master-slave link, with and without TDPA.

Usage: python bench/teleop_delay.py [--delays LIST] [--seeds LIST] [--schemes LIST]
           [--modes 3|7] [--json FILE] [--figure FILE] [--traces FILE]

Runs the offline runner (core.loop.experiment.run, the same blocks and link as the
graph) on E7 with ``teleop.delay`` = each one-way delay (s; default 0 to 0.2 s in
10 ms steps, 2 ms steps below 10 ms, then 0.25 and 0.3), each scheme
(``teleop.passivity``, then ``/field=value`` overrides of the teleop group; default none, tdpa and
tdpa/drift_time_constant=0, the TDPA without the drift's return) and each seed
(default 0,1,2: plant noise seeds N and N + 1), on whatever the current defaults
of every other group are (rerun it after a change of the force law or the hand
model).

Stability, per run (the numbers the docs state):

* ``peak_force_n``: the peak contact force, max over the run of -F_e (N);
* ``growth``: the growth of the oscillation envelope in contact.  The slave's true
  position is band-passed 1-40 Hz (the push's own shape removed) and its envelope
  is |hilbert|; ``oscillation_mm`` is the envelope's maximum over the contact
  periods (each push from the slave's first contact to the end of the push);
  growth = oscillation_mm / the largest over the seeds of that of the zero-delay
  runs of the same scheme
  (how much the delay grows the contact oscillation: the pushes are 2 s long, two
  to four periods of a delay-driven oscillation, too short to fit a growth rate
  in time);
* ``tripped``: the master or the slave reached its soft position limit (the stroke
  end minus safety.soft_limit_margin: the run is lost).

A run is stable when peak_force_n <= FORCE_RATIO x the largest over the seeds of
the zero-delay peaks of the same scheme (the zero-delay peak alone varies by a
factor of two between seeds, so the reference is what the scheme does without
delay at its worst), growth <= GROWTH_MAX and nothing tripped; a (scheme, delay) is
stable when every seed is.  Also recorded: the master's pushback, the largest
x_i - y_m (the operator's intended position minus the master's) over the contact
periods, mm: how far the reflected force pushed the hand back (about F / k_h in
a steady contact, tens of mm when the delay throws the master out of the wall).

Transparency: ``free_rms_mm``, RMS(y_s - y_m) of the measured positions in the
free-motion phases of the operator's intent (the delay's own lag included) and
``free_rms_lagged_mm``, RMS(y_s(t) - y_m(t - D)) (what the link adds beyond the
delay: the TDPA drift); ``felt_force_n`` and ``env_force_n``, the RMS of the hand
force on the master and of -F_e on the slave, both low-passed at 2 Hz, while the
slave is in contact, and ``felt_ratio`` = their ratio (1 = the hand feels the wall);
the medians of these leave out tripped runs (a master at its stroke end).
The TDPA's bookkeeping: the energy the link generated (``network_j`` < 0: the plain
scheme's channel is active) and the energy the PCs dissipated.

Writes the runs and the verdicts as JSON (--json, default docs/teleop_delay.json),
the figure (--figure, default docs/figures/teleop_delay.png) and the time traces at
one delay (--traces, default docs/figures/teleop_delay_traces.png, --trace-delay).
"""

import argparse
import json
import os
import sys
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario  # noqa: E402
from pneumatic_pwm_ctrl.core.loop import experiment  # noqa: E402
from pneumatic_pwm_ctrl.core.loop.wiring import loop_for  # noqa: E402
from pneumatic_pwm_ctrl.core.teleop.operator import OperatorIntent  # noqa: E402

FORCE_RATIO = 1.5
GROWTH_MAX = 2.0
TRANSPARENCY = ('free_rms_mm', 'free_rms_lagged_mm', 'felt_force_n', 'env_force_n',
                'felt_ratio')
DEFAULT_DELAYS = ([0.0, 0.002, 0.004, 0.006, 0.008]
                  + [round(0.01 * i, 3) for i in range(1, 21)] + [0.25, 0.3])


def _lowpass(x, fc, fs):
    from scipy.signal import butter, filtfilt
    b, a = butter(2, fc, fs=fs)
    return filtfilt(b, a, x)


def _envelope(x, fs):
    from scipy.signal import butter, filtfilt, hilbert
    b, a = butter(2, [1.0, 40.0], btype='band', fs=fs)
    return np.abs(hilbert(filtfilt(b, a, x)))


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float('nan')


def scheme_overrides(scheme):
    """Return the teleop overrides of a scheme 'PASSIVITY[/FIELD=VALUE...]'."""
    import yaml
    name, *fields = scheme.split('/')
    out = {'passivity': name}
    for f in fields:
        key, _, value = f.partition('=')
        out[key] = yaml.safe_load(value)
    return out


def run_case(scheme, delay, seed, modes=7, keep=False):
    """Run E7 with the link's delay and scheme; return the metrics (and traces if keep)."""
    sc = load_scenario('E7').with_overrides(
        {'teleop': dict(scheme_overrides(scheme), delay=delay)})
    runner = experiment.LoopRunner(loop_for(sc, f'MBC{modes}', seed), sc)
    t0 = time.perf_counter()
    n, traces, _ = runner.run(sc.duration)
    wall = time.perf_counter() - t0
    m, s = traces['/master'].data, traces['/slave'].data
    link = next(b for p, b in runner.blocks.items() if p.kind == 'teleop_coordinator').link
    out = metrics(sc, runner, m, s, delay)
    out.update({'scheme': scheme, 'delay_s': delay, 'seed': seed, 'wall_s': wall},
               **{f'{k}_j' if k != 'drift' else 'final_drift_mm':
                  (v if k != 'drift' else v * 1e3) for k, v in link.energies().items()})
    if keep:
        out['_traces'] = (np.arange(n) * runner.dt, m, s)
    return out


def metrics(sc, runner, m, s, delay):
    """Return the stability and transparency metrics of one pair run (see the docstring)."""
    dt = runner.dt
    fs = 1.0 / dt
    t = np.arange(len(m['y'])) * dt
    groups = runner.groups[runner.loop.part('plant_sim', '/slave')]
    wall = groups['plant'].wall_position
    limit = groups['rig'].stroke / 2 - groups['safety'].soft_limit_margin
    intent = OperatorIntent(sc.build('operator'), sc.duration)
    tb = t % intent.block
    push = (tb >= intent.free) & (tb < intent.free + intent.p.push_duration)
    free = tb < intent.free
    y_s = s['y_true']
    contact = y_s > wall
    env = _envelope(y_s, fs)
    osc, pushback, periods = 0.0, 0.0, 0
    for j in range(intent.p.repeats):
        in_push = np.flatnonzero(push & (t >= j * intent.block) & (t < (j + 1) * intent.block))
        touching = in_push[contact[in_push]]
        if len(touching) < 4:
            continue
        a, b = touching[0], in_push[-1] + 1      # first contact .. end of the push
        periods += 1
        osc = max(osc, float(env[a:b].max()))
        x_i = np.array([intent.sample(tk)[0] for tk in t[a:b]])
        pushback = max(pushback, float(np.max(x_i - m['y_true'][a:b])))
    d = int(round(delay / dt))
    y_m_lag = np.concatenate([np.full(d, m['y'][0]), m['y'][:len(m['y']) - d]])
    fh = _lowpass(m['hand_force'], 2.0, fs)
    fe = _lowpass(-s['force'], 2.0, fs)
    felt, envf = _rms(fh[contact]), _rms(fe[contact])
    return {
        'peak_force_n': float(-np.min(s['force'])),
        'oscillation_mm': osc * 1e3,
        'contact_pushes': periods,
        'pushback_mm': pushback * 1e3,
        'tripped': bool(np.max(np.abs(m['y_true'])) > limit
                        or np.max(np.abs(s['y_true'])) > limit),
        'free_rms_mm': _rms((s['y'] - m['y'])[free]) * 1e3,
        'free_rms_lagged_mm': _rms((s['y'] - y_m_lag)[free]) * 1e3,
        'felt_force_n': felt,
        'env_force_n': envf,
        'felt_ratio': felt / envf if envf > 0 else float('nan'),
        'contact_fraction': float(contact.mean()),
    }


def verdicts(runs):
    """Mark each run stable or not; return {scheme: {delay: all seeds stable}}."""
    zero = {}
    for r in runs:
        if r['delay_s'] == 0:
            zero.setdefault(r['scheme'], []).append(r)
    ref = {sch: (max(r['peak_force_n'] for r in rs), max(r['oscillation_mm'] for r in rs))
           for sch, rs in zero.items()}
    out = {}
    for r in runs:
        if r['scheme'] not in ref:
            raise ValueError('the sweep needs the zero delay (the reference of the verdicts)')
        peak0, osc0 = ref[r['scheme']]
        r['growth'] = r['oscillation_mm'] / osc0
        r['force_ok'] = r['peak_force_n'] <= FORCE_RATIO * peak0
        r['growth_ok'] = r['growth'] <= GROWTH_MAX
        r['stable'] = bool(r['force_ok'] and r['growth_ok'] and not r['tripped'])
        per = out.setdefault(r['scheme'], {})
        per[r['delay_s']] = per.get(r['delay_s'], True) and r['stable']
    return out


def onset(per_delay):
    """Return (first unstable delay, whether every larger delay is unstable too)."""
    delays = sorted(per_delay)
    bad = [d for d in delays if not per_delay[d]]
    if not bad:
        return None, True
    return bad[0], all(not per_delay[d] for d in delays if d >= bad[0])


def summarise(runs, schemes, delays):
    """Return {scheme: {metric: [median over seeds per delay]}} for the table and figure."""
    keys = ('peak_force_n', 'growth', 'oscillation_mm', 'pushback_mm', 'free_rms_mm',
            'free_rms_lagged_mm', 'felt_force_n', 'env_force_n', 'felt_ratio', 'network_j',
            'dissipated_j')
    out = {}
    for sch in schemes:
        out[sch] = {k: [] for k in keys}
        out[sch]['tripped'] = []
        for d in delays:
            rs = [r for r in runs if r['scheme'] == sch and r['delay_s'] == d]
            kept = [r for r in rs if not r['tripped']]
            for k in keys:
                # A tripped run's transparency is meaningless (the master sits at its
                # stroke end): its stability numbers count, its transparency does not.
                use = kept if k in TRANSPARENCY else rs
                out[sch][k].append(float(np.median([r[k] for r in use])) if use
                                   else float('nan'))
            out[sch]['tripped'].append(sum(r['tripped'] for r in rs))
    return out


def figure(path, summary, delays, stable, title):
    """Peak contact force, envelope growth, free-motion RMS and felt force against delay."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    ms = np.asarray(delays) * 1e3
    fig, ax = plt.subplots(2, 3, figsize=(13, 7))
    style = {'none': {'color': 'C3', 'marker': 'o', 'label': "plain (the paper's)"},
             'tdpa': {'color': 'C0', 'marker': 's', 'label': 'TDPA (drift return 0.5 s)'},
             'tdpa/drift_time_constant=0': {'color': 'C2', 'marker': '^',
                                            'label': 'TDPA, no drift return'}}
    panels = [
        (ax[0, 0], 'peak_force_n', 'peak contact force (N)'),
        (ax[0, 1], 'growth', 'contact oscillation / largest zero-delay (-)'),
        (ax[0, 2], 'pushback_mm', 'master pushback x_i - y_m in contact (mm)'),
        (ax[1, 0], 'free_rms_mm', 'free motion RMS(y_s - y_m) (mm)'),
        (ax[1, 1], 'free_rms_lagged_mm', 'free motion RMS(y_s - y_m(t-D)) (mm)'),
        (ax[1, 2], 'felt_force_n', 'force felt in contact, RMS 2 Hz (N)'),
    ]
    for a, key, label in panels:
        for sch, vals in summary.items():
            st = style.get(sch, {'marker': 'x', 'label': sch})
            y = np.asarray(vals[key])
            a.plot(ms, y, lw=1.2, ms=4, **st)
            bad = ~np.asarray([stable[sch][d] for d in delays])
            a.plot(ms[bad], y[bad], ls='none', marker='x', color='k', ms=7)
        a.set_xlabel('one-way delay (ms)')
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    for sch, vals in summary.items():
        ax[1, 2].plot(ms, vals['env_force_n'], ls='--', color=style.get(sch, {}).get('color'),
                      lw=0.8, label=f'{style.get(sch, {}).get("label", sch)}: wall force')
    ax[0, 1].axhline(GROWTH_MAX, color='k', lw=0.6, ls=':')
    ax[0, 0].legend(fontsize=8)
    ax[1, 2].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)


def push_window(t, s):
    """Return (t0, t1): the push of the operator's pattern with the run's peak wall force."""
    sc = load_scenario('E7')
    intent = OperatorIntent(sc.build('operator'), sc.duration)
    k = int(np.argmin(s['force']))
    j = int(t[k] // intent.block)
    start = j * intent.block + intent.free
    return start - 0.3, start + intent.p.push_duration + 0.5


def traces_figure(path, cases, window):
    """Positions and forces over ``window`` (t0, t1) for each (label, t, m, s)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(len(cases), 2, figsize=(13, 2.8 * len(cases)), squeeze=False)
    for i, (label, t, m, s) in enumerate(cases):
        w = (t >= window[0]) & (t <= window[1])
        a = ax[i, 0]
        a.plot(t[w], m['y_true'][w] * 1e3, label='master y_m')
        a.plot(t[w], s['y_true'][w] * 1e3, label='slave y_s')
        a.plot(t[w], s['ref'][w, 0] * 1e3, lw=0.7, label='slave reference y_d')
        a.axhline(14.5, color='k', lw=0.6)
        a.set_ylabel('mm')
        a.set_title(label, fontsize=9)
        a.legend(fontsize=7, loc='lower left')
        a = ax[i, 1]
        a.plot(t[w], -s['force'][w], label='-F_e (wall on slave)')
        a.plot(t[w], m['hand_force'][w], label='hand force on master')
        a.plot(t[w], -m['ref'][w, 0], lw=0.7, label='-tau_d (master force reference)')
        a.set_ylabel('N')
        a.legend(fontsize=7, loc='upper left')
    for a in ax[-1]:
        a.set_xlabel('t (s)')
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv=None):
    """Run the sweep and write the JSON and figures."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    p.add_argument('--delays', default=','.join(str(d) for d in DEFAULT_DELAYS))
    p.add_argument('--seeds', default='0,1,2')
    p.add_argument('--schemes', default='none,tdpa,tdpa/drift_time_constant=0')
    p.add_argument('--modes', type=int, default=7, choices=(3, 7))
    p.add_argument('--json', default=os.path.join(REPO, 'docs', 'teleop_delay.json'))
    p.add_argument('--figure', default=os.path.join(REPO, 'docs', 'figures',
                                                    'teleop_delay.png'))
    p.add_argument('--traces', default=os.path.join(REPO, 'docs', 'figures',
                                                    'teleop_delay_traces.png'))
    p.add_argument('--trace-delay', type=float, default=0.1)
    args = p.parse_args(argv)
    delays = [float(x) for x in args.delays.split(',')]
    seeds = [int(x) for x in args.seeds.split(',')]
    schemes = args.schemes.split(',')
    for sch in schemes:
        scheme_overrides(sch)
    runs = []
    t0 = time.time()
    for sch in schemes:
        for d in delays:
            for seed in seeds:
                r = run_case(sch, d, seed, args.modes)
                runs.append(r)
                print(f'{sch:5s} {d * 1e3:5.0f} ms seed {seed}: peak {r["peak_force_n"]:5.1f} N '
                      f'osc {r["oscillation_mm"]:5.1f} mm pushback '
                      f'{r["pushback_mm"]:5.1f} mm trip {int(r["tripped"])} free '
                      f'{r["free_rms_mm"]:5.2f} mm felt {r["felt_force_n"]:4.1f}/'
                      f'{r["env_force_n"]:4.1f} N', flush=True)
    stable = verdicts(runs)
    summary = summarise(runs, schemes, delays)
    onsets = {sch: onset(stable[sch]) for sch in schemes}
    load = os.getloadavg()
    result = {
        'command': 'python bench/teleop_delay.py ' + ' '.join(argv or sys.argv[1:]),
        'criterion': {'force_ratio': FORCE_RATIO, 'growth_max': GROWTH_MAX},
        'delays_s': delays, 'seeds': seeds, 'modes': args.modes,
        'onset_s': {sch: {'first_unstable': o[0], 'unstable_beyond': o[1]}
                    for sch, o in onsets.items()},
        'stable': {sch: {str(d): v for d, v in per.items()} for sch, per in stable.items()},
        'summary': summary, 'runs': runs,
        'wall_s': time.time() - t0, 'loadavg': load,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    with open(args.json, 'w') as f:
        json.dump(result, f, indent=1, default=float)
    title = (f'E7 ({args.modes} modes) against the one-way delay, median of seeds '
             f'{args.seeds}; x = unstable (a seed with peak > {FORCE_RATIO}x or contact '
             f'oscillation > {GROWTH_MAX}x the largest zero-delay seed, or a soft-limit '
             f'trip)')
    figure(args.figure, summary, delays, stable, title)
    cases = []
    for sch in schemes:
        r = run_case(sch, args.trace_delay, seeds[0], args.modes, keep=True)
        cases.append((f'{sch}, one-way delay {args.trace_delay * 1e3:.0f} ms, seed {seeds[0]}',
                      *r['_traces']))
    r = run_case(schemes[0], 0.0, seeds[0], args.modes, keep=True)
    cases.insert(0, (f'{schemes[0]}, no delay, seed {seeds[0]}', *r['_traces']))
    traces_figure(args.traces, cases, push_window(cases[1][1], cases[1][3]))
    for sch, (d, beyond) in onsets.items():
        print(f'{sch}: first unstable delay {d if d is None else f"{d * 1e3:.0f} ms"}'
              f'{"" if beyond else " (not unstable at every larger delay)"}')
    print(f'wrote {args.json}, {args.figure}, {args.traces} ({time.time() - t0:.0f} s, '
          f'load {load[0]:.1f})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
