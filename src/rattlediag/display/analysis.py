"""Plots of `rattlediag analyze`: spectrogram, rpm track, rpm-order map, order spectrum, phase histogram."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import new_figure, save

__all__ = [
    "plot_spectrogram",
    "plot_rpm_track",
    "plot_rpm_order_map",
    "plot_order_spectrum",
    "plot_phase_histogram",
    "plot_order_levels",
    "plot_third_octave",
    "save_analysis_plots",
]


def _ax(ax):
    if ax is None:
        fig, ax = new_figure()
        return fig, ax
    return ax.figure, ax


def plot_spectrogram(spec, *, ax=None, f_max_hz: float | None = None, track=None, orders=(2.0, 4.0)):
    """Spectrogram in dB re 20 µPa (with optional order lines from an rpm track); returns the Axes."""
    fig, ax = _ax(ax)
    lv = spec.level_db
    f = spec.freqs_hz
    sel = f <= (f_max_hz or f[-1])
    top = float(np.percentile(lv[sel], 99.5))
    m = ax.pcolormesh(spec.times_s, f[sel], lv[sel], shading="auto", vmin=top - 60, vmax=top, cmap="magma",
                      rasterized=True)
    fig.colorbar(m, ax=ax, label=f"level [dB{'(A)' if spec.weighting == 'A' else ''} re 20 µPa]")
    if track is not None and track.rpm.size > 1:
        for o in orders:
            ax.plot(track.times_s, o * track.rpm / 60.0, lw=0.8, ls="--", color="c", alpha=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("frequency [Hz]")
    return ax


def plot_rpm_track(track, *, ax=None, reference=None):
    """Engine speed [rpm] over time with the per-frame confidence; returns the Axes."""
    fig, ax = _ax(ax)
    ax.plot(track.times_s, track.rpm, lw=1.2, label=f"rpm ({track.source})")
    if reference is not None:
        ax.plot(reference.times_s, reference.rpm, lw=0.8, ls="--", label="reference")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("engine speed [rpm]")
    if track.source == "estimated":
        ax2 = ax.twinx()
        ax2.plot(track.times_s, track.confidence, color="0.6", lw=0.6)
        ax2.set_ylim(0, 1.05)
        ax2.set_ylabel("confidence [-]")
    ax.legend(loc="upper left")
    return ax


def plot_rpm_order_map(ospec, *, ax=None, max_order: float = 12.0):
    """rpm-order map (segment level in dB re 20 µPa); returns the Axes."""
    fig, ax = _ax(ax)
    sel = ospec.orders <= max_order
    lv = ospec.level_db(ospec.map_amplitude[:, sel])
    top = float(np.percentile(lv, 99.5))
    order = np.argsort(ospec.map_rpm)
    m = ax.pcolormesh(ospec.orders[sel], ospec.map_rpm[order], lv[order], shading="nearest", vmin=top - 50, vmax=top,
                      cmap="viridis", rasterized=True)
    fig.colorbar(m, ax=ax, label="order level [dB re 20 µPa]")
    ax.set_xlabel("engine order [-]")
    ax.set_ylabel("engine speed [rpm]")
    return ax


def plot_order_spectrum(ospec, *, ax=None, max_order: float = 12.0):
    """Order spectrum (level in dB re 20 µPa against engine order); returns the Axes."""
    fig, ax = _ax(ax)
    sel = ospec.orders <= max_order
    ax.plot(ospec.orders[sel], ospec.level_db()[sel], lw=1.0)
    ax.set_xlabel("engine order [-]")
    ax.set_ylabel("order level [dB re 20 µPa]")
    ax.set_xticks(np.arange(0, max_order + 0.1, 1.0))
    ax.grid(alpha=0.3)
    return ax


def plot_phase_histogram(features, *, ax=None):
    """Impacts per firing-cycle phase bin; returns the Axes."""
    fig, ax = _ax(ax)
    c = np.asarray(features.phase_hist_deg)
    h = np.asarray(features.phase_hist)
    w = (c[1] - c[0]) if c.size > 1 else 10.0
    ax.bar(c, h, width=0.9 * w)
    ax.set_xlabel("firing-cycle phase [deg] (offset arbitrary without a TDC reference)")
    ax.set_ylabel("impacts [-]")
    ax.set_title(f"{features.n_impacts} impacts, {features.impacts_per_cycle:.2f} per engine cycle, {features.sides}")
    ax.set_xlim(0, 360)
    return ax


def plot_order_levels(order_tracks: dict, *, ax=None):
    """Order level [dB re 20 µPa] against engine speed for the Vold-Kalman orders; returns the Axes."""
    fig, ax = _ax(ax)
    for o, (r, lv) in sorted(order_tracks.items()):
        ax.plot(r, lv, marker=".", lw=1.0, label=f"order {o:g}")
    ax.set_xlabel("engine speed [rpm]")
    ax.set_ylabel("order level [dB re 20 µPa]")
    ax.legend()
    ax.grid(alpha=0.3)
    return ax


def plot_third_octave(levels: dict, *, ax=None):
    """1/3-octave band levels, Z and A weighted [dB re 20 µPa], from the analysis ``levels``; returns the Axes."""
    fig, ax = _ax(ax)
    to = levels["third_octave"]
    fc = np.asarray(to["centres_Hz"], dtype=float)
    x = np.arange(fc.size)
    for k, (key, lab) in enumerate((("Z_dB", "Z"), ("A_dB", "A"))):
        v = np.array([np.nan if u is None else u for u in to[key]], dtype=float)
        ax.bar(x + (k - 0.5) * 0.4, v, width=0.4, label=f"L{lab}", alpha=0.8)
    ax.set_xticks(x[::3], [f"{f:.3g}" for f in fc[::3]])
    ax.set_xlabel("1/3-octave mid-band frequency [Hz]")
    ax.set_ylabel("band level [dB re 20 µPa]")
    ax.legend()
    ax.grid(alpha=0.3, axis="y")
    return ax


def save_analysis_plots(result, folder: str | Path) -> list[Path]:
    """Write the PNGs of one analysis into ``folder``; returns the paths written."""
    folder = Path(folder)
    out = []
    if result.spectrogram is not None:
        fig, ax = new_figure()
        plot_spectrogram(result.spectrogram, ax=ax, f_max_hz=min(result.sample_rate_Hz / 2, 8000.0))
        out.append(save(fig, folder / "spectrogram.png"))
        if result.track is not None and result.track.rpm.size > 1:
            fig, ax = new_figure()
            fo = result.extra.get("cylinders", 4) / (result.extra.get("strokes", 4) / 2)
            plot_spectrogram(result.spectrogram, ax=ax, f_max_hz=float(8 * fo * np.max(result.track.rpm) / 60),
                             track=result.track, orders=tuple(fo * k for k in (1, 2, 3)))
            ax.set_title("rpm-frequency map (dashed: firing-order harmonics)")
            out.append(save(fig, folder / "rpm_frequency_map.png"))
    if result.track is not None:
        fig, ax = new_figure()
        plot_rpm_track(result.track, ax=ax)
        out.append(save(fig, folder / "rpm_track.png"))
    if result.order_spec is not None:
        fig, ax = new_figure()
        plot_rpm_order_map(result.order_spec, ax=ax)
        out.append(save(fig, folder / "rpm_order_map.png"))
        fig, ax = new_figure()
        plot_order_spectrum(result.order_spec, ax=ax)
        out.append(save(fig, folder / "order_spectrum.png"))
    if result.order_tracks:
        fig, ax = new_figure()
        plot_order_levels(result.order_tracks, ax=ax)
        out.append(save(fig, folder / "order_levels.png"))
    if result.features is not None:
        fig, ax = new_figure()
        plot_phase_histogram(result.features, ax=ax)
        out.append(save(fig, folder / "phase_histogram.png"))
    lv = result.extra.get("levels")
    if lv and lv["third_octave"]["centres_Hz"]:
        fig, ax = new_figure()
        plot_third_octave(lv, ax=ax)
        out.append(save(fig, folder / "third_octave.png"))
    return out
