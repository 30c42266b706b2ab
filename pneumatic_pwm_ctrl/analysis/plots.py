"""
Figures in the paper's style (matplotlib, Agg backend).

* :func:`position_figure` - Fig. 5: one column per run; rows: reference and position,
  tracking error, switching of valves 1 and 2 (+1 chamber P to supply, -1 to exhaust,
  U1 - U2), duty cycles, and the active mode.
* :func:`teleop_figure` - Fig. 15: one column per pair run; rows: master and slave
  positions with the wall, hand and environment forces, valve 1/2 switching of master
  and slave, and the active modes.
* :func:`sweep_figure` - Figs. 10-12: RMS error and TNSS against frequency.
* :func:`teleop_run_figure` - Fig. 15 from plain arrays, readable over a 20 s run:
  positions with the wall, hand vs environment force, the master's motion above 5 Hz,
  the switching rate of each actuator over a sliding window, and the active modes in
  a zoomed window.

Positions are drawn in the paper's frame (0 to 100 mm, y + 50 mm).
"""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.pwm.modes import MODE_VALVES  # noqa: E402

PAPER_OFFSET_MM = 50.0
MODE_COLOURS = {1: '#bbbbbb', 2: '#1f77b4', 3: '#ff7f0e', 4: '#2ca02c', 5: '#d62728',
                6: '#9467bd', 7: '#8c564b', 8: '#e377c2', 9: '#17becf'}
_BY_VALVES = {v: i + 1 for i, v in enumerate(MODE_VALVES)}


def _finish(fig, axes, labels, suptitle, path):
    """Label the first column, title, lay out, write and close a figure; return path."""
    for ax, lab in zip(axes[:, 0], labels):
        ax.set_ylabel(lab, fontsize=8)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def active_modes(valves):
    """Return the mode number 1..9 of each row of an (N, 4) valve array (0 if none)."""
    v = np.asarray(valves, dtype=int)
    return np.array([_BY_VALVES.get(tuple(row), 0) for row in v], dtype=int)


def chamber_p_switching(valves):
    """Return U1 - U2: +1 when chamber P is on supply, -1 on exhaust (Fig. 5)."""
    v = np.asarray(valves, dtype=int)
    return v[:, 0] - v[:, 1]


def _window(act, t_range):
    if t_range is None:
        return np.ones(act.n, dtype=bool)
    return (act.t >= t_range[0]) & (act.t <= t_range[1])


def _duty_panel(ax, t, duty):
    """Plot the duty cycles of the active modes M2..M9 (d1 = 1 - their sum), as lines."""
    if duty is None:
        ax.text(0.5, 0.5, 'no duty_cycle topic', transform=ax.transAxes, ha='center')
        return
    used = [i for i in range(1, 9) if np.nanmax(np.abs(duty[:, i])) > 1e-9]
    for i in used:
        ax.plot(t, duty[:, i], lw=0.8, color=MODE_COLOURS[i + 1], label=f'd{i + 1}',
                drawstyle='steps-post')
    ax.set_ylim(-0.05, 1.05)
    if used:
        ax.legend(loc='lower left', bbox_to_anchor=(0.0, 0.98), fontsize=6,
                  ncol=len(used), frameon=False, borderaxespad=0.0, handlelength=1.2,
                  columnspacing=0.8)


def _mode_panel(ax, t, modes):
    ax.step(t, modes, where='post', lw=0.6, color='k')
    for m in sorted(set(modes.tolist()) - {0}):
        sel = modes == m
        ax.plot(t[sel], modes[sel], '.', ms=1.5, color=MODE_COLOURS[m])
    ax.set_yticks(range(1, 8))
    ax.set_ylim(0.5, 7.5)


def _title(view):
    bits = [view.controller or '?', view.scenario or '']
    title = ' '.join(b for b in bits if b)
    if view.truncated:
        title += ' (bag cut short)'
    return title


