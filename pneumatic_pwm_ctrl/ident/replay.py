"""
Replay a record's valve commands on a simulator: how well it reproduces the rig.

``replay(plant, record)`` drives core/loop/batch.py with the recorded commands (and load
cell force) and returns the simulated and measured signals and their RMS errors:

* pressures on the recorded position (the pressure path, restarted from the
  measured pressures every ``segment`` s): the flow model alone;
* the whole plant from the measured state, restarted every ``segment`` s (position,
  pressures; the velocity at a restart from a smoothed derivative of the LVDT),
  ``segment=None`` for one open-loop run over the whole record.
"""

import numpy as np

from ..core.loop.batch import parameter_arrays, simulate_full, simulate_pressures


def _segments(n, length):
    starts = np.arange(0, n - 1, length) if length else np.array([0])
    lengths = np.minimum(length or n, n - starts)
    return starts, lengths


def _stitch(sim, starts, lengths, n, width):
    out = np.zeros((n, width))
    for m, (s, ln) in enumerate(zip(starts, lengths)):
        out[s:s + ln] = sim[m, :ln]
    return out


def rms(x):
    """Return the root mean square of x."""
    return float(np.sqrt(np.mean(np.square(x))))


def replay(plant, record, segment=1.0, pressure_segment=0.5):
    """Return a dict of simulated signals and RMS errors (Pa, m) of ``plant`` on a record."""
    from scipy.signal import savgol_filter
    vecs, delays, steps = parameter_arrays([plant])
    n, dt = record.n, record.dt
    p_meas = np.column_stack([record.p_p, record.p_n])
    y_s = savgol_filter(record.y, 7, 2)
    st, ln = _segments(n, int(round(pressure_segment / dt)) if pressure_segment else None)
    sim_p = simulate_pressures(vecs, delays, steps, record.commands, dt, y_s, p_meas[st],
                               np.zeros(len(st), int), st, ln)
    p_driven = _stitch(sim_p, st, ln, n, 2)
    st, ln = _segments(n, int(round(segment / dt)) if segment else None)
    v_s = savgol_filter(record.y, 21, 3, deriv=1, delta=dt)
    x0 = np.column_stack([y_s[st], v_s[st], p_meas[st], np.zeros((len(st), 2))])
    sim_f = simulate_full(vecs, delays, steps, record.commands, dt, x0, record.force,
                          np.zeros(len(st), int), st, ln)
    full = _stitch(sim_f, st, ln, n, 4)
    return {
        'p_driven': p_driven, 'full': full, 'p_meas': p_meas, 'y_meas': record.y,
        'pressure_rms_pa': rms(p_driven - p_meas),
        'full_pressure_rms_pa': rms(full[:, 2:] - p_meas),
        'position_rms_m': rms(full[:, 0] - record.y),
    }


def figure(result, record, path, window=None, title=''):
    """Write measured vs simulated pressures and position (PNG) over ``window`` (s, s)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t = record.t
    sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
    fig, ax = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    for i, name in enumerate(('P_P', 'P_N')):
        ax[i].plot(t[sel], result['p_meas'][sel, i] / 1e5, 'k', lw=0.8, label='measured')
        ax[i].plot(t[sel], result['p_driven'][sel, i] / 1e5, 'C1', lw=0.8,
                   label='simulated (recorded position)')
        ax[i].plot(t[sel], result['full'][sel, 2 + i] / 1e5, 'C0--', lw=0.8,
                   label='simulated (whole plant)')
        ax[i].set_ylabel(f'{name} (bar abs)')
    ax[0].legend(loc='upper right', fontsize=8)
    ax[0].set_title(f'{title} pressure RMS {result["pressure_rms_pa"] / 1e3:.2f} kPa '
                    f'(whole plant {result["full_pressure_rms_pa"] / 1e3:.2f} kPa)')
    ax[2].plot(t[sel], result['y_meas'][sel] * 1e3, 'k', lw=0.8, label='measured')
    ax[2].plot(t[sel], result['full'][sel, 0] * 1e3, 'C0--', lw=0.8, label='simulated')
    ax[2].set_ylabel('y (mm)')
    ax[2].set_xlabel('t (s)')
    ax[2].set_title(f'position RMS {result["position_rms_m"] * 1e3:.2f} mm '
                    f'(whole plant restarted from the measured state every second)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
