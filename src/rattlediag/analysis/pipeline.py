"""The whole diagnosis of one signal, streamed in blocks (what `rattlediag analyze` runs).

One pass over the file keeps only reduced data: the signal decimated to about
4 kHz (engine orders), the impact-band envelope at the same rate, running moments,
band energies and a display spectrogram averaged to at most ``max_display_frames``
columns.  A one-hour 48 kHz file therefore needs some 10 bytes per output sample
at 4 kHz plus the score matrix of the speed tracker (see benchmarks/bench_analyze.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import AudioFormatError, ParameterError
from ..units import P_REF
from . import rpm as rpm_mod
from ._blocks import Buffer, Decimator, Moments, StreamFilter, decimation_factor
from ._levels_stream import LevelStream
from .io import SignalSource, channel_index
from .orders import OrderSpectrum, order_levels_vs_rpm, order_spectrum, strongest_orders, vold_kalman_amplitude
from .rattle import (UNLOCKED_P, UNLOCKED_PROB_CAP, RattleFeatures, RattleInputs, RattleVerdict, classify,
                     rattle_features, unlocked_and_sparse)
from .rpm import RpmTrack
from .spectra import Spectrogram, a_weighting_db

__all__ = ["SpeedSource", "AnalysisResult", "analyze_source", "analyze_array"]


@dataclass(frozen=True)
class SpeedSource:
    """Where the engine speed comes from (one of the SPEC options, or none = estimated)."""

    rpm: float | None = None
    rpm_channel: int | str | None = None
    rpm_scale: float | None = None
    tacho_channel: int | str | None = None
    pulses_per_rev: float | None = None
    rpm_csv: str | None = None

    def kind(self) -> str:
        given = [k for k, v in (("--rpm", self.rpm), ("--rpm-channel", self.rpm_channel),
                                ("--tacho-channel", self.tacho_channel), ("--rpm-csv", self.rpm_csv)) if v is not None]
        if len(given) > 1:
            raise ParameterError(f"give one speed source, not {' and '.join(given)}")
        if self.rpm_channel is not None and self.rpm_scale is None:
            raise ParameterError("--rpm-channel needs --rpm-scale (rpm per unit of the channel)")
        if self.tacho_channel is not None and self.pulses_per_rev is None:
            raise ParameterError("--tacho-channel needs --pulses-per-rev")
        if self.rpm_scale is not None and self.rpm_channel is None:
            raise ParameterError("--rpm-scale applies to --rpm-channel only")
        if self.pulses_per_rev is not None and self.tacho_channel is None:
            raise ParameterError("--pulses-per-rev applies to --tacho-channel only")
        return {"--rpm": "given", "--rpm-channel": "channel", "--tacho-channel": "tacho", "--rpm-csv": "csv"}.get(
            given[0] if given else "", "estimated")


@dataclass(frozen=True, eq=False)
class AnalysisResult:
    """Everything `analyze` reports and plots.

    Attributes
    ----------
    file : str
    sample_rate_Hz, duration_s : float
    channel : int
    level_dB, level_dBA : float
        Z- and A-weighted Leq [dB re 20 µPa] (for pressure in Pa).
    track : RpmTrack or None
    order_spec : OrderSpectrum or None
    orders : list of dict
        Strongest orders ``{order, level_dB}``.
    impulsiveness : dict
    features : RattleFeatures or None
    verdict : RattleVerdict
    spectrogram : Spectrogram
        Display spectrogram (averaged frames).
    order_tracks : dict
        order -> (rpm_centres, level_dB) from Vold-Kalman extraction.
    warnings : list of str
    """

    file: str
    sample_rate_Hz: float
    duration_s: float
    channel: int
    level_dB: float
    level_dBA: float
    track: RpmTrack | None
    order_spec: OrderSpectrum | None
    orders: list
    impulsiveness: dict
    features: RattleFeatures | None
    verdict: RattleVerdict
    spectrogram: Spectrogram | None
    order_tracks: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The SPEC JSON document of `rattlediag analyze`."""
        rpm = self.track.summary() if self.track is not None else {
            "source": None, "median": None, "min": None, "max": None, "confidence": 0.0}
        f = self.features
        return {
            "file": self.file,
            "sample_rate_Hz": self.sample_rate_Hz,
            "duration_s": self.duration_s,
            "channel": self.channel,
            "level_dB": self.level_dB,
            "level_dBA": self.level_dBA,
            "loudness": self.extra.get("loudness"),
            "levels": ({k: v for k, v in self.extra["levels"].items() if not k.startswith("_")}
                       if self.extra.get("levels") else None),
            "rpm": rpm,
            "orders": self.orders,
            "impulsiveness": self.impulsiveness,
            "rattle": {
                "detected": self.verdict.detected,
                "confidence": self.verdict.confidence,
                "probability": self.verdict.probability,
                "severity": self.verdict.severity,
                # impacts attributed to rattle (0 when none is detected; the detector's raw
                # count of impact-like events stays in features)
                "impacts_per_s": f.impacts_per_s if f and self.verdict.detected else 0.0,
                "impacts_per_cycle": f.impacts_per_cycle if f and self.verdict.detected else 0.0,
                "regime": self.verdict.regime,
                "features": f.to_dict() if f else None,
            },
            "warnings": list(self.warnings),
        }