def position_figure(views, path, t_range=None, titles=None, suptitle=None):
    """Write a Fig. 5 style figure of position RunViews (one column each) to ``path``."""
    n = len(views)
    fig, axes = plt.subplots(5, n, figsize=(3.6 * n + 0.6, 9.0), sharex='col',
                             squeeze=False, gridspec_kw={'height_ratios': [3, 2, 1.3, 1.5, 1.5]})
    for j, view in enumerate(views):
        act = view.main
        w = _window(act, t_range)
        t = act.t[w]
        y = act.position(true=True)[w] * 1e3 + PAPER_OFFSET_MM
        col = axes[:, j]
        if act.ref is not None:
            yd = act.ref[w, 0] * 1e3 + PAPER_OFFSET_MM
            col[0].plot(t, yd, 'k--', lw=0.9, label='desired')
            col[1].plot(t, y - yd, color='tab:red', lw=0.7)
        col[0].plot(t, y, color='tab:blue', lw=0.9, label='real')
        col[0].legend(loc='best', fontsize=7, frameon=False)
        valves = act.valves_sampled()
        if valves is not None:
            col[2].step(t, chamber_p_switching(valves[w]), where='post', lw=0.5,
                        color='tab:green')
            _mode_panel(col[4], t, active_modes(valves[w]))
        col[2].set_ylim(-1.3, 1.3)
        col[2].set_yticks([-1, 0, 1])
        _duty_panel(col[3], t, None if act.duty is None else act.duty[w])
        col[0].set_title(titles[j] if titles else _title(view), fontsize=9)
        col[4].set_xlabel('time (s)')
        for ax in col:
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.tick_params(labelsize=7)
    labels = ('position (mm)', 'error (mm)', 'valves 1/2\n(+1 supply, -1 exh.)',
              'duty cycle\n(M2-M7)', 'active mode')
    return _finish(fig, axes, labels, suptitle, path)


def teleop_figure(views, path, t_range=None, titles=None, suptitle=None):
    """Write a Fig. 15 style figure of teleoperation RunViews to ``path``."""
    n = len(views)
    fig, axes = plt.subplots(4, n, figsize=(4.6 * n + 0.6, 8.0), sharex='col',
                             squeeze=False, gridspec_kw={'height_ratios': [3, 2.5, 1.5, 1.5]})
    for j, view in enumerate(views):
        m, s = view.actuators['master'], view.actuators['slave']
        w = _window(m, t_range)
        t = m.t[w]
        col = axes[:, j]
        col[0].plot(t, m.position()[w] * 1e3, color='tab:blue', lw=0.9, label='master y_m')
        col[0].plot(t, s.position()[w] * 1e3, color='tab:orange', lw=0.9, label='slave y_s')
        ys = np.concatenate([m.position()[w], s.position()[w]]) * 1e3
        if ys.size and ys.max() > view.wall_position * 1e3 - 5.0:
            col[0].axhline(view.wall_position * 1e3, color='k', ls=':', lw=0.8,
                           label='soft wall')
        col[0].legend(loc='lower left', fontsize=7, frameon=False, ncol=3)
        if m.force is not None:
            col[1].plot(t, m.force[w], color='tab:blue', lw=0.7, label='hand F_h (master)')
        if s.force is not None:
            col[1].plot(t, -s.force[w], color='tab:orange', lw=0.9,
                        label='-F_env (slave contact)')
        col[1].legend(loc='upper left', fontsize=7, frameon=False)
        for act, colour, off, name in ((m, 'tab:blue', 0.0, 'master'),
                                       (s, 'tab:orange', 0.0, 'slave')):
            v = act.valves_sampled()
            if v is None:
                continue
            col[2].step(t, chamber_p_switching(v[w]) + off, where='post', lw=0.4,
                        color=colour, label=name, alpha=0.8)
            modes = active_modes(v[w])
            col[3].step(t, modes, where='post', lw=0.4, color=colour, alpha=0.8, label=name)
        col[2].set_ylim(-1.3, 1.3)
        col[2].set_yticks([-1, 0, 1])
        col[2].legend(loc='upper right', fontsize=6, frameon=False, ncol=2)
        col[3].set_yticks(range(1, 8))
        col[3].set_ylim(0.5, 7.5)
        col[0].set_title(titles[j] if titles else _title(view), fontsize=9)
        col[3].set_xlabel('time (s)')
        for ax in col:
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.tick_params(labelsize=7)
    labels = ('position (mm)', 'force (N)', 'valves 1/2\n(+1 supply, -1 exh.)', 'active mode')
    return _finish(fig, axes, labels, suptitle, path)


