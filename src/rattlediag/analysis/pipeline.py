"""The whole diagnosis of one signal, streamed in blocks (what `rattlediag analyze` runs).

Two passes over the file keep only reduced data.  The first: the signal decimated to
about 4 kHz (engine orders, speed), running moments, band energies, levels and a display
spectrogram averaged to at most ``max_display_frames`` columns.  The speed is estimated
from it; only then the second pass filters the impact band and its three sub-bands into
envelopes at 4 kHz and 1 kHz, so that the estimator's working memory and those envelopes
are never held at once.  The impact-band envelope (the impact detector's input) is taken from
the band *prewhitened* by the linear-prediction error filter of the record's background
(``analysis.prewhiten_ms`` long, fitted to the first pass's 25th-percentile spectrum of 16 ms
frames; docs/physics.md#rattle-features): a stationary background comes out nearly white, an
impact keeps its onset.  The band moments and the sub-band envelopes stay on the signal itself.
Once the impacts are found, a third pass reads only short windows
at the impacts and at background instants, for the spectral breadth of the impacts
(:mod:`rattlediag.analysis.breadth`: nothing is held but the windows; +2 % of the time of a
2 min 16 kHz analysis).  The crank angle is evaluated chunk by chunk
(:class:`~rattlediag.analysis.rpm.CrankAngleOnSamples`), not held.  A one-hour 48 kHz
file needs some 11 bytes per sample at 4 kHz (benchmarks/bench_analyze.py measures the
peak resident set).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import AudioFormatError, ParameterError
from ..units import P_REF
from . import rpm as rpm_mod
from ._blocks import (Buffer, Decimator, Moments, StreamFilter, StreamFIR, decimation_factor, limit_heap_retention,
                      release_free_memory)
from ._levels_stream import LevelStream
from .io import SignalSource, channel_index
from .orders import OrderSpectrum, order_levels_vs_rpm, order_spectrum, strongest_orders, vold_kalman_amplitudes
from .rattle import (RattleFeatures, RattleInputs, RattleVerdict, classify, classify_speed_free, no_rattle_verdict,
                     rattle_features, speed_free_features)
from .rpm import RpmTrack
from .spectra import Spectrogram, a_weighting_db

__all__ = ["SpeedSource", "EngineLayout", "AnalysisResult", "analyze_source", "analyze_array"]


@dataclass(frozen=True)
class SpeedSource:
    """Where the engine speed comes from (at most one source; none = estimated from the signal).

    Parameters
    ----------
    rpm : float, optional
        A constant speed [rpm] (``--rpm``).
    rpm_channel : int or str, optional
        Channel holding an analogue speed signal (``--rpm-channel``).
    rpm_scale : float, optional
        Speed per unit of that channel [rpm per channel unit] (``--rpm-scale``).
    tacho_channel : int or str, optional
        Channel holding a pulse tacho (``--tacho-channel``).
    pulses_per_rev : float, optional
        Number of tacho pulses per crank revolution (``--pulses-per-rev``).
    rpm_csv : str, optional
        CSV speed track ``t_s,rpm`` (``--rpm-csv``).
    """

    rpm: float | None = None
    rpm_channel: int | str | None = None
    rpm_scale: float | None = None
    tacho_channel: int | str | None = None
    pulses_per_rev: float | None = None
    rpm_csv: str | None = None

    def kind(self) -> str:
        """"given", "channel", "tacho", "csv" or "estimated" (validates that one source is set)."""
        given = [k for k, v in (("rpm", self.rpm), ("rpm_channel", self.rpm_channel),
                                ("tacho_channel", self.tacho_channel), ("rpm_csv", self.rpm_csv)) if v is not None]
        if len(given) > 1:
            raise ParameterError(f"give one speed source, not {' and '.join(given)}")
        if self.rpm is not None and not (math.isfinite(self.rpm) and self.rpm > 0):
            raise ParameterError(f"rpm={self.rpm:g} must be > 0 [rpm]")
        if self.rpm_channel is not None and self.rpm_scale is None:
            raise ParameterError("rpm_channel needs rpm_scale (rpm per unit of the channel)")
        if self.tacho_channel is not None and self.pulses_per_rev is None:
            raise ParameterError("tacho_channel needs pulses_per_rev")
        if self.rpm_scale is not None and self.rpm_channel is None:
            raise ParameterError("rpm_scale applies to rpm_channel only")
        if self.pulses_per_rev is not None and self.tacho_channel is None:
            raise ParameterError("pulses_per_rev applies to tacho_channel only")
        return {"rpm": "given", "rpm_channel": "channel", "tacho_channel": "tacho", "rpm_csv": "csv"}.get(
            given[0] if given else "", "estimated")


@dataclass(frozen=True, eq=False)
class AnalysisResult:
    """Everything `analyze` reports and plots.

    Attributes
    ----------
    file : str
        The analysed file (or "<array>").
    sample_rate_Hz, duration_s : float
        Sample rate [Hz] and length [s] of the signal.
    channel : int
        Index of the analysed channel.
    level_dB, level_dBA : float
        Z- and A-weighted Leq [dB re 20 µPa] (for pressure in Pa).
    track : RpmTrack or None
        The speed used (None when the speed could not be had).
    order_spec : OrderSpectrum or None
        Order spectrum and rpm-order map (None without a usable speed).
    orders : list of dict
        Strongest orders ``{order, level_dB}``.
    impulsiveness : dict
        Kurtosis and crest factor of the signal and of the impact band.
    features : RattleFeatures or None
        Rattle features (None for a silent signal).
    verdict : RattleVerdict
        The rattle decision.
    spectrogram : Spectrogram
        Display spectrogram (averaged frames).
    order_tracks : dict
        order -> (rpm_centres, level_dB) from Vold-Kalman extraction.
    warnings : list of str
        What the user must know about the result (also issued as warnings).
    extra : dict
        Further JSON-ready figures (decimated rate, engine layout and its source, ...).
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
        """The JSON document of ``rattlediag analyze --json``."""
        rpm = dict(self.track.summary()) if self.track is not None else {
            "source": None, "median": None, "min": None, "max": None, "confidence": 0.0}
        rpm["reliable"] = bool(self.extra.get("speed_reliable", False))
        rpm.update(cylinders=self.extra.get("cylinders", 4), strokes=self.extra.get("strokes", 4),
                   engine_source=self.extra.get("engine_source", "default"))
        f = self.features
        v = self.verdict
        # the features the verdict rests on when it came from the speed-free evidence
        fr = (self.extra["speed_free"][0] if self.extra.get("speed_free") is not None
              and not self.extra.get("speed_reliable", False) else None)
        return {
            "file": self.file,
            "sample_rate_Hz": self.sample_rate_Hz,
            "duration_s": self.duration_s,
            "channel": self.channel,
            "level_dB": self.level_dB,
            "level_dBA": self.level_dBA,
            "calibrated": bool(self.extra.get("calibrated", False)),
            "pa_per_unit": self.extra.get("pa_per_unit", 1.0),
            "loudness": self.extra.get("loudness"),
            "levels": ({k: v for k, v in self.extra["levels"].items() if not k.startswith("_")}
                       if self.extra.get("levels") else None),
            "rpm": rpm,
            "orders": self.orders,
            "impulsiveness": self.impulsiveness,
            "rattle": {
                "detected": v.detected,
                "confidence": v.confidence,
                "probability": v.probability,
                "severity": v.severity,
                # impacts attributed to rattle (0 when none is detected; the detector's raw
                # count of impact-like events stays in features)
                "impacts_per_s": (fr.impacts_per_s if fr is not None else f.impacts_per_s) if f and v.detected else 0.0,
                "impacts_per_cycle": ((None if fr is not None else f.impacts_per_cycle) if f and v.detected else 0.0),
                "locked": v.locked,
                "regime": v.regime,
                "reason": v.reason,
                "model_probability": v.model_probability,
                "evidence": ("speed_free" if fr is not None else "speed") if f else None,
                # the band whose impacts the features and the verdict rest on (docs/physics.md#lower-band)
                "impact_band_Hz": self.impulsiveness.get("impact_band_Hz"),
                "lower_band": bool(self.impulsiveness.get("impact_band_Hz")
                                   and self.impulsiveness["impact_band_Hz"] != self.impulsiveness.get("band_Hz")),
                "features": f.to_dict() if f else None,
                "speed_free": ({**self.extra["speed_free"][1].to_dict(),
                                "features": self.extra["speed_free"][0].to_dict()}
                               if self.extra.get("speed_free") is not None else None),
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
        self.acc.fill(0.0)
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


@dataclass(frozen=True)
class EngineLayout:
    """Cylinders and strokes used for the firing order, and where they came from.

    Attributes
    ----------
    cylinders, strokes : int
        Number of cylinders and strokes per cycle (4 or 2).
    source : str
        "given" (the caller's parameters), "config" (an ``[engine]`` table) or "default" (4 and 4).
    """

    cylinders: int = 4
    strokes: int = 4
    source: str = "default"

    def __post_init__(self):
        if self.strokes not in (2, 4):
            raise ParameterError(f"strokes={self.strokes} must be 4 or 2")
        if not 1 <= self.cylinders <= 24:
            raise ParameterError(f"cylinders={self.cylinders} must be in 1..24")

    @property
    def firing_order(self) -> float:
        """Engine order of the firing frequency (N/2 four-stroke, N two-stroke)."""
        return self.cylinders / (self.strokes / 2.0)


@dataclass
class _Plan:
    """What is read and how (validated once, before the streaming pass)."""

    ch: int
    chans: list
    rch: int | None
    tch: int | None
    fs: float
    q: int
    q_sub: int
    band: tuple
    edges: np.ndarray
    pa_per_unit: float
    whiten_order: int
    calibrated: bool
    kind: str
    warnings: list


@dataclass
class _Pass:
    """What the streaming passes keep (reduced data, see the module docstring); ``env``, ``sub_env``,
    ``bmom`` and ``submom`` are filled by the second pass."""

    n: int
    x_low: np.ndarray
    env: np.ndarray
    sub_env: tuple
    rpm_low: np.ndarray | None
    tacho: object
    mom: Moments
    bmom: Moments
    submom: list
    ms_sum: dict
    background: "BackgroundSpectrum"
    spectrogram: Spectrogram | None
    levels: dict | None
    loud_seg: np.ndarray | None
    warnings: list


LONG_RECORD_SAMPLES = 2_000_000
"""Decimated (~4 kHz) samples above which analyze fixes glibc's mmap threshold
(:func:`~rattlediag.analysis._blocks.limit_heap_retention`; about 8 minutes)."""

PASS1_SHARE = 0.6
"""Share of the progress reported by the first pass (the second filters the impact bands)."""


WHITEN_MAX_ORDER = 256
"""Longest prewhitening predictor [samples] (5.3 ms at 48 kHz)."""
WHITEN_LOADING = 1e-2
"""White floor of the prewhitening predictor, relative to the background's mean power inside the impact band: the
whitening there is at most about 20 dB deep, and bands a recording hardly holds (a low sample rate resampled up, an
anti-alias filter) or the fine structure of strong lines are not raised into the envelope.  Measured with
benchmarks/detector_stages.py (seeds 500100-500107, tuning seeds, never the judge's): of 2753 single-sided / 5506
double-sided impacts over real idle recordings, a floor of 1e-3 / 1e-2 / 3e-2 kept 660 / 668 / 686 and 643 / 660 / 677,
and 47 events on the backgrounds alone each (without prewhitening 402, 238 and 143)."""


def whiten_order(fs: float, prewhiten_ms: float) -> int:
    """Predictor length of the impact band's prewhitening filter [samples]: ``prewhiten_ms`` at ``fs``, at most
    :data:`WHITEN_MAX_ORDER` (0: no prewhitening)."""
    return int(min(WHITEN_MAX_ORDER, round(prewhiten_ms * 1e-3 * fs)))


WHITEN_PERCENTILE = 25.0
"""Percentile of the short-frame power spectra taken as the background the prewhitening filter whitens [%]: the
record between the impacts, not the impacts' own housing modes (a predictor fitted to a spectrum the rattle dominates
learns its ring-downs and cancels them).  A rattle train over white noise at 25 dB (tests/test_prewhiten.py): the
25th / 50th / 100th percentile kept 79 / 61 / 40 of 213 impacts (118 without prewhitening); on
benchmarks/detector_stages.py's cases the mean spectrum (a first version) kept about as many as the 25th percentile.
With 8 ms frames the 10th percentile kept 105 against 100 for the 25th (benchmarks/whiten_background.py; not
shipped, see :data:`WHITEN_FRAME_S`)."""


WHITEN_FRAME_S = 0.016
"""Frame length of :class:`BackgroundSpectrum` [s]: shorter than the gaps between a rattle's impacts (a firing period
is 30-40 ms at idle), long enough for the predictor (at least twice its order).  A white background alone gives the
identity filter (tests/test_prewhiten.py); over a rattle in every firing period the 1.3 kHz mode of the test case
rings over the noise for about 18 ms of 37.5, so only about a tenth of the 16 ms frames miss every ring-down.
8 ms frames (benchmarks/whiten_background.py, seeds 500100-500107 and 500200-500207, frame mean removed and zero
padded to twice its length) found 100 against 79 of that train's 213 impacts at 25 dB and more single-sided,
double-sided and chatter impacts over real idle recordings (698 / 660 / 615 against 668 / 660 / 600 on the first
seeds), but fewer ticks (585 against 662 of 3196) and let a strong 50 Hz line leak into the band (120 against 132
of 157, tests/test_prewhiten.py's line case): measured, not shipped (docs/physics.md#rattle-features)."""


class BackgroundSpectrum:
    """The background power spectrum of a signal, block after block: per block the :data:`WHITEN_PERCENTILE`
    percentile of the power spectra of frames of ``n`` samples (hop ``n / 2``; rectangular: a Hann window kept 9 %
    fewer impacts, benchmarks/detector_stages.py), averaged over the blocks weighted by their frames."""

    def __init__(self, n: int):
        self.n = int(n)
        self.sum = np.zeros(self.n // 2 + 1)
        self.frames = 0

    def update(self, x: np.ndarray) -> None:
        n = self.n
        if n < 4 or x.size < n:
            return
        fr = np.lib.stride_tricks.sliding_window_view(x, n)[:: n // 2]
        X = np.fft.rfft(fr, axis=1)
        pw = X.real**2 + X.imag**2
        k = int(round(WHITEN_PERCENTILE / 100.0 * (pw.shape[0] - 1)))
        self.sum += np.partition(pw, k, axis=0)[k] * pw.shape[0]
        self.frames += pw.shape[0]

    def result(self) -> np.ndarray | None:
        return self.sum / self.frames if self.frames else None


def whiten_frame(order: int, fs: float) -> int:
    """Frame length of :class:`BackgroundSpectrum` [samples]: :data:`WHITEN_FRAME_S` at ``fs`` (even), at least
    twice the predictor's ``order`` plus two."""
    return max(2 * int(order) + 2, 2 * int(round(WHITEN_FRAME_S * fs / 2)))


def _prewhitener(bg: np.ndarray | None, n: int, fs: float, band: tuple, order: int) -> np.ndarray:
    """The prediction-error filter of the background power spectrum ``bg`` (frames of ``n`` samples at ``fs``) of
    ``order`` taps, with a white floor :data:`WHITEN_LOADING` times its mean inside ``band`` and without its DC bin
    (see :func:`_whitening_filter`); the identity without a background."""
    from .spectra import prediction_error_filter

    if order < 1 or bg is None:
        return np.ones(1)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    inside = (f >= band[0]) & (f <= band[1])
    if not inside.any() or not np.mean(bg[inside]) > 0:
        return np.ones(1)
    bg = bg.copy()
    bg[0] = bg[1]  # frames of >= 4 samples: at least 3 bins
    bg += WHITEN_LOADING * float(np.mean(bg[inside]))
    return prediction_error_filter(bg, n, order, loading=0.0)


def _whitening_filter(ps: _Pass, plan: _Plan) -> np.ndarray:
    """The prediction-error filter (:func:`~rattlediag.analysis.spectra.prediction_error_filter`) of the signal's
    background (:class:`BackgroundSpectrum` of the first pass), with a white floor :data:`WHITEN_LOADING` times its
    mean inside the impact band and without its DC bin: a DC offset or a strong line below the band
    (engine orders, mains) would otherwise raise the floor over the band and switch its whitening off.  The whole
    spectrum is whitened, so what lies below the band is suppressed before the band filter's skirts can pass it."""
    # None: no frame (prewhitening off, or a record shorter than one frame)
    return _prewhitener(ps.background.result(), ps.background.n, plan.fs, plan.band, plan.whiten_order)


LOW_BAND_HZ = (250.0, 1600.0)
"""The lower impact band [Hz], taken from the ~4 kHz decimated signal (its upper edge at most 0.4 x that rate, under
the decimator's 0.8 x Nyquist): where an impact heard through a shaft/bearing stage without a high-frequency floor
(docs/physics.md#transmission-stage) puts its energy, under the impact band (docs/physics.md#lower-band)."""
LOW_BAND_MIN_IMPACTS = 20
"""Impacts the lower band must find before the record is judged on it (:func:`_choose_band`)."""
LOW_BAND_GAIN = 2.0
"""... and how many times more than the impact band finds (:func:`_choose_band`): the band where the impulses are."""
LOW_BAND_MIN_OCCUPANCY = 0.5
"""... in at least this fraction of the firing periods (:func:`_choose_band`): neutral rattle is impacts in most
firing periods (shared reference §9), while the real idle recordings here hold 1.5-5.5 abrupt events per second in
the lower band (antberg clips, 0.06-0.2 of their firing periods) without any rattle."""
LOW_BAND_MAX_RISE_SPREAD_S = 2.5e-4
"""... and only where the events' waveform repeats (:func:`_choose_band`): the robust spread of their rise times
(:func:`rattlediag.analysis.rattle.rise_time_spread_s`), taken at its one-sided 95 % upper bound (the spread times
``1 + 1.645 x 1.1664 / sqrt(n)``: the standard error of a normal sample's MAD), at most this [s].  In a 1.35 kHz band
the time resolution (~1/B, 0.7 ms: 3.5 deg CA at 800 rpm) cannot time a waveform that is not repeatable: combustion
clatter whose bursts are partly fresh noise, 0.5 deg CA of true jitter, reads 2.4-4.8 deg CA and passes the
commanded-train test.  An impact rings the same path response every time (its timing can be trusted, and the
commanded-train test has judged it); a noise burst does not.  Measured (tests/test_lower_band.py's cases, two seeds):
random-waveform clatter (fresh noise 50-100 % of each burst) at 15 dB over the background 0.33-0.60 ms, at 6 dB
0.18-0.27 (where it fails the occupancy); identical clicks through the stage 0.11-0.19 ms; the default rattle at 0 / 3
dB 0.04-0.08 ms; the second review (session 9) found 0.30-0.67 ms for clatter at 12-18 dB, 0.035-0.122 ms for the
impact model's rattle (drag 0.02-0.04 N m, 700-850 rpm, 0-6 dB).  A first version also took a record with two or
more impacts in a tenth of its periods: over a real idle recording, whose own abrupt events (about 5 per second on
the antberg cars) fall by chance into periods the clatter fills, that reached 0.085-0.127 and let clatter in."""
LOW_BAND_SKIP_OCCUPANCY = 0.4
"""The lower band is not listened to where the impact band already finds impacts in this fraction of the firing
periods or more: twice the most the real idle recordings here give without rattle (0.06-0.2 in the lower band, 0 in
the impact band), so the record's impulses are heard where the impacts' housing modes are.  It saves the lower
band's 0.1 s per 2 minutes at 16 kHz on such records (benchmarks/bench_analyze.py: its rattle holds impacts in 0.46
of the periods in the impact band, 2824 against 1555 in the lower band)."""
LOW_BAND_SPEED_FREE = False
"""Judge the lower band on the speed-free path too (without a reliable speed, :func:`_choose_band_speed_free`).  Off.
Session 10's review found impulse trains that are not rattle read as rattle there: a bearing-like train over the
real rigsofrods idle "rattle p 0.94", impulses at 85-200 Hz with 1 % slip 14 of 56, two interleaved commanded click
trains 21 of 30.  Session 11 added the tests that set those aside, measured with it on: a bearing's grid at a local
defect rate (:func:`_bearing_like`; 0 of 32 + 0 of 24, the real case no rattle, a wandering defect rate 0 of 81) and a
commanded-train test per train (:func:`rattlediag.analysis.rattle.commanded_events`; 0 of 24), the impact model's rattle
found as before (33 of 36).  It stays off because session 11's review found one more: a constant 200 Hz bearing train
amplitude-modulated at its shaft, 6 dB over the background, reads "rattle p 0.94" (its grid scatter 0.093, just over
the 0.09 that the impact model's rattle, at least 0.104, leaves room for; over a real idle car's own events the
0.5-s chunks' rates disagree).  On, the default rattle rendered onto the rigsofrods idle is found 4 of 8 times (off:
1 of 8; benchmarks/onto_roundtrip.py).  docs/physics.md#lower-band-without-a-speed."""
LOW_BAND_OWN_PERIOD_FIRINGS = (1.0, 0.5)
"""Without a reliable speed the lower band's own period must be a firing period of an idling engine, or half of one
(the rate read as the firing rate, or as twice it: :data:`rattlediag.analysis.rattle.NEUTRAL_RATTLE_RPM`), not two
(once per revolution, which the speed-free evidence admits elsewhere): the occupancy is read on it, and on a period
longer than the firing's a real idle car's own abrupt events fill most periods by chance (antberg cars tiled to 2
minutes: 643-690 events, 5.4 per second, periodic at the engine cycle, 6.8 Hz, in 0.58-0.59 of its periods; on the
firing periods of a crank angle 0.18-0.19)."""
LOW_BAND_MIN_IMPACT_EDGE_HZ = 900.0
"""The lower band is judged only when the impact band's lower edge (``analysis.band_low_Hz``) is at least this [Hz]:
an impact band set to reach lower holds the user's own choice of band."""


def _plan(src: SignalSource, channel, pa_per_unit, speed: SpeedSource, acfg) -> _Plan:
    """Validate the inputs and fix channels, decimation and the impact band."""
    kind = speed.kind()
    warn: list[str] = []
    ch = channel_index(src, channel)
    chans = [ch]
    rch = tch = None
    if kind == "channel":
        rch = channel_index(src, speed.rpm_channel, flag="rpm_channel")
        chans.append(rch)
    if kind == "tacho":
        tch = channel_index(src, speed.tacho_channel, flag="tacho_channel")
        chans.append(tch)
    if pa_per_unit is None:
        cal = src.calibration.get(ch)
        factor = float(cal["factor"]) if cal else 1.0
        calibrated = src.carries_calibration(ch)
        if not calibrated:
            warn.append("levels are relative (uncalibrated): the file carries no calibration and no pa_per_unit was "
                        "given, so dB values assume 1 file unit = 1 Pa")
    else:
        if not (math.isfinite(pa_per_unit) and pa_per_unit > 0):
            raise ParameterError(f"pa_per_unit={pa_per_unit} must be > 0")
        factor, calibrated = float(pa_per_unit), True
    fs = src.fs
    q = decimation_factor(fs)
    lo_hz = acfg.band_low_Hz
    hi_hz = acfg.band_high_Hz
    if hi_hz > 0.45 * fs:
        hi_hz = 0.45 * fs
        warn.append(f"impact band upper edge {hi_hz:.0f} Hz (analysis.band_high_Hz={acfg.band_high_Hz:g} is above "
                    f"0.45 x the sample rate {fs:g} Hz)")
    if lo_hz > 0.2 * fs:
        lo_hz = 0.2 * fs
        warn.append(f"impact band lower edge {lo_hz:.0f} Hz (analysis.band_low_Hz={acfg.band_low_Hz:g} is above "
                    f"0.2 x the sample rate {fs:g} Hz)")
    if hi_hz <= lo_hz * 1.2:
        raise ParameterError(
            f"analysis.band_low_Hz={acfg.band_low_Hz:g} Hz: the impact band needs fs > {2.5 * acfg.band_low_Hz:g} Hz "
            f"(file has {fs:g} Hz)")
    return _Plan(ch=ch, chans=chans, rch=rch, tch=tch, fs=fs, q=q, q_sub=4 * q, band=(lo_hz, hi_hz),
                 edges=np.geomspace(lo_hz, hi_hz, 4), pa_per_unit=factor, calibrated=calibrated, kind=kind,
                 whiten_order=whiten_order(fs, acfg.prewhiten_ms), warnings=warn)


def _flat_top(a: np.ndarray, peak: float) -> int:
    """Samples of ``a`` at ``peak`` (within 1e-9), counted only where the peak is held over two consecutive
    samples somewhere in ``a``: a clipped waveform's flat top.

    A file without a known full scale (float WAV, CSV, NPZ) is called clipped from its maximum being held;
    isolated equal peaks (a strictly periodic synthetic signal repeats its peak exactly) are not clipping.
    """
    at = a >= peak * (1 - 1e-9)
    if at.size < 2:
        return 0
    return int(np.count_nonzero(at)) if bool(np.any(at[1:] & at[:-1])) else 0


def _stream(src: SignalSource, plan: _Plan, acfg, *, weighting: str, loudness: bool, block_frames: int,
            max_display_frames: int, progress) -> _Pass:
    """First pass over the file in blocks: moments, band energies, levels, spectrogram, decimated tracks.

    The impact-band envelopes come from the second pass (:func:`_stream_bands`)."""
    fs, q = plan.fs, plan.q
    lo_hz, hi_hz = plan.band
    dec = Decimator(fs, q)
    rdec = Decimator(fs, q) if plan.rch is not None else None
    tacho = rpm_mod.TachoEdges(fs) if plan.tch is not None else None
    mom = Moments()
    ms_sum = {"A": 0.0, "low": 0.0, "band": 0.0, "high": 0.0}
    background = BackgroundSpectrum(whiten_frame(plan.whiten_order, plan.fs))  # the prewhitening filter of the second pass
    centre = math.sqrt(lo_hz * hi_hz)
    n_spec = acfg.n_fft
    warn: list[str] = []
    if n_spec > (1 << 15):
        warn.append(f"display spectrogram uses 32768-point frames (analysis.n_fft={acfg.n_fft} is longer than the "
                    "display needs)")
        n_spec = 1 << 15
    spec = _SpecAccumulator(fs, n_spec, min(acfg.hop, n_spec), src.n_frames, max_display_frames)
    lvl = LevelStream(fs)
    n_low = src.n_frames // q + 2
    low_parts = Buffer(n_low)
    rpm_parts = Buffer(n_low if plan.rch is not None else 0)
    n_loud = int(acfg.loudness_span_s * fs) if loudness else 0
    loud_parts: list[np.ndarray] = []
    bins: dict = {}
    clip_count = 0
    max_raw = 0.0
    at_max = 0
    n_done = 0
    for blk in src.blocks(plan.chans, block_frames=block_frames):
        raw = blk[0]
        if not np.all(np.isfinite(blk)):
            row, col = np.argwhere(~np.isfinite(blk))[0]
            raise AudioFormatError(
                f"{Path(src.path).name}: channel {plan.chans[row]} has a non-finite sample (NaN/Inf) at "
                f"t = {(n_done + col) / fs:.6g} s (sample {n_done + col})")
        a = np.abs(raw)
        if src.full_scale is not None:
            clip_count += int(np.count_nonzero(a >= 0.9999 * src.full_scale))
        bmax = float(a.max())
        if bmax > max_raw * (1 + 1e-12):
            max_raw, at_max = bmax, _flat_top(a, bmax)
        elif bmax >= max_raw * (1 - 1e-9):
            at_max += _flat_top(a, max_raw)
        x = raw * plan.pa_per_unit
        mom.update(x)
        if plan.whiten_order > 0:
            background.update(x)
        X = np.fft.rfft(x)
        pw = X.real**2 + X.imag**2
        if x.size not in bins:  # the bin factors of this block length (all blocks but the last share one)
            f = np.fft.rfftfreq(x.size, 1 / fs)
            fac = np.full(f.size, 2.0)
            fac[0] = 1.0
            if x.size % 2 == 0:
                fac[-1] = 1.0
            with np.errstate(divide="ignore"):
                wa = 10 ** (a_weighting_db(f) / 10)
            bins[x.size] = (fac, wa, (f >= 20) & (f < 500), (f >= lo_hz) & (f < hi_hz), (f >= centre) & (f < hi_hz))
        fac, wa, m_low, m_band, m_high = bins[x.size]
        pw = pw * fac / float(x.size)  # energy per bin [Pa^2 * samples]
        ms_sum["A"] += float(np.sum(pw * wa))
        ms_sum["low"] += float(np.sum(pw[m_low]))
        ms_sum["band"] += float(np.sum(pw[m_band]))
        ms_sum["high"] += float(np.sum(pw[m_high]))
        low_parts.append(dec(x))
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
            progress(PASS1_SHARE * min(1.0, n_done / max(src.n_frames, 1)))
    if n_done == 0:
        raise AudioFormatError(f"{Path(src.path).name} holds no samples")
    if src.kind == "audio" and n_done < src.n_frames:
        warn.append(f"file is truncated: header announces {src.n_frames} samples, {n_done} could be read")
    if clip_count == 0 and src.full_scale is None and at_max >= 3 and at_max / n_done > 1e-4 and max_raw > 0:
        clip_count = at_max
    if clip_count and clip_count / n_done > 1e-5:
        warn.append(f"clipping: {100 * clip_count / n_done:.3g}% of the samples are at full scale")
    silent = mom.peak == 0.0
    return _Pass(n=n_done, x_low=low_parts.array(), env=np.zeros(0, np.float32), sub_env=(),
                 rpm_low=rpm_parts.array() if rdec is not None else None, tacho=tacho, mom=mom, bmom=Moments(),
                 submom=[Moments() for _ in range(3)], ms_sum=ms_sum, background=background, spectrogram=spec.result(weighting),
                 levels=lvl.result() if not silent else None,
                 loud_seg=np.concatenate(loud_parts) if loud_parts else None, warnings=warn)


def _stream_bands(src: SignalSource, plan: _Plan, ps: _Pass, *, block_frames: int, progress) -> None:
    """Second pass: the impact band and its three sub-bands, their moments and envelopes (into ``ps``).

    The same blocks, scaled as in the first pass; run after the speed estimate, so that the
    envelopes (9 bytes per 4 kHz sample) are not held beside the estimator's working memory.
    """
    from scipy.signal import butter

    fs, q, q_sub = plan.fs, plan.q, plan.q_sub
    fs_low = fs / q
    lo_hz, hi_hz = plan.band
    bandf = StreamFilter(butter(4, [lo_hz, hi_hz], btype="band", fs=fs, output="sos"))
    # the envelope is taken from the band prewhitened (module docstring), the band moments from the band itself
    whitef = StreamFIR(_whitening_filter(ps, plan))
    envf = StreamFilter(butter(2, min(400.0, 0.4 * fs_low), fs=fs, output="sos"))
    env_phase = 0
    bmom = Moments()
    # three log-equal sub-bands of the impact band: tooth impacts are impulsive in all of them
    edges = plan.edges
    subf = [StreamFilter(butter(3, [edges[i], edges[i + 1]], btype="band", fs=fs, output="sos")) for i in range(3)]
    submom = [Moments() for _ in range(3)]
    subenvf = [StreamFilter(butter(2, min(200.0, 0.4 * fs_low / 4), fs=fs, output="sos")) for _ in range(3)]
    sub_phase = 0
    sub_parts = [Buffer(ps.n // q_sub + 2) for _ in range(3)]
    env_parts = Buffer(ps.n // q + 2)
    n_done = 0
    for blk in src.blocks([plan.ch], block_frames=block_frames):
        x = blk[0][: max(ps.n - n_done, 0)] * plan.pa_per_unit
        if x.size == 0:
            break
        b = bandf(x)
        bmom.update(b)
        for k, (sf_, sm) in enumerate(zip(subf, submom)):
            bk = sf_(x)
            sm.update(bk)
            ek = subenvf[k](bk * bk)
            sub_parts[k].append(np.sqrt(np.maximum(ek[sub_phase::q_sub], 0.0)))
        sub_phase = (sub_phase - x.size) % q_sub
        bw = whitef(b)
        e2 = envf(bw * bw)
        env_parts.append(np.sqrt(np.maximum(e2[env_phase::q], 0.0)))
        env_phase = (env_phase - x.size) % q
        n_done += x.size
        if progress is not None:
            progress(PASS1_SHARE + (1.0 - PASS1_SHARE) * min(1.0, n_done / max(ps.n, 1)))
    ps.env = env_parts.array()
    ps.sub_env = tuple(sp.array() for sp in sub_parts)
    ps.bmom, ps.submom = bmom, submom


LOW_BAND_BLOCK = 1 << 18
"""Decimated samples filtered at once for the lower band (bounded temporaries on long records)."""


def _low_band_inputs(ps: _Pass, plan: _Plan, acfg, spectra=None) -> RattleInputs | None:
    """:class:`RattleInputs` of the lower impact band :data:`LOW_BAND_HZ`, filtered from the decimated signal of the
    first pass as :func:`_stream_bands` filters the impact band (prewhitened envelope at the decimated rate, three
    log-equal sub-bands and their envelopes at a quarter of it; the band's moments, the sub-bands' mean squares, not
    their kurtoses); None when the impact band reaches down itself (``analysis.band_low_Hz`` under
    :data:`LOW_BAND_MIN_IMPACT_EDGE_HZ`) or the decimated rate leaves no room for it."""
    from scipy.signal import butter

    fs_low = plan.fs / plan.q
    lo, hi = LOW_BAND_HZ[0], min(LOW_BAND_HZ[1], 0.4 * fs_low)
    if plan.band[0] < LOW_BAND_MIN_IMPACT_EDGE_HZ or hi < 2.5 * lo or ps.x_low.size < 64:
        return None
    x = ps.x_low
    order = whiten_order(fs_low, acfg.prewhiten_ms)
    bg = BackgroundSpectrum(whiten_frame(order, fs_low))
    if order > 0:
        for a in range(0, x.size, LOW_BAND_BLOCK):
            bg.update(np.asarray(x[a:a + LOW_BAND_BLOCK], dtype=float))
    whitef = StreamFIR(_prewhitener(bg.result(), bg.n, fs_low, (lo, hi), order))
    bandf = StreamFilter(butter(4, [lo, hi], btype="band", fs=fs_low, output="sos"))
    envf = StreamFilter(butter(2, min(400.0, 0.4 * fs_low / 2), fs=fs_low, output="sos"))
    edges = np.geomspace(lo, hi, 4)
    subf = [StreamFilter(butter(3, [edges[i], edges[i + 1]], btype="band", fs=fs_low, output="sos"))
            for i in range(3)]
    q_sub = plan.q_sub // plan.q
    subenvf = [StreamFilter(butter(2, min(200.0, 0.4 * fs_low / q_sub), fs=fs_low, output="sos")) for _ in range(3)]
    bmom = Moments()  # the band's kurtosis is a classifier input; of the sub-bands only their mean squares are kept
    sub_e = np.zeros(3)
    env_parts = Buffer(x.size + 2)
    sub_parts = [Buffer(x.size // q_sub + 2) for _ in range(3)]
    sub_phase = 0
    for a in range(0, x.size, LOW_BAND_BLOCK):
        xb = np.asarray(x[a:a + LOW_BAND_BLOCK], dtype=float)
        b = bandf(xb)
        bmom.update(b)
        for k in range(3):
            bk = subf[k](xb)
            sub_e[k] += float(np.dot(bk, bk))
            ek = subenvf[k](bk * bk)
            sub_parts[k].append(np.sqrt(np.maximum(ek[sub_phase::q_sub], 0.0)))
        sub_phase = (sub_phase - xb.size) % q_sub
        bw = whitef(b)
        env_parts.append(np.sqrt(np.maximum(envf(bw * bw), 0.0)))
    sub_ms = sub_e / max(x.size, 1)
    # the upper half of the band (above its geometric centre, the middle of the second sub-band) from the sub-bands;
    # the sub-bands' kurtoses are not computed (nan: not known)
    return RattleInputs(env=env_parts.array(), fs_env=fs_low, band_kurtosis=bmom.kurtosis, band_crest=bmom.crest_factor,
                        band_ms=bmom.mean_square, low_ms=ps.ms_sum["low"] / ps.n,
                        high_ms=float(sub_ms[2] + 0.5 * sub_ms[1]), band_hz=(lo, hi),
                        subband_kurtosis=(math.nan,) * 3, subband_ms=tuple(float(v) for v in sub_ms),
                        subband_env=tuple(sp.array() for sp in sub_parts), fs_subband=fs_low / q_sub, spectra=spectra)


def _levels(ps: _Pass, plan: _Plan) -> tuple[float, float, dict]:
    """Z and A Leq [dB re 20 µPa] and the impulsiveness figures."""
    silent = ps.mom.peak == 0.0
    ms_z = ps.mom.mean_square
    with np.errstate(divide="ignore"):
        level = float(10 * np.log10(ms_z / P_REF**2)) if ms_z > 0 else float("-inf")
        level_a = float(10 * np.log10(ps.ms_sum["A"] / ps.n / P_REF**2)) if ps.ms_sum["A"] > 0 else float("-inf")
    impuls = {
        "kurtosis": ps.mom.kurtosis if not silent else None,
        "crest_factor": ps.mom.crest_factor if not silent else None,
        "band_kurtosis": ps.bmom.kurtosis if not silent else None,
        "band_crest_factor": ps.bmom.crest_factor if not silent else None,
        "band_Hz": list(plan.band),
        "subband_kurtosis": [sm.kurtosis if not silent else None for sm in ps.submom],
    }
    return level, level_a, impuls


def _speed_track(ps: _Pass, plan: _Plan, speed: SpeedSource, layout: EngineLayout, acfg,
                 rpm_range: tuple[float, float] | None) -> tuple[RpmTrack | None, bool, list]:
    """The speed track from the chosen source, whether it can be relied on, and warnings."""
    warn: list[str] = []
    fs_low = plan.fs / plan.q
    dur = ps.n / plan.fs
    kind = plan.kind
    if kind == "given":
        return rpm_mod.rpm_constant(float(speed.rpm), dur), True, warn
    if kind == "channel":
        return rpm_mod.rpm_from_channel(ps.rpm_low, fs_low, float(speed.rpm_scale), channel=plan.rch), True, warn
    if kind == "tacho":
        return ps.tacho.track(float(speed.pulses_per_rev), channel=plan.tch), True, warn
    if kind == "csv":
        return rpm_mod.rpm_from_csv(speed.rpm_csv), True, warn
    if ps.mom.peak == 0.0:
        return None, False, warn
    if rpm_range is not None:
        track = rpm_mod.estimate_rpm(ps.x_low, fs_low, cylinders=layout.cylinders, strokes=layout.strokes,
                                     rpm_range=rpm_range)
    else:
        track = rpm_mod.estimate_rpm(ps.x_low, fs_low, cylinders=layout.cylinders, strokes=layout.strokes,
                                     min_rpm=acfg.min_rpm, max_rpm=acfg.max_rpm)
    summ = track.summary()
    reliable = bool(summ["reliable"])
    if not reliable:
        warn.append(f"speed estimate is not reliable (median confidence {summ['confidence']:.2f}): orders, "
                    "crank-angle phases and the firing lock of impacts are not judged on it")
    return track, reliable, warn


def _band_spectra(src: SignalSource, plan: _Plan, n: int, block_frames: int):
    """``spectra(t_impacts_s, t_background_s)`` for :class:`RattleInputs`: one more pass over the signal
    (:func:`rattlediag.analysis.breadth.power_spectra_at`), returning ``(f_hz, p_impacts, p_background)``."""
    from .breadth import WINDOW_S, power_spectra_at, window_starts

    n_win = int(round(WINDOW_S * plan.fs))
    last: dict = {}  # the speed-free features ask again for the same windows when their impacts are the same

    def spectra(t_imp, t_bg):
        starts = [window_starts(t_imp, plan.fs, n), window_starts(t_bg, plan.fs, n)]
        if last and all(np.array_equal(a, b) for a, b in zip(starts, last["starts"])):
            return last["out"]
        blocks = (b[0] * plan.pa_per_unit for b in src.blocks([plan.ch], block_frames=block_frames))
        p_imp, p_bg = power_spectra_at(blocks, plan.fs, starts, n_win)
        last.update(starts=starts, out=(np.fft.rfftfreq(n_win, 1.0 / plan.fs), p_imp, p_bg))
        return last["out"]

    return spectra


def _rattle_stage(ps: _Pass, plan: _Plan, track: RpmTrack, reliable: bool, layout: EngineLayout,
                  speed_free: bool | None = None, spectra=None, acfg=None):
    """Rattle features and the verdict; warnings about what the verdict could not use.

    With a reliable speed the verdict rests on the crank angle (:func:`rattlediag.analysis.rattle.classify`);
    without one, on the impulse train's own periodicity (:func:`rattlediag.analysis.rattle.speed_free_features`,
    :func:`rattlediag.analysis.rattle.classify_speed_free`), whose features are also computed when
    ``speed_free`` is true (classifier training).  Either is judged on the lower band
    :data:`LOW_BAND_HZ` where the record's impulses are there (:func:`_choose_band` on the crank angle,
    :func:`_choose_band_speed_free` on the impulses' own period, when :data:`LOW_BAND_SPEED_FREE`).
    """
    fs_low = plan.fs / plan.q
    # the crank angle evaluated chunk by chunk (equal to crank_angle_uniform's array, not held: 115 MB
    # of float64 for one hour at 4 kHz)
    th = rpm_mod.CrankAngleOnSamples(track, ps.x_low.size, fs_low)
    r_low = rpm_mod.RpmOnSamples(track, ps.x_low.size, fs_low)
    m = min(ps.env.size, th.size)
    inp = RattleInputs(env=ps.env[:m], fs_env=fs_low, band_kurtosis=ps.bmom.kurtosis, band_crest=ps.bmom.crest_factor,
                       band_ms=ps.ms_sum["band"] / ps.n, low_ms=ps.ms_sum["low"] / ps.n,
                       high_ms=ps.ms_sum["high"] / ps.n, band_hz=plan.band,
                       subband_kurtosis=tuple(sm.kurtosis for sm in ps.submom),
                       subband_ms=tuple(sm.mean_square for sm in ps.submom),
                       subband_env=ps.sub_env, fs_subband=plan.fs / plan.q_sub, spectra=spectra)
    # a speed estimated from the sound may be biased by a few tenths of a per cent: the lock is searched over small
    # speed scales (rattle.speed_scale); a tacho, an rpm channel or a given rpm is the crank's own: no search
    estimated = track.source == "estimated"
    scale = None if estimated else 0.0
    features = rattle_features(inp, th[:m], r_low[0:m:64], cylinders=layout.cylinders, strokes=layout.strokes,
                               scale_search=scale)
    free = None
    if not reliable or speed_free:
        free = speed_free_features(inp, cylinders=layout.cylinders, strokes=layout.strokes)
    band_used = plan.band
    # the lower band is listened to where the impact band does not already hear impacts in many firing periods (of
    # the crank angle with a reliable speed; of the impulses' own period for the speed-free evidence)
    with_speed = reliable and features.firing_occupancy < LOW_BAND_SKIP_OCCUPANCY
    without = LOW_BAND_SPEED_FREE and free is not None and free[0].firing_occupancy < LOW_BAND_SKIP_OCCUPANCY
    if acfg is not None and (with_speed or without):
        # the impact band's envelopes have served: freed before the lower band's are made (one hour at 48 kHz: 101 MB)
        del inp
        ps.env, ps.sub_env = np.zeros(0, np.float32), ()
        release_free_memory()
        low = _low_band_inputs(ps, plan, acfg, spectra)
        if low is not None:
            ml = min(low.env.size, th.size)
            low = dataclasses.replace(low, env=low.env[:ml])
            f_low = _choose_band(features, low, th[:ml], r_low[0:ml:64], layout, scale) if with_speed else None
            if f_low is not None:
                features, band_used = f_low, low.band_hz
            if without:
                free_low = _choose_band_speed_free(free, low, layout)
                if free_low is not None:
                    free = free_low[:2]
                    if not reliable:  # the features beside the verdict: of its band and impacts, on their own
                        # period (not on the unreliable speed's crank angle, which nothing here may use as known)
                        features, band_used = free_low[0], low.band_hz
            del low
    est = float(np.median(track.rpm)) if estimated and track.rpm.size else None
    if reliable:
        verdict = classify(features, speed_reliable=True, estimated_rpm=est)
    else:
        verdict = classify_speed_free(*free)
    return features, verdict, list(verdict.notes), th, r_low, free, band_used


def _low_band_enough(n: int, n_impact_band: int) -> bool:
    """At least :data:`LOW_BAND_MIN_IMPACTS` impacts in the lower band, :data:`LOW_BAND_GAIN` times the impact band's
    ``n_impact_band``."""
    return n >= LOW_BAND_MIN_IMPACTS and n >= LOW_BAND_GAIN * n_impact_band


def _low_band_shaped(low: RattleInputs, pk: np.ndarray) -> bool:
    """The lower band's events at ``pk`` have an impulse's repeatable shape: the robust spread of their rise times
    (:func:`rattlediag.analysis.rattle.rise_time_spread_s`) at its one-sided 95 % upper bound at most
    :data:`LOW_BAND_MAX_RISE_SPREAD_S` (False for fewer than 5 events, whose spread is not measured)."""
    from .rattle import rise_time_spread_s

    spread = rise_time_spread_s(low.env, pk, low.fs_env) * (1.0 + 1.645 * 1.1664 / math.sqrt(max(pk.size, 1)))
    return bool(spread <= LOW_BAND_MAX_RISE_SPREAD_S)


def _choose_band(features: RattleFeatures, low: RattleInputs, th, rpm_env, layout: EngineLayout,
                 scale_search: float | None = None):
    """The features of the lower band ``low`` when the record's impulses are there, else None: it finds at least
    :data:`LOW_BAND_MIN_IMPACTS` impacts (:func:`rattlediag.analysis.rattle.impacts` with ``lower_band``: all of
    them judged by the commanded-train test), :data:`LOW_BAND_GAIN` times as many as the impact band, in
    :data:`LOW_BAND_MIN_OCCUPANCY` of the firing periods, with a repeatable waveform
    (:data:`LOW_BAND_MAX_RISE_SPREAD_S`).  ``scale_search`` as :func:`rattlediag.analysis.rattle.rattle_features`'
    (0: the speed is the crank's own)."""
    from .rattle import firing_period_occupancy, impacts

    fo = layout.cylinders / (layout.strokes / 2.0)
    f_fire = fo * float(np.median(rpm_env)) / 60.0 if np.size(rpm_env) else 1.0
    pk = impacts(low, f_fire, th, cylinders=layout.cylinders, strokes=layout.strokes, lower_band=True)
    if not _low_band_enough(pk.size, features.n_impacts):
        return None
    if firing_period_occupancy(th, pk, fo)[2] < LOW_BAND_MIN_OCCUPANCY:
        return None
    if not _low_band_shaped(low, pk):
        return None
    return rattle_features(low, th, rpm_env, cylinders=layout.cylinders, strokes=layout.strokes, lower_band=True,
                           impacts_at=pk, scale_search=scale_search)


def _choose_band_speed_free(free, low: RattleInputs, layout: EngineLayout):
    """The speed-free features and evidence of the lower band ``low``, and its impacts, when the record's impulses
    are there, else None: as :func:`_choose_band` without a crank angle.  The impulses' own period
    (:func:`rattlediag.analysis.rattle.speed_free_features` with ``lower_band``) takes its place: it must be a
    significant periodicity (``periodic``) whose period is an idling engine's firing period or half of one
    (:data:`LOW_BAND_OWN_PERIOD_FIRINGS`), the
    events that repeat on it as one commanded train are set aside, and the rest must number
    :data:`LOW_BAND_MIN_IMPACTS`, :data:`LOW_BAND_GAIN` times the impact band's (``free``, its speed-free
    features), in :data:`LOW_BAND_MIN_OCCUPANCY` of the own periods, with a repeatable waveform
    (:data:`LOW_BAND_MAX_RISE_SPREAD_S`: the shape needs no speed)."""
    from . import rattle as R
    from .rattle import lower_band_events

    # the gates that need no period first, on all the events the test would judge (the period's search is the cost:
    # 0.6 s for 2 minutes of 1750 events); then on the impacts that the own period's commanded-train test keeps
    fo = layout.cylinders / (layout.strokes / 2.0)
    ev0 = lower_band_events(low, fo * 800.0 / 60.0)
    if not (_low_band_enough(ev0.size, free[0].n_impacts) and _low_band_shaped(low, ev0)):
        return None
    f_low, ev, pk = speed_free_features(low, cylinders=layout.cylinders, strokes=layout.strokes, lower_band=True,
                                        with_impacts=True, events_at=ev0)
    lo, hi = R.NEUTRAL_RATTLE_RPM
    if not (ev.periodic and any(lo <= k * ev.firing_rpm <= hi for k in LOW_BAND_OWN_PERIOD_FIRINGS)):
        return None
    if _bearing_like(low, ev0, ev):
        return None
    if (not _low_band_enough(f_low.n_impacts, free[0].n_impacts) or f_low.firing_occupancy < LOW_BAND_MIN_OCCUPANCY
            or not _low_band_shaped(low, pk)):
        return None
    return f_low, ev, pk


def _bearing_like(low: RattleInputs, ev0: np.ndarray, ev) -> bool:
    """Whether the lower band's events ``ev0`` are a fast train on a grid (:func:`rattlediag.analysis.rattle.
    fast_grid_train`), as a rolling-element bearing's defect impacts are: at a local rate faster than 1.5 times the
    own rate (``ev.rate_Hz``: a defect rate whose impulses are grouped at a shaft's), or at the own rate itself where
    it is an idling engine's only as twice the firing rate (a defect rate read as a double-sided rattle, the 0.5 of
    :data:`LOW_BAND_OWN_PERIOD_FIRINGS`).  A rattle's impacts are clustered at crank phases with their flights'
    scatter, one firing period to the next, on no faster grid (docs/physics.md#lower-band-without-a-speed)."""
    from .rattle import NEUTRAL_RATTLE_RPM, OWN_PERIOD_RANGE_HZ, _peak_positions, fast_grid_train

    f = ev.rate_Hz
    if not f > 0:
        return False
    t = _peak_positions(np.asarray(low.env), np.asarray(ev0, dtype=int)) / low.fs_env
    f_hi = min(OWN_PERIOD_RANGE_HZ[1], 0.45 * low.fs_env)
    if 1.5 * f < f_hi and fast_grid_train(t, 1.5 * f, f_hi, f):
        return True
    return bool(ev.firing_rpm > NEUTRAL_RATTLE_RPM[1] and fast_grid_train(t, 0.95 * f, 1.05 * f, f, own_rate=True))


def _order_stage(ps: _Pass, plan: _Plan, track: RpmTrack, th, r_low, layout: EngineLayout, *, orders_vk,
                 vk_bandwidth_orders, vk_bandwidth_hz):
    """Order spectrum (and rpm-order map), strongest orders, Vold-Kalman order levels against speed."""
    fs_low = plan.fs / plan.q
    fo = layout.firing_order
    if th[-1] <= 2 * math.pi * 2:
        return None, [], {}
    ospec = order_spectrum(ps.x_low, fs_low, th, r_low, max_order=max(24.0, 4 * fo))
    strongest = strongest_orders(ospec, max_order=max(16.0, 4 * fo))
    vk: dict = {}
    bw = ({"bandwidth_hz": vk_bandwidth_hz} if vk_bandwidth_hz is not None
          else {"bandwidth_orders": vk_bandwidth_orders, "rpm": r_low})
    ords = tuple(orders_vk or (fo, 2 * fo))
    amps = vold_kalman_amplitudes(ps.x_low, fs_low, th, ords, step=8, segment_s=60.0, **bw)
    r8 = r_low[::8]
    for o, amp in zip(ords, amps):
        vk[float(o)] = order_levels_vs_rpm(amp, r8[: amp.size])
    return ospec, strongest, vk


def analyze_source(
    src: SignalSource,
    *,
    channel: int | str = 0,
    pa_per_unit: float | None = None,
    speed: SpeedSource | None = None,
    cylinders: int | None = None,
    strokes: int | None = None,
    layout: EngineLayout | None = None,
    rpm_range: tuple[float, float] | None = None,
    acfg=None,
    weighting: str = "Z",
    orders_vk: tuple[float, ...] | None = None,
    vk_bandwidth_orders: float | None = None,
    vk_bandwidth_hz: float | None = None,
    loudness: bool = False,
    with_orders: bool = True,
    speed_free: bool | None = None,
    block_frames: int = 1 << 17,
    max_display_frames: int = 1200,
    progress=None,
) -> AnalysisResult:
    """Analyse one channel of a signal file (see module docstring).

    The stages: validate (:func:`_plan`), one streaming pass (:func:`_stream`), levels, speed
    (:func:`_speed_track`), rattle (:func:`_rattle_stage`), orders (:func:`_order_stage`).

    Parameters
    ----------
    src : SignalSource
        Opened signal (:func:`rattlediag.analysis.io.open_signal`).
    channel : int or str
        Channel to analyse.
    pa_per_unit : float, optional
        Calibration [Pa per file unit]; default: the file's own calibration chunk, else 1.0
        (then the result says ``calibrated`` False: levels are relative).
    speed : SpeedSource, optional
        Speed source; default: estimated from the signal.
    cylinders, strokes : int, optional
        Engine layout; default 4 and 4 (or ``layout``).
    layout : EngineLayout, optional
        Layout with its source (what the CLI passes: flags, a config's ``[engine]``, or default).
    rpm_range : (float, float), optional
        Speed range searched by the estimator [rpm]; default ``acfg.min_rpm..acfg.max_rpm``.
    acfg : AnalysisConfig, optional
        Analysis settings (FFT sizes, impact band, rpm search range).
    weighting : {"Z", "A"}
        Weighting of the display spectrogram.
    orders_vk : tuple of float, optional
        Orders [order] extracted with the Vold-Kalman filter for the order-vs-rpm levels
        (default: the firing order and its double).
    vk_bandwidth_orders : float, optional
        Vold-Kalman bandwidth [orders] (default ``acfg.vk_bandwidth_orders``).
    vk_bandwidth_hz : float, optional
        Constant Vold-Kalman bandwidth [Hz] instead of ``vk_bandwidth_orders``.
    loudness : bool
        Also compute the ISO 532-1 stationary loudness [sone] of the first
        ``acfg.loudness_span_s`` seconds (:func:`rattlediag.levels.loudness_zwst`; slow).
    with_orders : bool
        Compute the order spectrum and Vold-Kalman order levels (False: levels, speed and rattle
        only, as the classifier training needs).
    speed_free : bool, optional
        Also compute the speed-free rattle features when the speed is reliable (the classifier
        training needs both); without a reliable speed they are always computed and decide.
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
    from ..config import AnalysisConfig

    acfg = acfg or AnalysisConfig()
    if weighting not in ("Z", "A"):
        raise ParameterError(f"weighting={weighting!r} must be 'Z' or 'A'")
    if layout is None:
        given = cylinders is not None or strokes is not None
        layout = EngineLayout(cylinders if cylinders is not None else 4, strokes if strokes is not None else 4,
                              "given" if given else "default")
    if rpm_range is not None:
        lo, hi = (float(v) for v in rpm_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ParameterError(f"rpm_range={lo:g}:{hi:g} must be two speeds 0 < low < high [rpm]")
        rpm_range = (lo, hi)
    vk_bandwidth_orders = acfg.vk_bandwidth_orders if vk_bandwidth_orders is None else vk_bandwidth_orders
    plan = _plan(src, channel, pa_per_unit, speed or SpeedSource(), acfg)
    if src.n_frames // plan.q > LONG_RECORD_SAMPLES:
        limit_heap_retention()
    ps = _stream(src, plan, acfg, weighting=weighting, loudness=loudness, block_frames=block_frames,
                 max_display_frames=max_display_frames, progress=progress)
    warn = plan.warnings + ps.warnings
    silent = ps.mom.peak == 0.0
    if silent:
        warn.append("signal is all zero (silence): no speed, orders or rattle")
    loud = None
    if loudness and not silent and ps.loud_seg is not None:
        from ..levels import loudness_zwst

        loud = {"loudness_sone": loudness_zwst(ps.loud_seg, plan.fs)[0], "span_s": ps.loud_seg.size / plan.fs,
                "method": "ISO 532-1 stationary"}
    track, reliable, w = _speed_track(ps, plan, speed or SpeedSource(), layout, acfg, rpm_range)
    warn += w
    release_free_memory()  # what the estimator freed, before the envelopes are allocated
    _stream_bands(src, plan, ps, block_frames=block_frames, progress=progress)
    release_free_memory()
    level, level_a, impuls = _levels(ps, plan)
    features = None
    verdict = no_rattle_verdict(speed_reliable=reliable)
    free = None
    ospec, strongest, vk_tracks = None, [], {}
    if track is not None and not silent:
        features, verdict, w, th, r_low, free, band_used = _rattle_stage(
            ps, plan, track, reliable, layout, speed_free, _band_spectra(src, plan, ps.n, block_frames), acfg)
        impuls["impact_band_Hz"] = list(band_used)
        warn += w
        impuls.update({
            "envelope_modulation_firing": features.envelope_modulation,
            "band_to_low_dB": features.band_to_low_dB,
            "upper_band_fraction_dB": features.upper_band_fraction_dB,
            "phase_locking": features.phase_locking,
            "phase_locking_2": features.phase_locking_2,
            "phase_locking_p": features.phase_locking_p,
            "envelope_line_Hz": features.envelope_line_Hz,
            "envelope_line_prominence_dB": features.envelope_line_prominence_dB,
        })
        # the envelopes served the rattle stage only: freed before the order stage (101 MB for one hour)
        ps.env, ps.sub_env = np.zeros(0, np.float32), ()
        if reliable and with_orders:
            release_free_memory()  # the rattle stage's temporaries, before the Vold-Kalman segments
            ospec, strongest, vk_tracks = _order_stage(
                ps, plan, track, th, r_low, layout, orders_vk=orders_vk, vk_bandwidth_orders=vk_bandwidth_orders,
                vk_bandwidth_hz=vk_bandwidth_hz)
        del th, r_low
    return AnalysisResult(
        file=str(src.path), sample_rate_Hz=plan.fs, duration_s=ps.n / plan.fs, channel=plan.ch, level_dB=level,
        level_dBA=level_a, track=track, order_spec=ospec, orders=strongest, impulsiveness=impuls, features=features,
        verdict=verdict, spectrogram=ps.spectrogram, order_tracks=vk_tracks, warnings=warn,
        extra={"fs_low_Hz": plan.fs / plan.q, "cylinders": layout.cylinders, "strokes": layout.strokes,
               "engine_source": layout.source, "loudness": loud, "levels": ps.levels, "calibrated": plan.calibrated,
               "pa_per_unit": plan.pa_per_unit, "speed_reliable": reliable, "speed_free": free},
    )


def analyze_array(x: np.ndarray, fs: float, **kw) -> AnalysisResult:
    """:func:`analyze_source` on an in-memory signal [Pa] (one channel), same code path as files.

    Parameters
    ----------
    x : ndarray, shape (n,) or (n_channels, n)
        Signal [Pa for sound pressure, else the unit of the data] (time axis last).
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
