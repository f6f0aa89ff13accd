"""Engine speed: given, from an rpm or tacho channel, from a CSV track, or estimated from the signal.

The tacholess estimator scores every candidate speed of a log-spaced grid with a
harmonic comb over the firing orders of the engine (orders ``l * N/2`` for an
N-cylinder four-stroke, ``l * N`` for a two-stroke), each tooth measured against
the spectrum half way to its neighbours, and follows the best-scoring path with
dynamic programming (a Viterbi pass that penalises speed jumps between frames).
Measuring each tooth against the half-firing-order points is what keeps a
misfiring engine (strong half orders) from being read at half speed: at half
the true speed, half of the comb's teeth sit on the weaker half orders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataFileError, ParameterError

__all__ = [
    "RpmTrack",
    "firing_order",
    "estimate_rpm",
    "rpm_from_channel",
    "rpm_from_tacho",
    "rpm_constant",
    "rpm_from_csv",
    "crank_angle",
    "crank_angle_uniform",
    "RpmOnSamples",
]


def firing_order(cylinders: int, strokes: int) -> float:
    """Engine order of the firing frequency: N/2 for a four-stroke, N for a two-stroke."""
    if strokes not in (2, 4):
        raise ParameterError(f"--strokes={strokes} must be 4 or 2")
    if cylinders < 1:
        raise ParameterError(f"--cylinders={cylinders} must be >= 1")
    return cylinders / (strokes / 2.0)


@dataclass(frozen=True, eq=False)
class RpmTrack:
    """Engine speed over time.

    Attributes
    ----------
    times_s : ndarray, shape (n,)
        Times [s] (frame centres).
    rpm : ndarray, shape (n,)
        Engine speed [rpm].
    confidence : ndarray, shape (n,)
        Per-frame confidence 0..1 (1 for measured speeds).
    source : str
        "given", "channel", "tacho", "csv" or "estimated".
    """

    times_s: np.ndarray
    rpm: np.ndarray
    confidence: np.ndarray
    source: str

    def at(self, t_s: np.ndarray) -> np.ndarray:
        """Speed [rpm] at times ``t_s`` (linear interpolation, held at the ends)."""
        if self.rpm.size == 1:
            return np.full(np.shape(t_s), float(self.rpm[0]))
        return np.interp(t_s, self.times_s, self.rpm)

    def summary(self) -> dict:
        """``{source, median, min, max}`` [rpm] plus the median confidence."""
        if self.rpm.size == 0:
            return {"source": self.source, "median": None, "min": None, "max": None, "confidence": 0.0}
        return {
            "source": self.source,
            "median": float(np.median(self.rpm)),
            "min": float(np.min(self.rpm)),
            "max": float(np.max(self.rpm)),
            "confidence": float(np.median(self.confidence)),
        }


def crank_angle(track: RpmTrack, t_s: np.ndarray) -> np.ndarray:
    """Crank angle [rad] at times ``t_s`` (increasing), integrated from the speed, 0 at ``t_s[0]``.

    ``theta(t) = 2 pi / 60 * integral of rpm dt`` (trapezoidal rule on ``t_s``).
    """
    w = track.at(t_s) * (2.0 * math.pi / 60.0)
    th = np.empty_like(w)
    th[0] = 0.0
    np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t_s), out=th[1:])
    return th


def crank_angle_uniform(
    track: RpmTrack, n: int, fs: float, *, chunk: int = 1 << 18, with_rpm: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """Crank angle [rad] and speed [rpm] at the samples ``k / fs`` (k = 0..n-1), computed in chunks.

    Returns
    -------
    theta : ndarray of float64, shape (n,)
        ``2 pi / 60 * integral of rpm dt`` (trapezoidal), 0 at t = 0.
    rpm : ndarray of float32, shape (n,), or None when ``with_rpm`` is False
    """
    th = np.empty(n)
    rp = np.empty(n, dtype=np.float32) if with_rpm else None
    carry = 0.0
    prev_w = None
    dt = 1.0 / fs
    for a in range(0, n, chunk):
        t = np.arange(a, min(n, a + chunk)) * dt
        r = track.at(t)
        if rp is not None:
            rp[a : a + t.size] = r
        w = r * (2.0 * math.pi / 60.0)
        inc = np.empty_like(w)
        inc[0] = 0.0 if prev_w is None else 0.5 * (prev_w + w[0]) * dt
        inc[1:] = 0.5 * (w[1:] + w[:-1]) * dt
        c = np.cumsum(inc) + carry
        th[a : a + t.size] = c
        carry = float(c[-1])
        prev_w = float(w[-1])
    return th, rp


class RpmOnSamples:
    """The speed of a track at the samples ``k / fs`` (k = 0..n-1), evaluated on demand.

    Behaves like a read-only 1-D array for slicing (``r[a:b]``, ``r[::8]``), ``len`` and
    ``min()``/``max()``, without holding n values (4 bytes per sample saved on long files).
    """

    def __init__(self, track: RpmTrack, n: int, fs: float):
        self.track, self.n, self.fs = track, int(n), float(fs)

    def __len__(self) -> int:
        return self.n

    @property
    def size(self) -> int:
        return self.n

    def __getitem__(self, sl: slice) -> np.ndarray:
        if not isinstance(sl, slice):
            raise TypeError("RpmOnSamples supports slices only")
        a, b, step = sl.indices(self.n)
        return self.track.at(np.arange(a, b, step) / self.fs)

    def min(self) -> float:
        return float(np.min(self.track.rpm))  # linear interpolation: extremes are at the knots

    def max(self) -> float:
        return float(np.max(self.track.rpm))


# --------------------------------------------------------------------------- #
# measured speed sources
# --------------------------------------------------------------------------- #
def rpm_constant(rpm: float, duration_s: float) -> RpmTrack:
    """A constant speed [rpm] over ``duration_s`` [s]."""
    if not (math.isfinite(rpm) and rpm > 0):
        raise ParameterError(f"--rpm={rpm} must be > 0 [rpm]")
    t = np.array([0.0, duration_s])
    return RpmTrack(t, np.full(2, float(rpm)), np.ones(2), "given")


def _frame_mean(x: np.ndarray, fs: float, hop_s: float) -> tuple[np.ndarray, np.ndarray]:
    k = max(1, int(round(hop_s * fs)))
    m = x.size // k
    if m == 0:
        return np.array([x.size / (2 * fs)]), np.array([float(np.mean(x))])
    v = x[: m * k].reshape(m, k).mean(axis=1)
    t = (np.arange(m) + 0.5) * k / fs
    return t, v


def rpm_from_channel(x: np.ndarray, fs: float, scale: float, *, hop_s: float = 0.05, channel: int = 0) -> RpmTrack:
    """Speed from an analogue channel whose value times ``scale`` is rpm.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Channel samples (low-pass filtered or raw).
    fs : float
        Their sample rate [Hz].
    scale : float
        rpm per unit of the channel (``--rpm-scale``; 4821.43 for the ansys run-up).
    hop_s : float
        Averaging period of the returned track [s].
    channel : int
        Channel number, for messages.

    Raises
    ------
    ParameterError
        When the scaled channel does not look like an engine speed.
    """
    if not (math.isfinite(scale) and scale > 0):
        raise ParameterError(f"--rpm-scale={scale} must be > 0")
    t, v = _frame_mean(np.asarray(x, dtype=float), fs, hop_s)
    rpm = v * scale
    neg = float(np.mean(rpm <= 0))
    med = float(np.median(rpm))
    if neg > 0.01:
        raise ParameterError(
            f"--rpm-channel {channel} is not an rpm: {100 * neg:.0f}% of it times --rpm-scale={scale:g} is <= 0"
        )
    if not 30.0 <= med <= 50000.0:
        raise ParameterError(
            f"--rpm-channel {channel} is not an rpm: its median times --rpm-scale={scale:g} is {med:.3g} rpm"
        )
    if rpm.size > 4:
        # an engine speed is smooth: frame-to-frame scatter far below the level
        d = np.abs(np.diff(rpm))
        if float(np.median(d)) > 0.2 * med:
            raise ParameterError(f"--rpm-channel {channel} is not an rpm: it jumps by >20% between frames")
    return RpmTrack(t, rpm, np.ones_like(rpm), "channel")


class TachoEdges:
    """Rising-edge detector for a pulse tacho signal, fed block by block."""

    def __init__(self, fs: float):
        self.fs = fs
        self.lo: float | None = None
        self.hi: float | None = None
        self.state = 0
        self.prev = 0.0
        self.n = 0
        self.edges: list[np.ndarray] = []

    def update(self, x: np.ndarray) -> None:
        if self.lo is None:
            p1, p99 = np.percentile(x, [1, 99])
            mid, half = 0.5 * (p1 + p99), 0.5 * (p99 - p1)
            self.lo, self.hi = mid - 0.2 * half, mid + 0.2 * half
            self.state = int(x[0] > mid)
            self.prev = float(x[0])
        if self.hi is not None and self.hi > self.lo:
            above = x > self.hi
            below = x < self.lo
            # hysteresis state machine in numpy: the state after each sample is the last crossed threshold
            s = np.where(above, 1, np.where(below, 0, -1))
            idx = np.flatnonzero(s >= 0)
            if idx.size:
                seq = s[idx]
                prev_state = np.concatenate([[self.state], seq[:-1]])
                rise = idx[(seq == 1) & (prev_state == 0)]
                xp = np.concatenate([[self.prev], x])
                # sub-sample time of the crossing of the upper threshold
                a, b = xp[rise], xp[rise + 1]
                frac = np.clip((self.hi - a) / np.where(b != a, b - a, 1.0), 0, 1)
                self.edges.append((self.n + rise - 1 + frac) / self.fs)
                self.state = int(seq[-1])
        self.prev = float(x[-1])
        self.n += x.size

    def track(self, pulses_per_rev: float, *, channel: int = 0, hop_s: float = 0.05) -> RpmTrack:
        if not (pulses_per_rev > 0):
            raise ParameterError(f"--pulses-per-rev={pulses_per_rev} must be > 0")
        e = np.concatenate(self.edges) if self.edges else np.zeros(0)
        if e.size < 3:
            raise ParameterError(f"--tacho-channel {channel} is not a pulse tacho: {e.size} pulses found")
        dt = np.diff(e)
        rpm = 60.0 / (pulses_per_rev * dt)
        t = 0.5 * (e[1:] + e[:-1])
        med = float(np.median(rpm))
        irregular = rpm.size > 2 and float(np.median(np.abs(np.diff(rpm)))) > 0.2 * med
        if not 30.0 <= med <= 50000.0 or irregular:
            raise ParameterError(
                f"--tacho-channel {channel} with --pulses-per-rev={pulses_per_rev:g} is not a tacho: "
                f"median {med:.3g} rpm{' and irregular pulses' if irregular else ''}"
            )
        # on a uniform time grid (hop_s), so that summaries are time averages, not pulse averages
        if t[-1] - t[0] > 2 * hop_s:
            tg = np.arange(t[0], t[-1], hop_s)
            t, rpm = tg, np.interp(tg, t, rpm)
        return RpmTrack(t, rpm, np.ones_like(rpm), "tacho")


def rpm_from_tacho(x: np.ndarray, fs: float, pulses_per_rev: float, *, channel: int = 0) -> RpmTrack:
    """Speed from a pulse tacho signal (rising edges with hysteresis, ``pulses_per_rev`` per crank revolution)."""
    det = TachoEdges(fs)
    det.update(np.asarray(x, dtype=float))
    return det.track(pulses_per_rev, channel=channel)


def rpm_from_csv(path: str | Path) -> RpmTrack:
    """Speed track from a CSV file with columns ``t_s,rpm`` (header optional)."""
    p = Path(path)
    if not p.is_file():
        raise DataFileError(f"--rpm-csv {str(p)!r} does not exist")
    try:
        with open(p, encoding="utf-8") as f:
            first = f.readline()
        header = not all(_num(s) for s in first.strip().split(","))
        data = np.loadtxt(p, delimiter=",", skiprows=1 if header else 0, ndmin=2)
    except (ValueError, UnicodeDecodeError) as exc:
        raise DataFileError(f"--rpm-csv {p.name}: not a numeric t_s,rpm CSV ({' '.join(str(exc).split())[:120]})") from None
    if data.shape[0] < 1 or data.shape[1] < 2:
        raise DataFileError(f"--rpm-csv {p.name}: needs two columns t_s,rpm and at least one row")
    t, r = data[:, 0], data[:, 1]
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
        raise DataFileError(f"--rpm-csv {p.name}: non-finite values")
    if np.any(np.diff(t) <= 0):
        line = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 2 + int(header)
        raise DataFileError(f"--rpm-csv {p.name} line {line}: t_s must increase")
    if np.any(r <= 0):
        line = int(np.flatnonzero(r <= 0)[0]) + 1 + int(header)
        raise DataFileError(f"--rpm-csv {p.name} line {line}: rpm must be > 0")
    return RpmTrack(t.copy(), r.copy(), np.ones_like(r), "csv")


def _num(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


# --------------------------------------------------------------------------- #
# tacholess estimation
# --------------------------------------------------------------------------- #
def _comb_matrix(freqs: np.ndarray, cand_rpm: np.ndarray, fo: float, n_teeth: int, f_cap: float):
    """Sparse (n_freqs, n_cand) matrix W so that score = P_dB @ W (mean tooth-minus-midpoint in dB)."""
    from scipy.sparse import csc_matrix

    df = freqs[1] - freqs[0]
    rows, cols, vals = [], [], []
    for j, r in enumerate(cand_rpm):
        f1 = fo * r / 60.0
        teeth = [l for l in range(1, n_teeth + 1) if (l + 0.5) * f1 < f_cap]
        if not teeth:
            continue
        wts = np.array([l**-0.5 for l in teeth])
        wts /= wts.sum()
        for l, wt in zip(teeth, wts):
            for f, w in ((l * f1, wt), ((l - 0.5) * f1, -0.5 * wt), ((l + 0.5) * f1, -0.5 * wt)):
                b = f / df
                i0 = int(b)
                a = b - i0
                rows += [i0, i0 + 1]
                cols += [j, j]
                vals += [w * (1 - a), w * a]
    return csc_matrix((vals, (rows, cols)), shape=(freqs.size, cand_rpm.size))


def _viterbi(score: np.ndarray, max_step: int, penalty: float) -> np.ndarray:
    from ._kernels import viterbi_path

    return viterbi_path(np.ascontiguousarray(score, dtype=np.float32), int(max_step), float(penalty))


def estimate_rpm(
    x: np.ndarray,
    fs: float,
    *,
    cylinders: int = 4,
    strokes: int = 4,
    min_rpm: float = 400.0,
    max_rpm: float = 6000.0,
    hop_s: float = 0.05,
    window_s: float | None = None,
    n_teeth: int = 8,
    max_rate_per_s: float = 0.6,
    grid_step: float = 0.003,
    max_frames: int = 20000,
    floor_offset_db: float = 24.0,
    smooth_frames: int = 5,
) -> RpmTrack:
    """Estimate the engine speed from the sound or vibration alone.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Signal (any unit), best low-pass filtered and decimated to a few kHz.
    fs : float
        Its sample rate [Hz].
    cylinders, strokes : int
        Engine layout; the firing order is N/2 (four-stroke) or N (two-stroke).
    min_rpm, max_rpm : float
        Search range [rpm].
    hop_s : float
        Time between frames [s] (raised for long signals so at most ``max_frames`` frames remain).
    window_s : float, optional
        Frame length [s]; default ``clip(8 / f_firing(min_rpm), 0.25, 1.0)``.
    n_teeth : int
        Comb teeth (firing-order harmonics).
    max_rate_per_s : float
        Largest relative speed change per second the tracker follows freely (0.6 = 60 %/s);
        larger jumps are penalised.
    floor_offset_db : float
        The spectral floor is the running minimum of the dB spectrum (over one firing
        frequency at ``min_rpm``), smoothed, plus this offset [dB]; 24 dB puts it a few dB
        above the mean level of noise, so only lines standing out of the noise count.
    smooth_frames : int
        Median filter over this many frames applied to the refined track.
    grid_step : float
        Relative spacing of the candidate speeds (0.003 = 0.3 %); the result is refined
        between grid points by parabolic interpolation.
    max_frames : int
        Upper bound on the number of frames.

    Returns
    -------
    RpmTrack
        ``source="estimated"``, with the comb score s mapped to a 0..1 confidence
        ``1/(1 + exp(-(s - 0.4)/0.15))``.  s is the weighted mean over the teeth of the
        spectral prominence (amplitude over the local floor, minus 1, floored at 0) at the
        tooth minus the mean at its two midpoints; on white noise the best path scores
        about 0.1 (confidence 0.12), the ansys run-up about 0.6, clean idle orders 3 and more.
    """
    fo = firing_order(cylinders, strokes)
    if not (0 < min_rpm < max_rpm):
        raise ParameterError(f"min_rpm={min_rpm} must be > 0 and below max_rpm={max_rpm}")
    x = np.asarray(x)
    if x.dtype.kind != "f":
        x = x.astype(float)
    dur = x.size / fs
    f_low = fo * min_rpm / 60.0
    if window_s is None:
        window_s = float(np.clip(8.0 / f_low, 0.25, 1.0))
    n_win = int(round(window_s * fs))
    if x.size < n_win:
        n_win = x.size
    hop_s = max(hop_s, dur / max_frames)
    hop = max(1, int(round(hop_s * fs)))
    n_fft = 1 << int(math.ceil(math.log2(max(2 * n_win, 2.0 * fs / max(f_low / 8, 0.25)))))
    n_fft = min(n_fft, 1 << 17)
    f_cap = 0.8 * 0.5 * fs
    cand = min_rpm * (1 + grid_step) ** np.arange(int(math.log(max_rpm / min_rpm) / math.log1p(grid_step)) + 1)
    from .spectra import frames

    fr = frames(x, n_win, hop)
    if fr.shape[0] == 0:
        raise ParameterError(f"signal of {dur:.3g} s is too short to estimate the speed (needs {window_s:.3g} s)")
    w = np.hanning(n_win + 2)[1:-1]
    freqs = np.fft.rfftfreq(n_fft, 1 / fs)
    nb = int(np.searchsorted(freqs, f_cap)) + 2
    W = _comb_matrix(freqs[:nb], cand, fo, n_teeth, f_cap)
    from scipy.ndimage import minimum_filter1d, uniform_filter1d

    # local spectral floor (whitening of the spectral tilt): the dB spectrum's running minimum over
    # about one firing-frequency width at min_rpm, smoothed over the same width; it sits in the
    # dips between order lines, so strong lines keep their height above it
    floor_bins = max(5, int(round(max(f_low, 10.0) / (freqs[1] - freqs[0]))) | 1)
    score = np.empty((fr.shape[0], cand.size), dtype=np.float32)
    chunk = 128
    for i in range(0, fr.shape[0], chunk):
        seg = fr[i : i + chunk] * w
        p = np.abs(np.fft.rfft(seg, n=n_fft, axis=1)[:, :nb]) ** 2
        pdb = 10.0 * np.log10(p + 1e-30 + 1e-12 * p.max(axis=1, keepdims=True))
        floor = uniform_filter1d(minimum_filter1d(pdb, floor_bins, axis=1, mode="nearest"), floor_bins, axis=1,
                                 mode="nearest")
        prom = np.maximum(10.0 ** ((pdb - floor - floor_offset_db) / 20.0) - 1.0, 0.0)
        score[i : i + chunk] = (W.T @ prom.T).T
    times = (np.arange(fr.shape[0]) * hop + n_win / 2) / fs
    step_per_frame = max(1, int(math.ceil(math.log1p(max_rate_per_s * hop_s) / math.log1p(grid_step))))
    # a jump of step_per_frame grid steps costs 1 dB of mean tooth prominence
    penalty = 1.0 / step_per_frame**2
    path = _viterbi(score, 3 * step_per_frame, penalty)
    rows = np.arange(score.shape[0])
    j = np.clip(path, 1, cand.size - 2)
    s0, s1, s2 = (score[rows, k].astype(float) for k in (j - 1, j, j + 1))
    den = s0 - 2 * s1 + s2
    delta = np.where(den < 0, 0.5 * (s0 - s2) / np.where(den < 0, den, -1.0), 0.0)
    delta = np.clip(delta, -0.5, 0.5)
    rpm = min_rpm * (1 + grid_step) ** (j + delta)
    if rpm.size >= smooth_frames >= 3:
        from scipy.ndimage import median_filter

        rpm = median_filter(rpm, size=smooth_frames, mode="nearest")
    s_best = score[rows, path].astype(float)
    conf = 1.0 / (1.0 + np.exp(-(s_best - 0.4) / 0.15))
    return RpmTrack(times, rpm, conf, "estimated")