def switch_rate(t, valves, window=0.5):
    """Return the valve switches per second (all four valves) over a centred sliding window."""
    v = np.asarray(valves, dtype=np.int16)
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return np.zeros(len(t))
    dt = float(t[1] - t[0])
    sw = np.concatenate([[0], np.abs(np.diff(v, axis=0)).sum(axis=1)]).astype(float)
    n = max(1, int(round(window / dt)))
    return np.convolve(sw, np.ones(n), mode='same') / (n * dt)


def _busiest_window(t, valves, width):
    """Return the (start, end) of the ``width`` s window with the most valve switches."""
    rate = switch_rate(t, valves, width)
    k = int(np.argmax(rate))
    t0 = max(float(t[0]), float(t[k]) - width / 2)
    return t0, t0 + width


def teleop_run_figure(runs, path, window=0.5, zoom=None, zoom_width=0.4, suptitle=None):
    """
    Write a Fig. 15 style figure of teleoperation runs (one column each); return ``path``.

    ``runs``: list of dicts with ``label``, ``t`` (s), ``master`` and ``slave`` (dicts of
    per-sample arrays: ``y_true`` or ``y`` (m), ``force`` (load cell, N), ``valves``
    (N, 4)) and ``wall_position`` (m).  Rows: master and slave positions (mm, centred
    frame) with the wall; the hand's force on the master (load cell) and the force the
    environment exerts on the slave, sign-flipped (-F_env), which transparency makes
    equal; the master position above 5 Hz (core.experiments.metrics.highpass, the vibration
    metric); the switching rate of each actuator (all four valves, switches per
    second over a centred ``window`` s window); the active modes of both actuators over
    ``zoom`` = (t0, t1) s (default: the ``zoom_width`` s with the most master
    switching), shaded in the rows above.
    """
    from ..core.experiments.metrics import highpass
    n = len(runs)
    fig, axes = plt.subplots(5, n, figsize=(5.2 * n + 0.8, 11.0), squeeze=False,
                             gridspec_kw={'height_ratios': [3, 2.4, 1.6, 1.8, 1.8]})
    for j, run in enumerate(runs):
        t = np.asarray(run['t'], dtype=float)
        m, s = run['master'], run['slave']
        ym = np.asarray(m.get('y_true', m.get('y')), dtype=float)
        ys = np.asarray(s.get('y_true', s.get('y')), dtype=float)
        wall = run['wall_position']
        col = axes[:, j]
        dt = float(t[1] - t[0]) if len(t) > 1 else 0.002
        z0, z1 = zoom or _busiest_window(t, m['valves'], zoom_width)
        col[0].plot(t, ym * 1e3, color='tab:blue', lw=0.9, label='master y_m')
        col[0].plot(t, ys * 1e3, color='tab:orange', lw=0.9, label='slave y_s')
        col[0].axhline(wall * 1e3, color='k', ls=':', lw=0.8, label='soft wall')
        col[0].legend(loc='lower left', fontsize=7, frameon=False, ncol=3)
        col[1].plot(t, np.asarray(m['force']), color='tab:blue', lw=0.7,
                    label='hand on master F_h (load cell)')
        col[1].plot(t, -np.asarray(s['force']), color='tab:orange', lw=0.9,
                    label='-F_env (wall on slave)')
        col[1].legend(loc='upper left', fontsize=7, frameon=False)
        col[2].plot(t, highpass(ym, dt) * 1e3, color='tab:blue', lw=0.6)
        col[3].plot(t, switch_rate(t, m['valves'], window), color='tab:blue', lw=0.9,
                    label='master')
        col[3].plot(t, switch_rate(t, s['valves'], window), color='tab:orange', lw=0.9,
                    label='slave')
        col[3].legend(loc='upper right', fontsize=7, frameon=False, ncol=2)
        col[3].set_xlabel('time (s)', fontsize=8)
        for ax in col[:4]:
            ax.axvspan(z0, z1, color='0.85', zorder=0)
        w = (t >= z0) & (t <= z1)
        col[4].step(t[w], active_modes(m['valves'])[w], where='post', lw=0.9,
                    color='tab:blue', label='master')
        col[4].step(t[w], active_modes(s['valves'])[w] + 0.12, where='post', lw=0.9,
                    color='tab:orange', label='slave (+0.12)')
        col[4].set_yticks(range(1, 8))
        col[4].set_ylim(0.5, 7.7)
        col[4].set_xlabel(f'time (s), zoom {z0:.2f}-{z1:.2f} s (shaded above)', fontsize=8)
        col[4].legend(loc='upper right', fontsize=7, frameon=False, ncol=2)
        col[0].set_title(run.get('label', ''), fontsize=9)
        for ax in col:
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.tick_params(labelsize=7)
        for ax in col[1:4]:
            ax.sharex(col[0])
    labels = ('position (mm)', 'force (N)', 'master above\n5 Hz (mm)',
              f'switches / s\n({window:g} s window)', 'active mode')
    return _finish(fig, axes, labels, suptitle, path)


