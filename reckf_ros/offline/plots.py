"""Figures of an ``evaluate`` run (matplotlib, Agg, no pyplot state, no ROS).

:func:`write_figures` writes, for any bag, the paper's Figs. 4-8 (acceleration)
/ 9-13 (deceleration) as PNGs named ``<bag>_<what>.png``:

==========================  ==============================================
``<bag>_speed.png``          ground speed (velocity topic) and wheel speed x R
``<bag>_acceleration.png``   accelerometer a_x, raw and 0.1 s moving average
``<bag>_tyre_forces.png``    tyre forces per axle, (T - J dw/dt) / R
``<bag>_mass.png``           m of each filter vs truth, +/-2 sigma band,
                             innovation; grey where gating skipped the update
``<bag>_front_axle_distance.png``  the same for a (innovations of both loads)
==========================  ==============================================

With ``evaluate --paper`` the paper-mode filters' traces
(:mod:`reckf_ros.offline.paper`) are drawn beside the production ones in the
mass and a figures.

Every line is labelled where it ends (no legend to hunt for); the shading is
explained in the title.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional

import numpy as np

COLORS = {'ckf': '#d62728', 'reckf': '#1f77b4', 'truth': 'black',
          'paper_ckf': '#ff7f0e', 'paper_reckf': '#17becf'}
NAMES = {'ckf': 'CKF', 'reckf': 'RECKF', 'paper_ckf': 'paper CKF',
         'paper_reckf': 'paper RECKF'}
#: the traces drawn, in this order (the paper-mode ones when ``evaluate --paper`` ran them)
ORDER = ('ckf', 'reckf', 'paper_ckf', 'paper_reckf')
SKIP_COLOR = '0.88'
DPI = 110


def _figure(rows: int = 1, height: float = 4.2, ratios=None):
    import matplotlib
    matplotlib.use('Agg', force=False)
    from matplotlib.figure import Figure
    fig = Figure(figsize=(10.0, height), dpi=DPI, layout='constrained')
    kw = {'height_ratios': ratios} if ratios else {}
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False, gridspec_kw=kw)[:, 0]
    for ax in axes:
        ax.grid(True, color='0.9', linewidth=0.6)
        ax.set_axisbelow(True)
    return fig, axes


def _label_ends(ax, items, min_gap: float = 0.06) -> None:
    """Write each line's name at its right end, pushed apart so none overlap.

    ``items``: (label, x_end, y_end, color).
    """
    items = [i for i in items if np.isfinite(i[2])]
    if not items:
        return
    lo, hi = ax.get_ylim()
    span = hi - lo if hi > lo else 1.0
    items = sorted(items, key=lambda i: i[2])
    placed = []
    for label, x, y, color in items:
        f = min(max((y - lo) / span, 0.0), 1.0)
        if placed and f < placed[-1] + min_gap:
            f = placed[-1] + min_gap
        placed.append(f)
    over = placed[-1] - 0.97
    if over > 0:                       # pushed out at the top: move the stack down
        placed = [max(f - over, 0.03 + i * min_gap) for i, f in enumerate(placed)]
    for (label, x, y, color), f in zip(items, placed):
        ax.annotate(label, xy=(1.0, f), xycoords=('axes fraction', 'axes fraction'),
                    xytext=(4, 0), textcoords='offset points', va='center',
                    ha='left', color=color, fontsize=9, fontweight='bold',
                    annotation_clip=False)


def _shade_skipped(ax, t, updated) -> None:
    """Grey background where the filter did not update (gating, stale input, ...)."""
    if t.size == 0:
        return
    ax.fill_between(t, 0, 1, where=~updated, step='post', color=SKIP_COLOR,
                    transform=ax.get_xaxis_transform(), linewidth=0, zorder=0)


def _traces(results, which):
    """(algorithm, non-empty trace of ``which``) for CKF then RECKF (then the paper
    mode's), as run."""
    for alg in ORDER:
        tr = getattr(results[alg], which) if alg in results else None
        if tr is not None and len(tr):
            yield alg, tr


def _relative(t, t0):
    return np.asarray(t, dtype=float) - t0


def _moving_average(t, y, window_s: float) -> np.ndarray:
    if y.size < 2:
        return y.copy()
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    n = max(1, int(round(window_s / dt)) if dt > 0 else 1)
    c = np.cumsum(np.insert(y, 0, 0.0))
    out = np.empty_like(y)
    for i in range(y.size):            # causal, shorter window at the start
        j = max(0, i + 1 - n)
        out[i] = (c[i + 1] - c[j]) / (i + 1 - j)
    return out


def _wheel_accel(t, omega) -> np.ndarray:
    if t.size < 2:
        return np.zeros_like(omega)
    return np.gradient(omega, t, axis=0)


def _save(fig, path: Path) -> Path:
    fig.savefig(path)
    return path


def _input_axes(ax, ylabel: str, t_span: float, title: str, zero_line: bool = False) -> None:
    """An input figure's axes: the zero line (``zero_line``), the labels, the time
    range (``t_span`` s from the first message) and the title."""
    if zero_line:
        ax.axhline(0.0, color='0.4', linewidth=0.7)
    ax.set_ylabel(ylabel)
    ax.set_xlabel('time since the first message [s]')
    ax.set_xlim(0.0, max(t_span, 1e-3))
    ax.set_title(title, fontsize=10, loc='left')


def _estimate_figure(results: Mapping, which: str, t0: float, title: str, unit: str,
                     truth_topic: str, scale: float, innov_labels, innov_unit: str,
                     innov_scale: float, ylim_pad: float):
    first = next(iter(results.values()))
    n_innov = len(innov_labels)
    fig, axes = _figure(1 + n_innov, height=4.0 + 2.0 * n_innov, ratios=[3] + [1.4] * n_innov)
    ax = axes[0]
    ref = results['reckf'] if 'reckf' in results else first
    ref_trace = getattr(ref, which)
    for a in axes:
        _shade_skipped(a, _relative(ref_trace.t, t0), ref_trace.updated)
    labels = []
    tt, vv = ref.truth.get(truth_topic, (np.empty(0), np.empty(0)))
    t_end = ref.t_end if ref.t_end is not None else (ref_trace.t[-1] if len(ref_trace) else t0)
    if tt.size:
        x = np.append(_relative(tt, t0), t_end - t0)
        y = np.append(vv, vv[-1]) * scale
        ax.step(x, y, where='post', color=COLORS['truth'], linewidth=1.6, zorder=4)
        labels.append(('truth', x[-1], y[-1], COLORS['truth']))
    values = []
    for alg, tr in _traces(results, which):
        x = _relative(tr.t, t0)
        y, s = tr.value * scale, 2.0 * tr.stddev * scale
        ax.fill_between(x, y - s, y + s, color=COLORS[alg], alpha=0.15, linewidth=0, zorder=2)
        ax.plot(x, y, color=COLORS[alg], linewidth=1.3, zorder=3)
        labels.append((f'{NAMES[alg]} ±2σ', x[-1], y[-1], COLORS[alg]))
        values.append(y)
    truth_vals = vv * scale if tt.size else np.empty(0)
    allv = np.concatenate(values + [truth_vals]) if values or tt.size else np.empty(0)
    if allv.size:
        lo, hi = float(np.nanmin(allv)), float(np.nanmax(allv))
        pad = max(ylim_pad * scale, 0.08 * (hi - lo))
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_ylabel(unit)
    ax.set_title(title + '\nshaded: no filter update at that sample (gating or stale input)',
                 fontsize=10, loc='left')
    _label_ends(ax, labels)
    for k, label in enumerate(innov_labels):
        a = axes[1 + k]
        items = []
        for alg, tr in _traces(results, which):
            x = _relative(tr.t, t0)
            y = tr.innovation[:, k] * innov_scale
            a.plot(x, y, '.', markersize=2.0, color=COLORS[alg], alpha=0.6, zorder=3)
            ok = np.isfinite(y)
            if ok.any():
                items.append((NAMES[alg], x[ok][-1], float(np.nanmedian(y[ok])), COLORS[alg]))
        a.axhline(0.0, color='0.4', linewidth=0.7)
        a.set_ylabel(f'{label}\n{innov_unit}', fontsize=9)
        _label_ends(a, items, min_gap=0.25)
    axes[-1].set_xlabel('time since the first message [s]')
    axes[-1].set_xlim(0.0, max(t_end - t0, 1e-3))
    return fig


FIGURES = ('speed', 'acceleration', 'tyre_forces', 'mass', 'front_axle_distance')


def write_figures(results: Mapping, out_dir, name: str = 'bag',
                  test_label: Optional[str] = None) -> list[Path]:
    """Write the five PNGs for ``results`` (``{algorithm: ReplayResult}``); their paths.

    The results must come from ``replay(..., record_inputs=True)`` for the
    input figures (speed, acceleration, tyre forces); without inputs those
    figures show what the traces carry.
    """
    if not results:
        raise ValueError('no results to plot')
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = make_figures(results, name, test_label)
    return [_save(figs[key], out / f'{name}_{key}.png') for key in FIGURES]


def make_figures(results: Mapping, name: str = 'bag', test_label: Optional[str] = None) -> dict:
    """The five figures (matplotlib ``Figure``, keys :data:`FIGURES`), not yet saved."""
    from .replay import TRUTH_A, TRUTH_MASS
    if not results:
        raise ValueError('no results to plot')
    first = results['reckf'] if 'reckf' in results else next(iter(results.values()))
    t0 = first.t0 if first.t0 is not None else 0.0
    t_end = first.t_end if first.t_end is not None else t0
    params = first.mass_estimator.params
    R, J = params['wheel_radius'], params['wheel_inertia']
    label = test_label or name
    figs = {
        'speed': 'Fig. 4 / 9', 'acceleration': 'Fig. 5 / 10', 'tyre_forces': 'Fig. 6 / 11',
        'mass': 'Fig. 7 / 12', 'front_axle_distance': 'Fig. 8 / 13'}
    made = {}
    inputs = first.inputs or {}

    # speed
    fig, (ax,) = _figure()
    items = []
    vel = inputs.get('velocity', np.empty((0, 2)))
    if len(vel):
        x = _relative(vel[:, 0], t0)
        ax.plot(x, vel[:, 1] * 3.6, color='black', linewidth=1.4)
        items.append(('ground speed', x[-1], vel[-1, 1] * 3.6, 'black'))
    ws = inputs.get('wheel_speed', np.empty((0, 5)))
    if len(ws):
        x = _relative(ws[:, 0], t0)
        for cols, axle, color in (((1, 2), 'front', '#2ca02c'), ((3, 4), 'rear', '#9467bd')):
            y = ws[:, list(cols)].mean(axis=1) * R * 3.6
            ax.plot(x, y, color=color, linewidth=0.9, linestyle='--')
            items.append((f'{axle} ω·R', x[-1], y[-1], color))
    _input_axes(ax, 'speed [km/h]', t_end - t0,
                f'{label}: vehicle speed (cf. paper {figs["speed"]})\nsolid: ground speed '
                f'(velocity topic); dashed: mean wheel speed × R per axle')
    _label_ends(ax, items, min_gap=0.07)
    made['speed'] = fig

    # acceleration
    fig, (ax,) = _figure()
    tr = first.mass
    x = _relative(tr.t, t0)
    if len(tr):
        ax.plot(x, tr.a_x, color='0.6', linewidth=0.6)
        smooth = _moving_average(tr.t, tr.a_x, 0.1)
        ax.plot(x, smooth, color='black', linewidth=1.4)
        _label_ends(ax, [('IMU a_x, raw', x[-1], float(tr.a_x[-1]), '0.45'),
                         ('0.1 s moving average (causal)', x[-1], float(smooth[-1]), 'black')],
                    min_gap=0.08)
    _input_axes(ax, 'longitudinal specific force [m/s²]', t_end - t0,
                f'{label}: longitudinal acceleration, accelerometer (cf. paper '
                f'{figs["acceleration"]})', zero_line=True)
    made['acceleration'] = fig

    # tyre forces per axle
    fig, (ax,) = _figure()
    tq = inputs.get('wheel_torque', np.empty((0, 5)))
    items = []
    if len(tq) and len(ws) > 1:
        accel = _wheel_accel(ws[:, 0], ws[:, 1:])
        acc_at = np.column_stack([np.interp(tq[:, 0], ws[:, 0], accel[:, k]) for k in range(4)])
        forces = (tq[:, 1:] - J * acc_at) / R
        x = _relative(tq[:, 0], t0)
        for cols, axle, color in (((0, 1), 'front axle', '#2ca02c'),
                                  ((2, 3), 'rear axle', '#9467bd')):
            y = forces[:, list(cols)].sum(axis=1)
            ax.plot(x, y, color=color, linewidth=1.2)
            items.append((axle, x[-1], y[-1], color))
        total = forces.sum(axis=1)
        ax.plot(x, total, color='black', linewidth=0.9, linestyle=':')
        items.append(('total', x[-1], total[-1], 'black'))
    elif 'force' in first.mass.extra:
        y = first.mass.extra['force']
        ax.plot(x, y, color='black', linewidth=1.2)
        items.append(('total (as the mass filter used it)', x[-1], y[-1], 'black'))
    _input_axes(ax, 'longitudinal tyre force [N]', t_end - t0,
                f'{label}: tyre forces per axle, (T − J·dω/dt)/R from the wheel topics '
                f'(cf. paper {figs["tyre_forces"]})', zero_line=True)
    _label_ends(ax, items, min_gap=0.07)
    made['tyre_forces'] = fig

    # mass
    fig = _estimate_figure(
        results, 'mass', t0,
        f'{label}: estimated mass, each filter run vs truth (cf. paper {figs["mass"]})',
        'mass [kg]', TRUTH_MASS, 1.0, ['innovation a_x − ẑ'], '[m/s²]', 1.0, 20.0)
    made['mass'] = fig

    # a
    fig = _estimate_figure(
        results, 'cg', t0,
        f'{label}: CG to front axle a, each filter run vs truth (cf. paper '
        f'{figs["front_axle_distance"]})',
        'a [m]', TRUTH_A, 1.0, ['front load innov.', 'rear load innov.'], '[kN]', 1e-3, 0.05)
    made['front_axle_distance'] = fig
    return made
