"""Plots of the sound chain: predicted level and regime against speed, the C_M/C_s regime map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import new_figure, save

__all__ = ["plot_level_vs_speed", "plot_regime_map", "save_level_vs_speed", "save_regime_map"]

_REGIME_COLOURS = {
    "no_impact": "#d9d9d9",
    "single_sided": "#9ecae1",
    "double_sided": "#fdae6b",
    "irregular": "#e377c2",
}


def plot_level_vs_speed(result, *, axes=None):
    """Predicted level [dB(A)] (top) and regime (bottom) against engine speed [rpm].

    Parameters
    ----------
    result : rattlediag.prediction.PredictResult
        Operating points.
    axes : (Axes, Axes), optional
        Where to draw.

    Returns
    -------
    (Axes, Axes)
    """
    if axes is None:
        _, axes = new_figure(2, 1, figsize=(8.0, 6.0), sharex=True, height_ratios=(3, 1))
    ax_l, ax_r = axes
    regimes = list(_REGIME_COLOURS)
    threshold = getattr(result, "audible_threshold_dBA", None)
    floor = -np.inf if threshold is None else threshold - 10.0
    for model, marker in (("impact", "o"), ("driveline", "s")):
        pts = [p for p in result.points if p.model == model]
        if not pts:
            continue
        s = np.array([p.speed_rpm for p in pts])
        lv = np.array([np.nan if p.level_dBA is None else p.level_dBA for p in pts])
        line, = ax_l.plot(s, lv, marker=marker, label=f"{model} model")
        # points below the audibility threshold (grazing impacts) sit on the floor, open markers
        quiet = np.isfinite(lv) & (lv < floor)
        if np.any(quiet):
            ax_l.plot(s[quiet], np.full(quiet.sum(), floor), linestyle="none", marker="v",
                      markerfacecolor="none", color=line.get_color())
        ax_r.scatter(s, [regimes.index(p.regime) for p in pts], marker=marker,
                     c=[_REGIME_COLOURS[p.regime] for p in pts], edgecolors="k", s=50, label=model)
    if threshold is not None:
        ax_l.axhline(threshold, color="0.5", linestyle=":", label=f"audible threshold {threshold:g} dB(A)")
        lo, hi = ax_l.get_ylim()
        ax_l.set_ylim(max(lo, floor - 3.0), max(hi, threshold + 10.0))
    ax_l.set_ylabel("predicted level [dB(A) re 20 µPa]")
    ax_l.set_title(f"Rattle level ({result.calibration.source} calibration)")
    ax_l.grid(True, alpha=0.3)
    ax_l.legend()
    ax_r.set_yticks(range(len(regimes)), regimes)
    ax_r.set_ylim(-0.5, len(regimes) - 0.5)
    ax_r.set_xlabel("engine speed [rpm]")
    ax_r.grid(True, alpha=0.3)
    return ax_l, ax_r


def plot_regime_map(result, *, restitution: float, pr_map=None, ax=None):
    """Operating points on the C_M/C_s plane over the regime map of the impact model.

    The background is the regime of the harmonic impact model (p_R map, nearest grid point at the
    restitution closest to ``restitution``), with the rattle threshold ``Gamma = 1/(C_M C_s) = 1``.

    Parameters
    ----------
    result : rattlediag.prediction.PredictResult
        Operating points.
    restitution : float
        Restitution of the gear (selects the map's slice).
    pr_map : PRMap, optional
        Map (default: the shipped one).
    ax : Axes, optional
        Where to draw.

    Returns
    -------
    Axes
    """
    from matplotlib.colors import ListedColormap

    from ..prediction import REGIMES, load_pr_map

    if ax is None:
        _, ax = new_figure(figsize=(7.0, 5.5))
    m = pr_map if pr_map is not None else load_pr_map()
    pts = [p for p in result.points if p.C_M is not None and p.C_s is not None]
    cm = np.array([p.C_M for p in pts]) if pts else np.array([0.3])
    cs = np.array([p.C_s for p in pts]) if pts else np.array([1.0])
    x = np.geomspace(min(cm.min() / 4, 0.01), max(cm.max() * 4, 2.0), 220)
    y = np.geomspace(max(min(cs.min() / 4, 0.1), m.eta[0]), min(max(cs.max() * 4, 10.0), m.eta[-1]), 200)
    X, Y = np.meshgrid(x, y)
    e = float(m.restitution[np.argmin(np.abs(m.restitution - restitution))])
    codes = m.regime_array(1.0 / (X * Y), Y, e).astype(float)
    codes[codes < 0] = np.nan
    cmap = ListedColormap([_REGIME_COLOURS[r] for r in REGIMES])
    ax.pcolormesh(X, Y, codes, cmap=cmap, vmin=-0.5, vmax=len(REGIMES) - 0.5, shading="auto")
    ax.plot(x, 1.0 / x, "k--", lw=1, label="Gamma = 1 (rattle threshold)")
    for r in REGIMES:
        ax.scatter([], [], c=_REGIME_COLOURS[r], marker="s", label=r)
    for model, marker in (("impact", "o"), ("driveline", "s")):
        sel = [p for p in pts if p.model == model]
        if sel:
            ax.scatter([p.C_M for p in sel], [p.C_s for p in sel], marker=marker, c="k", s=30, label=f"{model} points")
            for p in sel:
                ax.annotate(f"{p.speed_rpm:.0f}", (p.C_M, p.C_s), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(y[0], y[-1])
    ax.set_xlabel("C_M = R2 / (m2 omega^2 x_eta) [-]")
    ax.set_ylabel("C_s = x_eta / X1 [-]")
    ax.set_title(f"Operating points on the regime map (harmonic impact model, e = {e:g})")
    ax.legend(fontsize=7, loc="lower left")
    return ax


def save_level_vs_speed(result, path: str | Path) -> Path:
    """Write :func:`plot_level_vs_speed` as PNG (atomically).

    Parameters
    ----------
    result : rattlediag.prediction.PredictResult
        Operating points.
    path : str or Path
        Output PNG.
    """
    ax_l, _ = plot_level_vs_speed(result)
    return save(ax_l.figure, path)


def save_regime_map(result, path: str | Path, *, restitution: float) -> Path:
    """Write :func:`plot_regime_map` as PNG (atomically).

    Parameters
    ----------
    result : rattlediag.prediction.PredictResult
        Operating points.
    path : str or Path
        Output PNG.
    restitution : float
        Restitution of the gear.
    """
    ax = plot_regime_map(result, restitution=restitution)
    return save(ax.figure, path)