def sweep_figure(curves, path, title=''):
    """
    Write RMS error and TNSS against frequency (Figs. 10-12) to ``path``.

    ``curves``: list of (label, frequencies Hz, rms mm, tnss Hz, style dict).
    """
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.0, 5.6), sharex=True)
    for label, f, rms_mm, tnss, style in curves:
        ax1.plot(f, rms_mm, marker='o', ms=3.5, label=label, **style)
        ax2.plot(f, tnss, marker='s', ms=3.5, label=label, **style)
    ax1.set_ylabel('RMS tracking error (mm)')
    ax2.set_ylabel('TNSS (Hz)')
    ax2.set_xlabel('sine frequency (Hz), amplitude 20 mm')
    for ax in (ax1, ax2):
        ax.grid(True, lw=0.3, alpha=0.6)
        ax.legend(fontsize=8, frameon=False)
    ax1.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def bar_figure(groups, series, path, ylabel, title='', log=False):
    """Write a grouped bar chart: ``series`` {label: [value per group]} to ``path``."""
    fig, ax = plt.subplots(figsize=(max(7.0, 0.75 * len(groups) + 2), 4.2))
    width = 0.8 / max(1, len(series))
    x = np.arange(len(groups))
    for i, (label, vals) in enumerate(series.items()):
        ax.bar(x + (i - (len(series) - 1) / 2) * width, vals, width, label=label)
    ax.set_xticks(x)
    ax.set_xticklabels(groups, fontsize=7, rotation=30, ha='right')
    if log:
        ax.set_yscale('log')
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, frameon=False)
    ax.grid(True, axis='y', lw=0.3, alpha=0.6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def tuning_figure(tune, path):
    """
    Write the SC threshold scan (analysis/sctune.py) to ``path``.

    Left: J over (eps, beta), the chosen point boxed.  Middle: the error at rest (last
    1 s of each E1 step, mean over steps) of SC3 and of SC7 at the chosen beta, against
    eps, with the stage-2 limits.  Right: SC3 and SC7 switching, whole E1 and at rest
    (for information: the rule does not look at it).
    """
    rows = tune['rows']
    eps = sorted({r['epsilon'] for r in rows})
    betas = sorted({r['beta'] for r in rows})
    grid = np.full((len(betas), len(eps)), np.nan)
    for r in rows:
        grid[betas.index(r['beta']), eps.index(r['epsilon'])] = 100 * r['J']
    b = tune['best']
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15.0, 4.2))
    jmax = 100 * tune.get('j_max', 0.02)
    im = ax1.imshow(grid, origin='lower', aspect='auto', cmap='viridis_r', vmin=0,
                    vmax=2 * jmax)
    ax1.set_xticks(range(len(eps)))
    ax1.set_xticklabels([f'{e:g}' for e in eps], fontsize=7)
    ax1.set_yticks(range(len(betas)))
    ax1.set_yticklabels([f'{b:g}' for b in betas], fontsize=7)
    ax1.set_xlabel('eps (m/s^2)')
    ax1.set_ylabel('beta (m/s^2)')
    for r in rows:
        i, j = betas.index(r['beta']), eps.index(r['epsilon'])
        mark = '*' if r.get('stage1') and r.get('stage2') else ''
        ax1.text(j, i, f'{grid[i, j]:.1f}{mark}', ha='center', va='center', fontsize=6,
                 color='w' if grid[i, j] > jmax else 'k')
    ax1.plot(eps.index(b['epsilon']), betas.index(b['beta']), 's', mfc='none', mec='r', ms=14,
             mew=2)
    fig.colorbar(im, ax=ax1, label='J (%): RMS difference SC vs MBC on E1')
    ax1.set_title(f'stage 1: J <= {jmax:g} %; * passes stage 2 too', fontsize=9)
    sc3 = {r['epsilon']: r for r in rows}
    best7 = {r['epsilon']: r for r in rows if r['beta'] == b['beta']}
    e7 = [e for e in eps if e in best7]
    lim = tune.get('rest_limits', {})
    ax2.plot(eps, [sc3[e]['rest_rms_sc3_mm'] for e in eps], 'o-', color='tab:blue',
             label='SC3 rest RMS')
    ax2.plot(eps, [sc3[e].get('rest_ptp_worst_sc3_mm', np.nan) for e in eps], 'o--',
             color='tab:blue', label='SC3 rest p-p, worst step')
    ax2.plot(e7, [best7[e]['rest_rms_sc7_mm'] for e in e7], '^-', color='tab:orange',
             label=f'SC7 rest RMS (beta {b["beta"]:g})')
    ax2.plot(e7, [best7[e].get('rest_ptp_worst_sc7_mm', np.nan) for e in e7], '^--',
             color='tab:orange', label=f'SC7 rest p-p, worst step (beta {b["beta"]:g})')
    if 'rest_rms_mean_mm' in lim:
        ax2.axhline(lim['rest_rms_mean_mm'], color='k', ls=':', lw=0.9)
    if 'rest_ptp_mm' in lim:
        ax2.axhline(lim['rest_ptp_mm'], color='k', ls='-.', lw=0.9)
    ax2.axvline(b['epsilon'], color='r', lw=0.8, label=f'chosen eps {b["epsilon"]:g}')
    ax2.set_xscale('log')
    ax2.set_xlabel('eps (m/s^2)')
    ax2.set_ylabel('error at rest (mm)')
    ax2.legend(fontsize=6, frameon=False)
    ax2.grid(True, which='both', lw=0.3, alpha=0.5)
    ax2.set_title('stage 2: mean rest RMS (:) and worst-step p-p (-.) limits', fontsize=9)
    ax3.semilogy(eps, [max(sc3[e]['tnss_sc3_hz'], 0.05) for e in eps], 'o-',
                 label='SC3 TNSS, whole E1')
    ax3.semilogy(eps, [max(sc3[e]['rest_tnss_sc3_hz'], 0.05) for e in eps], 's--',
                 label='SC3 TNSS at rest')
    ax3.semilogy(e7, [max(best7[e]['tnss_sc7_hz'], 0.05) for e in e7], '^-',
                 label=f'SC7 TNSS (beta {b["beta"]:g})')
    ax3.semilogy(e7, [max(best7[e]['rest_tnss_sc7_hz'], 0.05) for e in e7], 'v--',
                 label=f'SC7 TNSS at rest (beta {b["beta"]:g})')
    ax3.axvline(b['epsilon'], color='r', lw=0.8)
    ax3.set_xscale('log')
    ax3.set_xlabel('eps (m/s^2)')
    ax3.set_ylabel('TNSS (Hz)')
    ax3.legend(fontsize=6, frameon=False)
    ax3.grid(True, which='both', lw=0.3, alpha=0.5)
    ax3.set_title('switching (not part of the rule)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