class _SpecAccumulator:
    """Display spectrogram computed block by block, frames averaged in groups."""

    def __init__(self, fs: float, n_fft: int, hop: int, n_total: int, max_frames: int):
        self.fs, self.n_fft, self.hop = fs, n_fft, hop
        self.w = np.hanning(n_fft + 2)[1:-1]
        self.scale = 2.0 / np.sum(self.w) ** 2
        total_frames = max(1, (n_total - n_fft) // hop + 1)
        self.group = max(1, math.ceil(total_frames / max_frames))
        self.buf = np.zeros(0)
        self.cols: list[np.ndarray] = []
        self.acc = np.zeros(n_fft // 2 + 1)
        self.nacc = 0
        self.times: list[float] = []
        self.tacc = 0.0
        self.frame = 0

    def update(self, x: np.ndarray) -> None:
        from .spectra import frames

        self.buf = np.concatenate([self.buf, x])
        fr = frames(self.buf, self.n_fft, self.hop)
        for i in range(0, fr.shape[0], 64):
            p = np.abs(np.fft.rfft(fr[i : i + 64] * self.w, axis=1)) ** 2 * self.scale
            for row in p:
                self.acc += row
                self.tacc += (self.frame * self.hop + self.n_fft / 2) / self.fs
                self.nacc += 1
                self.frame += 1
                if self.nacc == self.group:
                    self._flush()
        self.buf = self.buf[fr.shape[0] * self.hop :]

    def _flush(self) -> None:
        if self.nacc:
            self.cols.append((self.acc / self.nacc).astype(np.float32))
            self.times.append(self.tacc / self.nacc)
        self.acc = np.zeros_like(self.acc)
        self.nacc = 0
        self.tacc = 0.0

    def result(self, weighting: str) -> Spectrogram | None:
        self._flush()
        if not self.cols:
            return None
        f = np.fft.rfftfreq(self.n_fft, 1 / self.fs)
        p = np.stack(self.cols, axis=1)
        if weighting == "A":
            with np.errstate(divide="ignore"):
                p = p * (10 ** (a_weighting_db(f) / 10))[:, None].astype(np.float32)
        return Spectrogram(freqs_hz=f, times_s=np.array(self.times), power=p, weighting=weighting)


def analyze_source(
    src: SignalSource,
    *,
    channel: int | str = 0,
    pa_per_unit: float = 1.0,
    speed: SpeedSource | None = None,
    cylinders: int = 4,
    strokes: int = 4,
    acfg=None,
    weighting: str = "Z",
    orders_vk: tuple[float, ...] | None = None,
    vk_bandwidth_orders: float | None = None,
    vk_bandwidth_hz: float | None = None,
    loudness: bool = False,
    block_frames: int = 1 << 17,
    max_display_frames: int = 1200,
    progress=None,
) -> AnalysisResult:
    """Analyse one channel of a signal file (see module docstring).

    Parameters
    ----------
    src : SignalSource
        Opened signal (:func:`rattlediag.analysis.io.open_signal`).
    channel : int or str
        Channel to analyse.
    pa_per_unit : float
        Calibration [Pa per file unit].
    speed : SpeedSource, optional
        Speed source; default: estimated from the signal.
    cylinders, strokes : int
        Engine layout.
    acfg : AnalysisConfig, optional
        Analysis settings (FFT sizes, impact band, rpm search range).
    weighting : {"Z", "A"}
        Weighting of the display spectrogram.
    orders_vk : tuple of float, optional
        Orders extracted with the Vold-Kalman filter for the order-vs-rpm levels
        (default: the firing order and its double).
    vk_bandwidth_orders : float, optional
        Vold-Kalman bandwidth [orders] (default ``acfg.vk_bandwidth_orders``).
    vk_bandwidth_hz : float, optional
        Constant Vold-Kalman bandwidth [Hz] instead of ``vk_bandwidth_orders``.
    loudness : bool
        Also compute the ISO 532-1 stationary loudness [sone] of the first
        ``acfg.loudness_span_s`` seconds (:func:`rattlediag.levels.loudness_zwst`; slow).
    block_frames : int
        Samples per block read.
    max_display_frames : int
        Columns of the display spectrogram.
    progress : callable, optional
        Called with the fraction done (0..1) after each block.

    Returns
    -------
    AnalysisResult
    """
    from scipy.signal import butter

    from ..config import AnalysisConfig

    acfg = acfg or AnalysisConfig()
    if vk_bandwidth_orders is None:
        vk_bandwidth_orders = acfg.vk_bandwidth_orders
    speed = speed or SpeedSource()
    kind = speed.kind()
    fo = rpm_mod.firing_order(cylinders, strokes)
    if not (math.isfinite(pa_per_unit) and pa_per_unit > 0):
        raise ParameterError(f"--pa-per-unit={pa_per_unit} must be > 0")
    ch = channel_index(src, channel)
    chans = [ch]
    rch = tch = None
    if kind == "channel":
        rch = channel_index(src, speed.rpm_channel, flag="--rpm-channel")
        chans.append(rch)
    if kind == "tacho":
        tch = channel_index(src, speed.tacho_channel, flag="--tacho-channel")
        chans.append(tch)
    fs = src.fs
    warn: list[str] = []
    q = decimation_factor(fs)
    fs_low = fs / q
    dec = Decimator(fs, q)
    rdec = Decimator(fs, q) if rch is not None else None
    tacho = rpm_mod.TachoEdges(fs) if tch is not None else None
    lo_hz = min(acfg.band_low_Hz, 0.2 * fs)
    hi_hz = min(acfg.band_high_Hz, 0.45 * fs)
    if hi_hz <= lo_hz * 1.2:
        raise ParameterError(
            f"analysis.band_low_Hz={acfg.band_low_Hz:g} Hz: the impact band needs fs > {2.5 * acfg.band_low_Hz:g} Hz "
            f"(file has {fs:g} Hz)")
    bandf = StreamFilter(butter(4, [lo_hz, hi_hz], btype="band", fs=fs, output="sos"))
    envf = StreamFilter(butter(2, min(400.0, 0.4 * fs_low), fs=fs, output="sos"))
    env_phase = 0
    mom, bmom = Moments(), Moments()
    # three log-equal sub-bands of the impact band: tooth impacts are impulsive in all of them
    edges = np.geomspace(lo_hz, hi_hz, 4)
    subf = [StreamFilter(butter(3, [edges[i], edges[i + 1]], btype="band", fs=fs, output="sos")) for i in range(3)]
    submom = [Moments() for _ in range(3)]
    q_sub = 4 * q  # sub-band envelopes at about 1 kHz
    subenvf = [StreamFilter(butter(2, min(200.0, 0.4 * fs_low / 4), fs=fs, output="sos")) for _ in range(3)]
    sub_phase = 0
    n_sub = src.n_frames // q_sub + 2
    sub_parts = [Buffer(n_sub) for _ in range(3)]
    ms_sum = {"A": 0.0, "low": 0.0, "band": 0.0, "high": 0.0}
    centre = math.sqrt(lo_hz * hi_hz)
    spec = _SpecAccumulator(fs, min(acfg.n_fft, 1 << 15), acfg.hop, src.n_frames, max_display_frames)
    lvl = LevelStream(fs)
    n_low = src.n_frames // q + 2
    low_parts, env_parts = Buffer(n_low), Buffer(n_low)
    rpm_parts = Buffer(n_low if rch is not None else 0)
    n_loud = int(acfg.loudness_span_s * fs) if loudness else 0
    loud_parts: list[np.ndarray] = []
    clip_count = 0
    max_raw = 0.0
    at_max = 0
    n_done = 0
    for blk in src.blocks(chans, block_frames=block_frames):
        raw = blk[0]
        if not np.all(np.isfinite(blk)):
            row, col = np.argwhere(~np.isfinite(blk))[0]
            raise AudioFormatError(
                f"{Path(src.path).name}: channel {chans[row]} has a non-finite sample (NaN/Inf) at "
                f"t = {(n_done + col) / fs:.6g} s (sample {n_done + col})")
        a = np.abs(raw)
        if src.full_scale is not None:
            clip_count += int(np.count_nonzero(a >= 0.9999 * src.full_scale))
        bmax = float(a.max())
        if bmax > max_raw * (1 + 1e-12):
            max_raw, at_max = bmax, int(np.count_nonzero(a >= bmax * (1 - 1e-9)))
        elif bmax >= max_raw * (1 - 1e-9):
            at_max += int(np.count_nonzero(a >= max_raw * (1 - 1e-9)))
        x = raw * pa_per_unit
        mom.update(x)
        X = np.fft.rfft(x)
        pw = X.real**2 + X.imag**2
        f = np.fft.rfftfreq(x.size, 1 / fs)
        fac = np.full(f.size, 2.0)
        fac[0] = 1.0
        if x.size % 2 == 0:
            fac[-1] = 1.0
        pw = pw * fac / float(x.size) ** 2 * x.size  # energy per bin [Pa^2 * samples]
        with np.errstate(divide="ignore"):
            ms_sum["A"] += float(np.sum(pw * 10 ** (a_weighting_db(f) / 10)))
        ms_sum["low"] += float(np.sum(pw[(f >= 20) & (f < 500)]))
        ms_sum["band"] += float(np.sum(pw[(f >= lo_hz) & (f < hi_hz)]))
        ms_sum["high"] += float(np.sum(pw[(f >= centre) & (f < hi_hz)]))
        low_parts.append(dec(x))
        b = bandf(x)
        bmom.update(b)
        for k, (sf_, sm) in enumerate(zip(subf, submom)):
            bk = sf_(x)
            sm.update(bk)
            ek = subenvf[k](bk * bk)
            sub_parts[k].append(np.sqrt(np.maximum(ek[sub_phase::q_sub], 0.0)))
        sub_phase = (sub_phase - x.size) % q_sub
        e2 = envf(b * b)
        env_parts.append(np.sqrt(np.maximum(e2[env_phase::q], 0.0)))
        env_phase = (env_phase - x.size) % q
        if rdec is not None:
            rpm_parts.append(rdec(blk[1]))
        if tacho is not None:
            tacho.update(blk[-1])
        spec.update(x)
        lvl.update(x)
        if n_done < n_loud:
            loud_parts.append(x[: n_loud - n_done].copy())
        n_done += x.size
        if progress is not None:
            progress(min(1.0, n_done / max(src.n_frames, 1)))
    if n_done == 0:
        raise AudioFormatError(f"{Path(src.path).name} holds no samples")
    if src.kind == "audio" and n_done < src.n_frames:
        warn.append(f"file is truncated: header announces {src.n_frames} samples, {n_done} could be read")
    dur = n_done / fs
    if clip_count == 0 and src.full_scale is None and at_max >= 3 and at_max / n_done > 1e-4 and max_raw > 0:
        clip_count = at_max
    if clip_count and clip_count / n_done > 1e-5:
        warn.append(f"clipping: {100 * clip_count / n_done:.3g}% of the samples are at full scale")
    silent = mom.peak == 0.0
    if silent:
        warn.append("signal is all zero (silence): no speed, orders or rattle")
    ms_z = mom.mean_square
    with np.errstate(divide="ignore"):
        level = float(10 * np.log10(ms_z / P_REF**2)) if ms_z > 0 else float("-inf")
        level_a = float(10 * np.log10(ms_sum["A"] / n_done / P_REF**2)) if ms_sum["A"] > 0 else float("-inf")
    x_low = low_parts.array()  # float32: a one-hour file at 4 kHz is 58 MB
    env = env_parts.array()
    del low_parts, env_parts  # the views keep the buffers
    impuls = {
        "kurtosis": mom.kurtosis if not silent else None,
        "crest_factor": mom.crest_factor if not silent else None,
        "band_kurtosis": bmom.kurtosis if not silent else None,
        "band_crest_factor": bmom.crest_factor if not silent else None,
        "band_Hz": [lo_hz, hi_hz],
        "subband_kurtosis": [sm.kurtosis if not silent else None for sm in submom],
    }
    levels = lvl.result() if not silent else None
    del lvl
    loud = None
    if loudness and not silent:
        from ..levels import loudness_zwst

        seg = np.concatenate(loud_parts)
        loud = {"loudness_sone": loudness_zwst(seg, fs)[0], "span_s": seg.size / fs, "method": "ISO 532-1 stationary"}
    # ------------------------------------------------------------------ speed
    track = None
    if kind == "given":
        track = rpm_mod.rpm_constant(float(speed.rpm), dur)
    elif kind == "channel":
        track = rpm_mod.rpm_from_channel(rpm_parts.array(), fs_low, float(speed.rpm_scale), channel=rch)
    elif kind == "tacho":
        track = tacho.track(float(speed.pulses_per_rev), channel=tch)
    elif kind == "csv":
        track = rpm_mod.rpm_from_csv(speed.rpm_csv)
    elif not silent:
        track = rpm_mod.estimate_rpm(x_low, fs_low, cylinders=cylinders, strokes=strokes,
                                     min_rpm=acfg.min_rpm, max_rpm=acfg.max_rpm)
        if np.median(track.confidence) < 0.3:
            warn.append(f"speed estimate is uncertain (median confidence {np.median(track.confidence):.2f})")
    features = None
    verdict = RattleVerdict(False, 1.0, 0.0, 0, "no_impact")
    ospec = None
    strongest: list = []
    vk_tracks: dict = {}
    if track is not None and not silent:
        th, _ = rpm_mod.crank_angle_uniform(track, x_low.size, fs_low, with_rpm=False)
        r_low = rpm_mod.RpmOnSamples(track, x_low.size, fs_low)  # speed per sample, on demand
        # rattle first, so that the envelopes can be freed before the order analysis (long files)
        m = min(env.size, th.size)
        inp = RattleInputs(env=env[:m], fs_env=fs_low, band_kurtosis=bmom.kurtosis, band_crest=bmom.crest_factor,
                           band_ms=ms_sum["band"] / n_done, low_ms=ms_sum["low"] / n_done,
                           high_ms=ms_sum["high"] / n_done, band_hz=(lo_hz, hi_hz),
                           subband_kurtosis=tuple(sm.kurtosis for sm in submom),
                           subband_ms=tuple(sm.mean_square for sm in submom),
                           subband_env=tuple(sp.array() for sp in sub_parts), fs_subband=fs / q_sub)
        features = rattle_features(inp, th[:m], r_low[0:m:64], cylinders=cylinders, strokes=strokes)
        del inp, env, sub_parts
        verdict = classify(features)
        if unlocked_and_sparse(features):
            warn.append(
                f"{features.n_impacts} impacts ({features.impacts_per_s:.2g} per s) are not locked to the firing "
                f"(Rayleigh p = {features.phase_locking_p:.2g}) and occur in {100 * features.firing_occupancy:.0f} % "
                f"of the firing periods: another impulsive source (load, road, body), not neutral gear rattle; "
                f"rattle probability capped at {UNLOCKED_PROB_CAP:g}"
            )
        elif verdict.detected and features.phase_locking_p > UNLOCKED_P:
            warn.append(
                f"rattle detected, but the impacts are not locked to the firing (Rayleigh p = "
                f"{features.phase_locking_p:.2g}): irregular rattle, or another impulsive source"
            )
        impuls.update({
            "envelope_modulation_firing": features.envelope_modulation,
            "band_to_low_dB": features.band_to_low_dB,
            "upper_band_fraction_dB": features.upper_band_fraction_dB,
            "phase_locking": features.phase_locking,
            "phase_locking_2": features.phase_locking_2,
            "phase_locking_p": features.phase_locking_p,
        })
        if th[-1] > 2 * math.pi * 2:
            ospec = order_spectrum(x_low, fs_low, th, r_low, max_order=max(24.0, 4 * fo))
            strongest = strongest_orders(ospec, max_order=max(16.0, 4 * fo))
            for o in orders_vk or (fo, 2 * fo):
                bw = ({"bandwidth_hz": vk_bandwidth_hz} if vk_bandwidth_hz is not None
                      else {"bandwidth_orders": vk_bandwidth_orders, "rpm": r_low})
                amp = vold_kalman_amplitude(x_low, fs_low, th, o, step=8, segment_s=60.0, **bw)
                vk_tracks[float(o)] = order_levels_vs_rpm(amp, r_low[::8][: amp.size])
        del x_low, th, r_low
    return AnalysisResult(
        file=str(src.path), sample_rate_Hz=fs, duration_s=dur, channel=ch, level_dB=level, level_dBA=level_a,
        track=track, order_spec=ospec, orders=strongest, impulsiveness=impuls, features=features, verdict=verdict,
        spectrogram=spec.result(weighting), order_tracks=vk_tracks, warnings=warn,
        extra={"fs_low_Hz": fs_low, "cylinders": cylinders, "strokes": strokes, "loudness": loud, "levels": levels},
    )


def analyze_array(x: np.ndarray, fs: float, **kw) -> AnalysisResult:
    """:func:`analyze_source` on an in-memory signal [Pa] (one channel), same code path as files.

    Parameters
    ----------
    x : ndarray, shape (n,) or (n_channels, n)
        Signal (time axis last).
    fs : float
        Sample rate [Hz].
    **kw
        Options of :func:`analyze_source`.
    """
    data = np.atleast_2d(np.asarray(x, dtype=float))
    src = SignalSource(path="<array>", kind="npz", fs=float(fs), n_frames=data.shape[1],
                       channel_names=tuple(f"ch{i}" for i in range(data.shape[0])), subtype="float64",
                       full_scale=None, _data=data)
    return analyze_source(src, **kw)
