"""Tacholess engine speed as a hypothesis test over the order structure of an engine.

Method (docs/physics.md#tacholess-speed, docs/physics.md#real-recordings)
-------------------------------------------------------------------------
Every frame (default 1 s window, 0.2 s hop; 0.4 s beyond 60 s) is scored for every candidate rotation
speed ``h`` of a log-spaced grid (0.3 % steps) inside the search range:

1. **Order structure** (spectral cue).  A running N-cylinder engine shows lines at the
   half orders (four-stroke; integer orders for a two-stroke) of its rotation
   frequency: the firing orders ``l * N/2`` usually, order 1 and the half orders often
   (cylinder-to-cylinder imbalance, a weak cylinder, exhaust pulses, valve train;
   docs/physics.md#real-recordings).  The line presence ``q(f) = clip(prominence_dB / 12,
   0, 1)`` (prominence over the local floor: the 25th percentile in 30 Hz blocks, +3.8 dB,
   the median of noise) is read at every order up to ``max_order`` (12) below 900 Hz.
   Each position adds ``weight * (q - mu) - cost``: weights firing 1.0, other integer
   orders 0.8, half orders 0.7 (favoured, not required to dominate); costs for an absent
   line 0.25 (firing: "usually present"), 0.08, 0.05 (optional); ``mu`` is the frame's
   median presence.  Lines at the positions *between* the predicted orders (quarter orders,
   read on spectral peaks only so that a strong line's skirt does not count) are
   subtracted, and the firing orders must not be weaker on average than the other orders
   below the 4th firing harmonic (``-DOMINANCE_GAIN * dB deficit / 10``).  The firing orders
   are also compared with the other *integer* orders below the 4th firing harmonic (2, 4, 6, 8
   against 1, 3, 5, 7 on a four-cylinder): ``DOMINANCE_INT_GAIN * clip(dB, -10, +3) / 10``, a
   penalty when they are weaker, a small reward (up to 3 dB: favoured, not required to
   dominate) when they are stronger.  Every hypothesis predicts lines and gaps, and that
   separates the sub- and super-harmonic hypotheses:

   * ``h = rpm/2`` predicts lines at quarter orders of the truth that are absent (a cost
     for each) and leaves the true orders above ``max_order / 2`` unexplained (and ``rpm/2``
     of an idle falls below the plausible-speed prior);
   * ``h = 2 rpm`` has the true odd half orders on its between-positions (subtracted),
     predicts lines up to twice the true order range, and its firing orders are the true
     orders 4, 8, ...: weaker than its odd orders, which are the true firing orders 2, 6, ...
     (the dominance terms).  Where the half orders are weak (a healthy engine, a phone's
     high-pass that removes the low orders) every line of the truth is explained by
     ``2 rpm`` as well, as a complete comb: the integer-order dominance and the envelope
     then decide;
   * ``h = 3 rpm`` has true lines at 1/3 and 2/3 of its order steps (envelope cue).

2. **Combustion periodicity** (envelope cue, independent of the line spectrum).
   The envelope of a mid band (``0.1 .. 0.45 fs`` of the ~4 kHz signal, i.e. about
   400-1800 Hz, where combustion noise is broadband) is decimated to ~1 kHz and its
   spectrum scored for the firing frequency and its first 6 harmonics (cost 0.15 each when
   absent), minus the positions half way (0.5) and a third of the way (0.25) between
   them, normalised by the harmonics inside the envelope band (at least 3 of 6: a fast
   hypothesis whose upper harmonics lie above ~450 Hz is not scored lower for it).  A
   hypothesis at ``rpm/2`` predicts firing lines at half the true event rate that are absent,
   one at ``2 rpm`` or ``3 rpm`` leaves true event lines between its own.  Those are also compared
   in dB (:func:`_envelope_dominance`): each of the first 4 firing lines of the envelope that stands
   10 dB out against the strongest envelope peak at the fractions j/m (m = 2..8) of the step below
   it, ``ENV_DOM_GAIN`` (0.2 per dB, capped at 10 dB) when it is weaker.  A combustion burst that
   repeats every firing (a diesel's clatter) fills the spectrum's 300-900 Hz band with a dense comb
   of firing harmonics that is also the order comb of an engine at 2, 3, 4, ... times the speed
   (every order of ``4 rpm`` on a four-cylinder is a true firing harmonic); the event rate tells them apart
   (docs/physics.md#comb).  Fused as
   ``spectral + ENV_GAIN * envelope`` (0.6; at 1.0 the cycle-rate lines of imbalanced
   engines pull fast ones to ``rpm/3`` and ``rpm/4``).

3. **Plausible-speed prior** (:func:`log_prior`).  Default search range
   :data:`DEFAULT_RPM_RANGE` = 500-7000 rpm: road engines idle at 600-1000 rpm
   (diesel trucks down to about 500) and stall below, and few road engines exceed
   7000 rpm.  Inside it the prior is flat over :data:`PRIOR_CORE` = 600-3500 rpm
   (idle to ordinary driving, where nearly all recordings are made) and falls off
   below 600 rpm (-0.2 score units at 500) and slowly above 3500
   (:data:`PRIOR_ABOVE_PER_OCTAVE`, -0.1 per octave: a mild pull for frames without
   evidence, an order of magnitude below the evidence of a real comb).  ``rpm_range=(A, B)``
   replaces the range and makes the prior flat in it.

4. **Fast ramps** (:func:`relative_rate`).  Before any hypothesis, the relative speed change
   is read from the shift of the line spectrum on a log-frequency axis between 0.25 s frames
   (a speed change moves every order by the same factor).  The first scoring pass is
   de-chirped with it, and a signal whose median rate exceeds :data:`FAST_RATE` (5 %/s) is
   scored on :data:`FAST_WINDOW_S` (0.35 s) frames: the antberg clips ramp at 20-40 %/s and
   curve within a second, their lines smear over a 1 s frame whatever the de-chirp.

5. **Continuity**: a Viterbi pass over frames (banded numba kernel; a 1 % step per
   0.1 s *away from the measured line drift* of step 4 costs 0.01, quadratic; at most
   ``3 * max_rate_per_s`` per s off it; :func:`_viterbi_drift`).  Every order line, hence every
   hypothesis, moves with that drift, so a track that follows the lines is not charged for it;
   centred on a constant speed, a 30 %/s ramp paid ~0.15 per frame and a flat path through the
   smeared lines of a curving ramp won (antberg audio_test_49 at 16 kHz: 779 rpm for ~3200).  Where the first
   path changes by more than 2 %/s, the frames are resampled along its *relative* speed
   ramp (the same for every hypothesis, so sub-harmonic paths are corrected too) and
   scored and decoded again: the lines of a run-up stop smearing.  Then each frame is
   refined on a fine ratio grid (+-5 %, 0.05 % steps) by the order comb on the
   prominence [dB] of the resampled frame's spectral peaks, each located by parabolic
   interpolation and spread by a Gaussian of a quarter bin (0.2 % at high frequency), not
   through the window's main lobe (each order only looks for its own line), parabolic between
   steps, and a 5-frame median.  Through the main lobe (+-2 Hz at 1 s) the rattle-alone
   render's modulation sidebands, 0.3-1.5 Hz from the half and odd orders, pulled the speed
   by 0.4-0.8 %.

6. **Calibrated confidence**.  For each frame, the fused score at the chosen speed is
   compared with the best score of any hypothesis more than 5 % away (rpm/2, 2 rpm,
   2/3 rpm, ... included), averaged over +-1 s along the path.  With it: the spectral and
   envelope scores and the *explained line share* (the prominence-weighted share of the
   spectral peaks below 24 orders that sit on an order of the refined speed; an engine's
   lines are nearly all its orders).  A logistic map :data:`CALIB` of these four to the
   probability that the frame is within 5 % of the true speed, fitted by
   ``benchmarks/calibrate_rpm.py`` on domain-randomised synthetic engines (dominant
   order 1, strong half orders, missing cylinder, 8/16/48 kHz, noise, clipping, phone
   band limits), non-engine negatives and three real labelled recordings, gives
   ``confidence``; a weight that the fit makes negative for the envelope or the explained
   share is held at 0 (both can only support an engine).  ``reliable`` is the track's
   median confidence >= :data:`RELIABLE_CONFIDENCE`.  Known limit: a machine rig's
   harmonic comb (a motor's shaft harmonics) *is* the line spectrum of some engine (a
   four-cylinder at 120 times the comb spacing in rpm, with strong half orders), and the
   real bearing and gearbox rigs come out reliable (docs/physics.md#real-recordings).

Interface (for the pipeline / jobs)
-----------------------------------
:func:`rattlediag.analysis.rpm.estimate_rpm` ``(x, fs, *, cylinders=4, strokes=4,
rpm_range=None, min_rpm=None, max_rpm=None)`` (the call the pipeline makes) returns a
:class:`rattlediag.analysis.rpm.RpmTrack` with ``source="estimated"``, per-frame
``times_s``, ``rpm``, ``confidence``, and the track fields ``reliable`` (bool),
``cylinders``, ``strokes``, ``rpm_range`` (the range searched) and ``details``
(diagnostics).  ``track.summary()`` gives ``{source, median, min, max, confidence,
reliable, cylinders, strokes}``.  ``rpm_range=(A, B)`` is ``--rpm-range A:B`` (hard
range, flat prior); ``min_rpm``/``max_rpm`` (``analysis.min_rpm``/``max_rpm``) set a
search range with the plausible-speed prior kept; neither: :data:`DEFAULT_RPM_RANGE`.
:func:`estimate_speed` here does the work and returns a :class:`SpeedEstimate`.  ``x``
may be at any rate; rates above 8 kHz are decimated here in blocks (orders of interest
lie below ~1 kHz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .spectra import parabolic_offset

__all__ = [
    "DEFAULT_RPM_RANGE",
    "PRIOR_CORE",
    "RELIABLE_CONFIDENCE",
    "SpeedEstimate",
    "estimate_speed",
    "log_prior",
    "frame_scores",
]

DEFAULT_RPM_RANGE = (500.0, 7000.0)
"""Default search range of road engines [rpm] (see module docstring)."""
PRIOR_CORE = (600.0, 3500.0)
PRIOR_ABOVE_PER_OCTAVE = 0.1
"""Speeds with the full prior weight [rpm]: idle to ordinary driving."""
RELIABLE_CONFIDENCE = 0.3
"""A track is ``reliable`` when its median frame confidence (the calibrated probability that a
frame is within 5 %) reaches this value.  0.3, not 0.5: the rattle verdict downstream was
trained with speed-dependent evidence on synthetic engines whose clean firing combs get
confidences of 0.3-0.5; at 0.5 its held-out recall fell below its test's 0.5."""

# logistic calibration of (margin, spectral score, envelope score, explained line share along the path) ->
# P(frame within 5 %), fitted by `benchmarks/calibrate_rpm.py` (160 synthetic seeds 0..159, plus antberg
# audio_train_1, rigsofrods and the first half of the ansys run-up, each weighing 3 synthetic cases); held-out
# seeds 100000..100119: ECE 0.060.  The envelope weight is held at 0 (the fit made it negative).
CALIB = {"a_margin": 3.196, "a_spec": 9.320, "a_env": 0.0, "a_expl": 3.233, "b": -4.298}

# class weights of the order positions (firing, other integer, half orders) and between-positions
SPEC_WEIGHTS = (1.0, 0.8, 0.7)
SPEC_BETWEEN = 0.5
SPEC_COST = (0.25, 0.08, 0.05)
SPEC_THIRDS = 0.0
ENV_HARMONICS = 6
ENV_BETWEEN = 0.5
ENV_COST = 0.15
ENV_THIRDS = 0.5
ENV_GAIN = 0.6
ENV_MIN_IN_RANGE = 0.5  # envelope: normalised by the firing harmonics in band (at least 3 of 6)
ENV_DOM_GAIN = 2.0
ENV_DOM_CAP_DB = 10.0
ENV_DOM_MARGIN_DB = 3.0
ENV_DOM_HARMONICS = 4
ENV_DOM_LINE_DB = 10.0
ENV_DOM_FRACTIONS = tuple(sorted({j / m for m in range(2, 9) for j in range(1, m)}))
"""Envelope firing dominance (:func:`_envelope_dominance`): each of the first ``ENV_DOM_HARMONICS`` firing lines
of the envelope that stands ``ENV_DOM_LINE_DB`` out is compared with the strongest envelope peak at the fractions
``j/m`` (m = 2..8) of the step below it; a hypothesis whose firing lines are weaker than the lines between them
loses ``ENV_DOM_GAIN * clip(dB, -ENV_DOM_CAP_DB, 0) / 10`` envelope units (docs/physics.md#comb)."""
DRIFT_CENTRED = True
"""Viterbi step cost centred on the measured relative rate of the lines (:func:`_viterbi_drift`)."""
SPEC_MIN_IN_RANGE = None
DECHIRP_MIN_RATE = 0.02  # 2 %/s
HOP_S = 0.2  # frame hop [s] up to LONG_SIGNAL_S
HOP_LONG_S = 0.4  # frame hop [s] of longer signals
LONG_SIGNAL_S = 60.0
FAST_RATE = 0.05  # 5 %/s: median relative rate above which the frames are shortened
FAST_WINDOW_S = 0.35
EXPLAINED_MIN_DB = 8.0
EXPLAINED_MAX_ORDER = 24.0
DOMINANCE_GAIN = 1.0
DOMINANCE_FIRING_HARMONICS = 4
DOMINANCE_INT_GAIN = 0.1
DOMINANCE_INT_CAP_DB = 10.0
DOMINANCE_INT_REWARD_DB = 3.0
PEAKS_ONLY = False
PENALTY_PER_PERCENT = 0.01
PRESENCE_DB = 12.0
FLOOR_HALF_WIDTH_HZ = 30.0
REFINE_SIGMA = (0.25, 0.002)
"""Width of a spectral peak in the refinement (:func:`_peak_kernel`): ``hypot(0.25 / window, 0.002 f)`` [Hz],
a quarter of the window's bin (where a peak 10 dB over the floor is located) and 0.2 % of the frequency (the
spread of a line whose speed wanders within the frame)."""


@dataclass(frozen=True, eq=False)
class SpeedEstimate:
    """What :func:`estimate_speed` found (``rpm.estimate_rpm`` wraps it in an ``RpmTrack``).

    Attributes
    ----------
    times_s, rpm, confidence : ndarray, shape (n,)
        Frame centres [s], speed [rpm], calibrated confidence 0..1 (probability that the
        frame is within 5 % of the true speed).
    reliable : bool
        Median confidence >= :data:`RELIABLE_CONFIDENCE`.
    cylinders, strokes : int
        Engine layout assumed.
    rpm_range : (float, float)
        Range searched [rpm].
    details : dict
        Diagnostics (track confidence, median margin and scores, prior).
    """

    times_s: np.ndarray
    rpm: np.ndarray
    confidence: np.ndarray
    reliable: bool
    cylinders: int
    strokes: int
    rpm_range: tuple
    details: dict


def log_prior(cand_rpm: np.ndarray, rpm_range: tuple[float, float] | None = None) -> np.ndarray:
    """Plausible-speed prior in score units (0 where fully plausible).

    Flat inside ``rpm_range`` when one is given; else flat over :data:`PRIOR_CORE`,
    -0.2 at 500 rpm (linear in log speed below 600 rpm) and -0.03 per octave above 3500 rpm.

    Parameters
    ----------
    cand_rpm : ndarray
        Candidate speeds [rpm].
    rpm_range : (float, float), optional
        Known speed range [rpm]: the prior is flat (zero) inside it.

    Returns
    -------
    ndarray
        Log prior per candidate [score units, dimensionless], <= 0.
    """
    c = np.asarray(cand_rpm, dtype=float)
    if rpm_range is not None:
        return np.zeros_like(c)
    lo, hi = PRIOR_CORE
    below = np.maximum(np.log(lo / c), 0.0) / math.log(lo / 500.0) * 0.2
    above = np.maximum(np.log2(c / hi), 0.0) * PRIOR_ABOVE_PER_OCTAVE
    return -(below + above)


def _order_grid(cylinders: int, strokes: int, max_order: float):
    """Orders predicted by a hypothesis, their class weights index, and the between-orders."""
    fo = cylinders / (strokes / 2.0)
    step = 0.5 if strokes == 4 else 1.0
    k = np.arange(1, int(round(max_order / step)) + 1)
    orders = k * step
    r = orders / fo
    firing = np.abs(r - np.round(r)) < 1e-9
    integer = np.abs(orders - np.round(orders)) < 1e-9
    cls = np.where(firing, 0, np.where(integer, 1, 2))
    between = (k - 0.5) * step
    return orders, cls, between


def _comb(freqs_df: float, nb: int, cand_hz: np.ndarray, orders: np.ndarray, weights: np.ndarray,
          f_lo: float, f_hi: float, norm: float):
    """Sparse (nb, n_cand) matrix: column j = sum of weights * (linear interpolation) at orders*cand_hz[j],
    divided by ``norm``; and the (n_cand,) sum of the weights in range (for the per-position cost)."""
    from scipy.sparse import csc_matrix

    f = cand_hz[None, :] * orders[:, None]  # (n_orders, n_cand)
    ok = (f >= f_lo) & (f <= f_hi)
    wt = np.asarray(weights, dtype=float)
    w = np.where(ok, wt[:, None] if wt.ndim == 1 else wt, 0.0) / norm
    b = f / freqs_df
    i0 = np.floor(b).astype(np.int64)
    a = b - i0
    sel = ok & (i0 + 1 < nb)
    w = np.where(sel, w, 0.0)
    jj = np.broadcast_to(np.arange(cand_hz.size)[None, :], f.shape)
    rows = np.concatenate([i0[sel], i0[sel] + 1])
    cols = np.concatenate([jj[sel], jj[sel]])
    vals = np.concatenate([(w * (1 - a))[sel], (w * a)[sel]])
    return csc_matrix((vals, (rows, cols)), shape=(nb, cand_hz.size)), w.sum(axis=0)


def floor_db(pdb: np.ndarray, df: float) -> np.ndarray:
    """Local spectral floor [dB]: the 25th percentile in blocks of ``FLOOR_HALF_WIDTH_HZ``,
    interpolated linearly between block centres (O(n); a running percentile is 30x slower)."""
    n_fr, nb = pdb.shape
    B = max(8, int(round(FLOOR_HALF_WIDTH_HZ / df)))
    nblk = max(1, nb // B)
    core = pdb[:, : nblk * B].reshape(n_fr, nblk, B)
    k = max(0, int(0.25 * B) - 1)
    v = np.partition(core, k, axis=2)[:, :, k]
    if nblk == 1:
        return np.repeat(v, nb, axis=1)
    centres = (np.arange(nblk) + 0.5) * B
    i = np.arange(nb)
    j = np.clip(np.searchsorted(centres, i) - 1, 0, nblk - 2)
    a = np.clip((i - centres[j]) / B, 0.0, 1.0)
    return v[:, j] * (1 - a) + v[:, j + 1] * a


def _presence(p: np.ndarray, df: float, lobe_bins: int = 0, with_db: bool = False, peak_bins: int = 4):
    """Line presence 0..1 per bin from a power spectrum block (frames, bins).

    Only spectral peaks count: a bin that is the maximum within +-``lobe_bins`` (the
    window's main-lobe half width plus a bin), so that the skirts and side lobes of a
    strong line do not read as lines at the positions next to it (the quarter orders
    of an idle are 3 Hz from the half orders); then +-1 bin tolerance.
    """
    from scipy.ndimage import maximum_filter1d

    pdb = 10.0 * np.log10(p + 1e-30 + 1e-13 * p.max(axis=1, keepdims=True))
    # the 25th percentile of noise power is 3.8 dB below its median (exponential distribution)
    floor = floor_db(pdb, df) + 3.8
    z = pdb - floor
    q = np.clip(z / PRESENCE_DB, 0.0, 1.0)
    if lobe_bins > 0:
        peak = maximum_filter1d(pdb, 2 * lobe_bins + 1, axis=1, mode="nearest") <= pdb
        q = np.where(peak, q, 0.0)
    q = maximum_filter1d(q, 3, axis=1)  # +-1 bin tolerance
    if with_db:
        # peaks only (for the between-positions): the maximum within +-4 bins of the main lobe
        lob = max(2, int(peak_bins))
        pk = maximum_filter1d(pdb, 2 * lob + 1, axis=1, mode="nearest") <= pdb
        qp = maximum_filter1d(np.where(pk, np.clip(z / PRESENCE_DB, 0.0, 1.0), 0.0), 3, axis=1)
        return q, maximum_filter1d(np.clip(z, 0.0, 80.0), 3, axis=1), qp
    return q


def _stream_decimate(x: np.ndarray, fs: float, q: int, chunk: int = 1 << 20) -> np.ndarray:
    from ._blocks import Decimator

    if q <= 1:
        return np.asarray(x, dtype=np.float32)
    d = Decimator(fs, q)
    out = np.empty(x.size // q + 2, dtype=np.float32)
    n = 0
    for a in range(0, x.size, chunk):
        y = d(np.asarray(x[a : a + chunk], dtype=float))
        out[n : n + y.size] = y
        n += y.size
    return out[:n]


def _envelope(x: np.ndarray, fs: float, chunk: int = 1 << 20) -> tuple[np.ndarray, float]:
    """Envelope of the mid band ``0.1 .. 0.45 fs`` (combustion noise), decimated to about 500 Hz."""
    from scipy.signal import butter

    from ._blocks import Decimator, StreamFilter

    bp = StreamFilter(butter(4, [0.1 * fs, 0.45 * fs], btype="band", fs=fs, output="sos"))
    q = max(1, int(fs // 1000))
    d = Decimator(fs, q)
    out = np.empty(x.size // q + 2, dtype=np.float32)
    n = 0
    for a in range(0, x.size, chunk):
        b = bp(np.asarray(x[a : a + chunk], dtype=float))
        y = d(np.abs(b))
        out[n : n + y.size] = y
        n += y.size
    return out[:n], fs / q


def _segments(x: np.ndarray, fs: float, centres_s: np.ndarray, n_win: int, g: np.ndarray | None) -> np.ndarray:
    """Frames of ``n_win`` samples centred at ``centres_s``; with ``g`` (d ln(rpm)/dt [1/s] per
    frame) each is resampled at uniform crank angle of the exponential speed ramp through its
    centre, ``tau(u) = ln(1 + g u) / g``, so that the order lines of a run-up stand still
    (the same for every speed hypothesis: the ramp is relative)."""
    u = (np.arange(n_win) - n_win / 2) / fs
    if g is None or not np.any(np.abs(g) > 1e-4):
        i0 = np.clip(np.round(centres_s * fs - n_win / 2).astype(np.int64), 0, max(0, x.size - n_win))
        seg = np.stack([x[k : k + n_win] for k in i0]).astype(np.float32)
        if seg.shape[1] < n_win:
            seg = np.pad(seg, ((0, 0), (0, n_win - seg.shape[1])))
        return seg
    gg = np.clip(np.asarray(g, dtype=float), -1.0, 1.0)[:, None]
    small = np.abs(gg) < 1e-6
    tau = np.where(small, u[None, :], np.log1p(np.maximum(gg * u[None, :], -0.9)) / np.where(small, 1.0, gg))
    pos = np.clip((np.asarray(centres_s)[:, None] + tau) * fs, 0, x.size - 1.001)
    i0 = pos.astype(np.int64)
    fr = (pos - i0).astype(np.float32)
    return x[i0] * (1 - fr) + x[i0 + 1] * fr


def _frame_presence_scores(x, fs, starts_s, win_s, cand_hz, orders, weights, between, between_weight,
                           f_lo, f_hi, cost, chunk=64, thirds=0.5, firing_mask=None, g=None, min_in_range=None,
                           other_int_mask=None):
    # cost: per-position cost, scalar or one per order (absent firing orders cost more)
    """(n_frames, n_cand) evidence for frames starting at ``starts_s``.

    Per predicted position: ``weight * (q - mu - cost)``; per between-position
    ``-between_weight * (q - mu)``; ``mu`` is the frame's median presence over
    ``f_lo..f_hi`` (what a position without a line shows on average); normalised by the
    sum of the weights (so a perfect comb scores about ``1 - mu - cost``).  With
    ``min_in_range`` the normalisation is by the weight of the positions inside
    ``f_lo..f_hi`` instead (at least that fraction of the total): a fast hypothesis, whose
    upper positions fall above the band, is then not scored lower for it.
    """
    n_win = max(16, int(round(win_s * fs)))
    n_fft = 1 << int(math.ceil(math.log2(2 * n_win)))
    df = fs / n_fft
    nb = min(n_fft // 2 + 1, int(f_hi / df) + 3)
    norm = float(np.sum(weights))
    W_line, wsum = _comb(df, nb, cand_hz, orders, weights, f_lo, f_hi, norm)
    _, csum = _comb(df, nb, cand_hz, orders, np.broadcast_to(np.asarray(cost, float), orders.shape), f_lo, f_hi, norm)
    # between-positions: half way between predicted orders (lines there mean h is twice too high),
    # and at 1/3, 2/3 of the way (h three times too high) where that is resolved by the window
    step = float(orders[0])
    wb = np.full((between.size, cand_hz.size), float(between_weight))
    sep = step * cand_hz / 3.0
    w3 = np.where(sep[None, :] > 2.5 / win_s, thirds * between_weight, 0.0) * np.ones((between.size, 1))
    pos = np.concatenate([between, between - step / 6.0, between + step / 6.0])
    W_betw, bsum = _comb(df, nb, cand_hz, pos, np.concatenate([wb, w3, w3]), f_lo, f_hi, norm)
    W_line, W_betw = W_line.tocsc(), W_betw.tocsc()
    dom = dom_int = None
    if firing_mask is not None:
        # firing dominance: mean prominence [dB] of the first firing orders minus that of the
        # other positions below them; a hypothesis whose firing orders are on average weaker
        # than its other orders is penalised (favoured, not required to dominate)
        fo_max = float(np.max(orders[firing_mask][:DOMINANCE_FIRING_HARMONICS]))
        low = orders <= fo_max + 1e-9
        Wf, nf = _comb(df, nb, cand_hz, orders, (firing_mask & low).astype(float), f_lo, f_hi, 1.0)
        Wn, nn = _comb(df, nb, cand_hz, orders, (~firing_mask & low).astype(float), f_lo, f_hi, 1.0)
        dom = ((Wf.multiply(1.0 / np.maximum(nf, 1e-9)[None, :]) - Wn.multiply(1.0 / np.maximum(nn, 1e-9)[None, :]))
               .tocsc(), (nf > 0) & (nn > 0))
        if other_int_mask is not None and np.any(other_int_mask & low):
            # firing against the other integer orders (2, 4, 6, 8 against 1, 3, 5, 7 on a four-cylinder):
            # rewarded and penalised up to DOMINANCE_INT_CAP_DB.  A hypothesis at twice the speed has the
            # true firing orders on its odd orders, one at half the speed the true half orders
            Wi, ni = _comb(df, nb, cand_hz, orders, (other_int_mask & low).astype(float), f_lo, f_hi, 1.0)
            dom_int = ((Wf.multiply(1.0 / np.maximum(nf, 1e-9)[None, :])
                        - Wi.multiply(1.0 / np.maximum(ni, 1e-9)[None, :])).tocsc(), (nf > 0) & (ni > 0))
    # q - mu at a position: the mu terms sum to -mu * wsum (lines) and +mu_p * bsum (between)
    scale = None
    if min_in_range is not None:
        scale = (1.0 / np.maximum(wsum, float(min_in_range))).astype(np.float32)[None, :]
    wsum, bsum = wsum.astype(np.float32), bsum.astype(np.float32)
    const = (-csum).astype(np.float32)
    win = np.hanning(n_win + 2)[1:-1].astype(np.float32)
    centres = np.asarray(starts_s) + 0.5 * n_win / fs
    i_lo, i_hi = int(math.ceil(f_lo / df)), min(nb, int(f_hi / df) + 1)
    out = np.empty((centres.size, cand_hz.size), dtype=np.float32)
    for i in range(0, centres.size, chunk):
        seg = _segments(x, fs, centres[i : i + chunk], n_win, None if g is None else g[i : i + chunk])
        seg = (seg - seg.mean(axis=1, keepdims=True)) * win
        sp = np.fft.rfft(seg, n=n_fft, axis=1)[:, :nb]
        p = (sp.real**2 + sp.imag**2).astype(np.float64)
        lobe = int(math.ceil(2.0 * n_fft / n_win)) + 1
        qv, zv, qp = _presence(p, df, lobe_bins=lobe if PEAKS_ONLY else 0, with_db=True, peak_bins=lobe)
        mu = np.median(qv[:, i_lo:i_hi], axis=1)  # robust: line bins (and their skirts) are a minority
        mup = qp[:, i_lo:i_hi].mean(axis=1)
        # lines read on the presence, between-positions on the peaks only (the skirts of a
        # strong line are not a line at the quarter order 3 Hz beside it)
        o = ((W_line.T @ qv.T).T - mu[:, None] * wsum[None, :]
             - (W_betw.T @ qp.T).T + mup[:, None] * bsum[None, :] + const[None, :])
        if scale is not None:
            o *= scale
        if dom is not None:
            d = (dom[0].T @ zv.T).T  # dB
            o += DOMINANCE_GAIN * np.where(dom[1][None, :], np.minimum(d, 0.0), 0.0) / 10.0
        if dom_int is not None:
            d = (dom_int[0].T @ zv.T).T  # dB
            o += DOMINANCE_INT_GAIN * np.where(dom_int[1][None, :], np.clip(d, -DOMINANCE_INT_CAP_DB,
                                                                            DOMINANCE_INT_REWARD_DB), 0.0) / 10.0
        out[i : i + chunk] = o
    return out


def _envelope_dominance(env, fs_e, starts_s, win_s, fire_hz, *, g=None, chunk=64):
    """(n_frames, n_cand) firing dominance of the envelope [dB] for firing rates ``fire_hz``.

    Combustion events at the firing rate F make envelope lines at F, 2F, ...; cylinder-to-cylinder
    differences add weaker lines at multiples of the cycle rate F/N between them (a dead cylinder of
    four: -9.5 dB; of three: -6 dB; two of four: -3 dB).  A hypothesis at m times the true rate
    (m = 2..8) has the true event lines at the fractions j/m of the way between its own, as strong as
    its own (where the bursts repeat, tens of dB over the floor).  Per candidate and step l (the first
    ``ENV_DOM_HARMONICS`` firing harmonics in band): the prominence [dB] of the firing line at l F minus
    that of the strongest spectral *peak* at the fractions :data:`ENV_DOM_FRACTIONS` of the way from
    (l - 1) F (peaks only: the skirt of a firing line is not a line; a fraction is read only where it
    lies 2.5 / window Hz or more from the firing lines), both counted above ``ENV_DOM_LINE_DB`` (the
    largest of some 60 noise bins rarely reaches 10 dB).  Only the steps whose firing line stands out
    count (a missing firing line is charged by the envelope score, and a sub-harmonic, whose own lines
    are mostly missing, is not favoured by default); their sum is divided by the number of harmonics in
    band.  0 where no harmonic is in band.
    """
    n_win = max(16, int(round(win_s * fs_e)))
    n_fft = 1 << int(math.ceil(math.log2(2 * n_win)))
    df = fs_e / n_fft
    f_hi = 0.45 * fs_e
    nb = min(n_fft // 2 + 1, int(f_hi / df) + 3)
    F = np.asarray(fire_hz, dtype=float)
    L = ENV_DOM_HARMONICS
    u = np.asarray(ENV_DOM_FRACTIONS)
    l = np.arange(1, L + 1)
    pf = F[None, :] * l[:, None]  # (L, n_cand)
    ok_f = pf <= f_hi
    pb = F[None, None, :] * (l[:, None, None] - 1 + u[None, :, None])  # (L, n_u, n_cand)
    res = (np.minimum(u, 1 - u)[:, None] * F[None, :]) >= 2.5 / win_s  # (n_u, n_cand)
    ok_b = (pb <= f_hi) & res[None, :, :] & (pb >= 2.0)
    # positions out of band or not resolved read a zero bin appended at index nb (no masking per frame)
    # positions out of band or not resolved read a zero bin appended at index nb (no masking per frame)
    ib_f = np.where(ok_f, np.clip(np.round(pf / df).astype(np.int64), 0, nb - 1), nb)
    ib_b = np.where(ok_b & ok_f[:, None, :], np.clip(np.round(pb / df).astype(np.int64), 0, nb - 1), nb)
    ib_b = np.ascontiguousarray(ib_b.transpose(0, 2, 1))  # (L, n_cand, n_u)
    nf = ok_f.sum(axis=0)
    inv_nf = (1.0 / np.maximum(nf, 1)).astype(np.float32)
    win = np.hanning(n_win + 2)[1:-1].astype(np.float32)
    centres = np.asarray(starts_s) + 0.5 * n_win / fs_e
    out = np.zeros((centres.size, F.size), dtype=np.float32)
    lobe = int(math.ceil(2.0 * n_fft / n_win)) + 1
    from scipy.ndimage import maximum_filter1d

    from ._kernels import envelope_dominance_rows

    for i in range(0, centres.size, chunk):
        seg = _segments(env, fs_e, centres[i : i + chunk], n_win, None if g is None else g[i : i + chunk])
        seg = (seg - seg.mean(axis=1, keepdims=True)) * win
        sp = np.fft.rfft(seg, n=n_fft, axis=1)[:, :nb]
        p = (sp.real**2 + sp.imag**2).astype(np.float64)
        pdb = 10.0 * np.log10(p + 1e-30 + 1e-13 * p.max(axis=1, keepdims=True))
        z = np.clip(pdb - floor_db(pdb, df) - 3.8, 0.0, 80.0)
        pk = maximum_filter1d(pdb, 2 * lobe + 1, axis=1, mode="nearest") <= pdb
        zp = np.zeros((z.shape[0], nb + 1), dtype=np.float32)
        zp[:, :nb] = maximum_filter1d(np.where(pk, np.maximum(z - ENV_DOM_LINE_DB, 0.0), 0.0), 3, axis=1)
        # per step: only where the hypothesis' own firing line stands out (a step whose firing line is absent
        # says nothing here: the envelope score charges for it, and a sub-harmonic is not favoured by
        # default); the firing line is asked to stand ENV_DOM_MARGIN_DB over a line between that stands out
        envelope_dominance_rows(zp, ib_f, ib_b, np.float32(ENV_DOM_MARGIN_DB), inv_nf, out[i : i + chunk])
    return out


def frame_scores(x, fs, *, cylinders=4, strokes=4, cand_rpm, window_s=1.0, hop_s=0.2, max_order=12.0,
                 max_frames=6000, keep: dict | None = None, g=None, prepared: dict | None = None):
    """Spectral and envelope scores per frame and candidate (see module docstring).

    Returns ``times_s, spec, env`` with ``spec``/``env`` of shape (n_frames, n_cand).

    Parameters
    ----------
    x : ndarray, shape (n,) or None
        Signal [any unit] (None when ``prepared`` is given).
    fs : float
        Sample rate [Hz].
    cylinders, strokes : int
        Engine layout: number of cylinders, strokes per cycle.
    cand_rpm : ndarray
        Candidate speeds [rpm].
    window_s, hop_s : float
        Frame window and hop [s].
    max_order : float
        Highest engine order predicted by a hypothesis [order].
    max_frames : int
        Upper bound on the number of frames.
    keep : dict, optional
        Filled with the prepared signals and the order grid (re-used by a second pass).
    g : ndarray, optional
        Per-frame rate of change of ln(rpm) [1/s] used to de-chirp the comb (run-ups).
    prepared : dict, optional
        Output of :func:`prepare` (skips the decimation).
    """
    if prepared is None:
        prepared = prepare(x, fs, window_s=window_s, hop_s=hop_s, max_frames=max_frames)
    P = prepared
    xs, fs_s, env, fs_e, starts, win, f_hi = P["xs"], P["fs_s"], P["env"], P["fs_e"], P["starts"], P["win"], P["f_hi"]
    cand_hz = np.asarray(cand_rpm, dtype=float) / 60.0
    orders, cls, between = _order_grid(cylinders, strokes, max_order)
    wl = np.asarray([SPEC_WEIGHTS[c] for c in cls])
    cl = np.asarray([SPEC_COST[c] for c in cls])
    spec = _frame_presence_scores(xs, fs_s, starts, win, cand_hz, orders, wl, between, SPEC_BETWEEN,
                                  f_lo=4.0, f_hi=f_hi, cost=cl, thirds=SPEC_THIRDS, firing_mask=cls == 0, g=g,
                                  min_in_range=SPEC_MIN_IN_RANGE, other_int_mask=cls == 1)
    # envelope: the firing frequency and its harmonics; between them (odd multiples of half the
    # firing frequency: present with a weak cylinder) a mild penalty
    fo = cylinders / (strokes / 2.0)
    l = np.arange(1, ENV_HARMONICS + 1)
    env_sc = _frame_presence_scores(env, fs_e, starts, win, cand_hz, fo * l, np.ones(l.size), fo * (l - 0.5),
                                    ENV_BETWEEN, f_lo=3.0, f_hi=0.45 * fs_e, cost=ENV_COST, thirds=ENV_THIRDS,
                                    g=g, min_in_range=ENV_MIN_IN_RANGE)
    if ENV_DOM_GAIN:
        # a hypothesis at m times the firing rate has the true events' lines between its own (m = 2..8)
        dom = _envelope_dominance(env, fs_e, starts, win, cand_hz * fo, g=g)
        if g is not None:
            # a fast ramp smears the envelope lines over the fractions of the step (20-40 %/s: 20-40 Hz of a
            # 100 Hz firing line in 1 s), de-chirped or not: the comparison is left to the steady frames
            dom[np.abs(np.asarray(g, dtype=float)) > FAST_RATE] = 0.0
        env_sc += np.float32(ENV_DOM_GAIN / 10.0) * np.clip(dom, -ENV_DOM_CAP_DB, 0.0)
    if keep is not None:
        keep.update(P, orders=orders, wl=wl)
    return P["times"], spec, env_sc


def prepare(x, fs, *, window_s=1.0, hop_s=0.2, max_frames=6000) -> dict:
    """Decimated signal (orders up to 1 kHz), mid-band envelope and the frame grid."""
    x = np.asarray(x)
    if fs > 8000.0:
        q0 = int(fs // 4000)
        x = _stream_decimate(x, fs, q0)
        fs = fs / q0
    dur = x.size / fs
    if dur < 0.5 * window_s or x.size < 64:
        raise ParameterError(f"signal of {dur:.3g} s is too short to estimate the speed (needs {0.5 * window_s:.3g} s)")
    win = min(window_s, dur)
    hop_s = max(hop_s, (dur - win) / max(1, max_frames - 1))
    n_fr = int(math.floor((dur - win) / hop_s + 1e-9)) + 1
    starts = np.arange(n_fr) * hop_s
    env, fs_e = _envelope(x, fs)
    f_hi = min(900.0, 0.45 * fs)
    q1 = max(1, int(fs // 2000.0))
    xs = _stream_decimate(x, fs, q1)
    fs_s = fs / q1
    return {"xs": xs, "fs_s": fs_s, "env": env, "fs_e": fs_e, "starts": starts, "times": starts + win / 2,
            "win": win, "f_hi": min(f_hi, 0.45 * fs_s)}


def log_rate(rpm: np.ndarray, hop_s: float, span_s: float = 0.5) -> np.ndarray:
    """d ln(rpm)/dt [1/s] per frame, over +-``span_s`` (one-sided at the ends)."""
    n = rpm.size
    k = max(1, int(round(span_s / hop_s)))
    lr = np.log(np.asarray(rpm, dtype=float))
    lo_i, hi_i = np.clip(np.arange(n) - k, 0, n - 1), np.clip(np.arange(n) + k, 0, n - 1)
    return (lr[hi_i] - lr[lo_i]) / np.maximum((hi_i - lo_i) * hop_s, 1e-9)


def refine_track(xs, fs_s, starts, win, rpm0, orders, weights, f_hi, *, f_lo=4.0, span=0.03, step=0.0005,
                 chunk=32, frames=None, explained: np.ndarray | None = None):
    """Refine a coarse speed per frame by the order comb on the un-dilated prominence [dB].

    With ``explained`` (an array of one value per frame) it is filled with the share of the
    prominent lines (peaks > :data:`EXPLAINED_MIN_DB` over the floor, weighted by their
    prominence) below ``EXPLAINED_MAX_ORDER`` orders that sit on an order of the refined speed:
    the lines of an engine are nearly all its orders, a machine rig's spectrum also holds
    bearing, mesh and electrical lines that no engine order explains.

    For each frame the speed ratio ``r`` in ``1 +- span`` (steps of ``step``) maximising the
    weighted sum of the line prominence at every predicted order is taken, parabolic between steps.
    The orders taking part are those with a line (> 10 dB over the local floor on the 2x
    zero-padded spectrum) within 1 % of the start value; each reads the spectral peaks, located
    by parabolic interpolation and spread by a Gaussian of :data:`REFINE_SIGMA` (a Welsch-type
    robust fit of the peak frequencies), not the main lobe of the window: a line within a lobe
    width of an order but off it then does not pull the speed (docs/physics.md#tacholess-speed).
    Each frame is first resampled at uniform crank angle of the local speed ramp of the
    coarse track (no smearing of the high orders in a run-up).
    """
    r = 1.0 + np.arange(-span, span + step / 2, step)
    ostep = float(orders[0])
    out = np.asarray(rpm0, dtype=float).copy()
    n = out.size
    hop = float(starts[1] - starts[0]) if n > 1 else 1.0
    g_all = log_rate(out, hop)
    n_win = max(16, int(round(win * fs_s)))
    n_fft = 1 << int(math.ceil(math.log2(2 * n_win)))
    df = fs_s / n_fft
    nb = min(n_fft // 2 + 1, int(f_hi / df) + 3)
    win_f = np.hanning(n_win + 2)[1:-1].astype(np.float32)
    ii = np.arange(n) if frames is None else np.asarray(frames)
    for a in range(0, ii.size, chunk):
        jj = ii[a : a + chunk]
        tc = starts[jj] + 0.5 * win
        seg = _segments(xs, fs_s, tc, n_win, g_all[jj])
        seg = (seg - seg.mean(axis=1, keepdims=True)) * win_f
        sp = np.fft.rfft(seg, n=n_fft, axis=1)[:, :nb]
        p = sp.real**2 + sp.imag**2
        pdb = 10.0 * np.log10(p + 1e-30 + 1e-13 * p.max(axis=1, keepdims=True))
        fl = floor_db(pdb, df)
        z = np.clip(pdb - fl - 3.8, 0.0, 80.0)
        f = out[jj, None, None] / 60.0 * orders[None, :, None] * r[None, None, :]
        ok = (f >= f_lo) & (f <= f_hi)
        # a position only looks for its own line: within 0.4 order steps of it (not its neighbours)
        own = np.abs(r - 1.0)[None, None, :] < 0.4 * ostep / orders[None, :, None]
        # only the orders that show a line (> 10 dB over the floor, linear interpolation) within 1 % of the start
        near = np.abs(r - 1.0) <= 0.01
        b = np.clip(f[:, :, near] / df, 0, nb - 2)
        i0 = b.astype(np.int64)
        fr = b - i0
        rows = np.arange(jj.size)[:, None, None]
        vn = np.where((ok & own)[:, :, near], z[rows, i0] * (1 - fr) + z[rows, i0 + 1] * fr, 0.0)
        line = vn.max(axis=2, keepdims=True) > 10.0
        # the score reads each line where its peak is, not through the window's main lobe (+-2/T wide): a line
        # within a lobe of a predicted order but off it (rattle alone: the sidebands of the impact train's slow
        # modulation, 0.3-1.5 Hz from the half and odd orders) does not pull the speed
        v = _peak_kernel(pdb, z, df, f, n_win / fs_s, ok & own & line)
        sc = np.sum(v * weights[None, :, None].astype(np.float32), axis=1)  # (frames, n_r)
        k = np.argmax(sc, axis=1)
        kk = np.clip(k, 1, r.size - 2)
        rr = np.arange(jj.size)
        s0, s1, s2 = sc[rr, kk - 1], sc[rr, kk], sc[rr, kk + 1]
        d = parabolic_offset(s0, s1, s2)
        out[jj] = out[jj] * (r[kk] + d * step)
        if explained is not None:
            explained[jj] = _explained_share(pdb, z, df, out[jj] / 60.0, ostep, n_fft / n_win, f_lo, f_hi)
    return out


def _peak_kernel(pdb: np.ndarray, z: np.ndarray, df: float, f: np.ndarray, win_s: float,
                 need: np.ndarray) -> np.ndarray:
    """Line prominence [dB] seen at the frequencies ``f`` (frames, ...) through the spectral peaks.

    Each local maximum of ``pdb`` is located by parabolic interpolation (its frequency and its
    prominence ``z``) and spread by a Gaussian of ``sigma = hypot(a / win_s, b * f)``
    (:data:`REFINE_SIGMA` = (a, b)); a position reads the peaks at and next above its bin.  Only the
    positions where ``need`` (same shape as ``f``) is true are evaluated (0 elsewhere).
    """
    a_s, b_s = REFINE_SIGMA
    n_fr, nb = pdb.shape
    out = np.zeros(f.shape, dtype=np.float32)
    c = pdb[:, 1:-1]
    fi, bi = np.nonzero((c > pdb[:, :-2]) & (c >= pdb[:, 2:]) & (z[:, 1:-1] > 0.0))
    if fi.size == 0:
        return out
    bi = bi + 1
    y0, y1, y2 = pdb[fi, bi - 1], pdb[fi, bi], pdb[fi, bi + 1]
    dl = parabolic_offset(y0, y1, y2)
    fp = ((bi + dl) * df).astype(np.float32)
    zp = (z[fi, bi] - 0.25 * (y0 - y2) * dl).astype(np.float32)  # the parabola's top
    inv = (1.0 / np.hypot(a_s / win_s, b_s * fp)).astype(np.float32)
    # per frame and bin: the last peak at or below the bin (peaks are row-major, so j + 1 is the next one)
    last = np.full((n_fr, nb), -1, dtype=np.int64)
    last[fi, bi] = np.arange(fi.size)
    last = np.maximum.accumulate(last, axis=1)
    idx = np.nonzero(need)
    row = idx[0]
    fq = f[idx].astype(np.float32)
    jb = last[row, np.clip((fq / df).astype(np.int64), 0, nb - 1)]
    val = np.zeros(fq.size, dtype=np.float32)
    for j in (jb, jb + 1):
        jc = np.clip(j, 0, fi.size - 1)
        ok = (j >= 0) & (j < fi.size) & (fi[jc] == row)
        u = (fq - fp[jc]) * inv[jc]
        val += np.where(ok, zp[jc] * np.exp(-0.5 * u * u), np.float32(0.0))
    out[idx] = val
    return out


def _explained_share(pdb, z, df, h_hz, ostep, pad, f_lo, f_hi):
    """Per frame: prominence-weighted share of the spectral peaks that lie on an order of ``h_hz``."""
    from scipy.ndimage import maximum_filter1d

    lobe = int(math.ceil(2.0 * pad)) + 1
    pk = (maximum_filter1d(pdb, 2 * lobe + 1, axis=1, mode="nearest") <= pdb) & (z > EXPLAINED_MIN_DB)
    f = np.arange(z.shape[1]) * df
    band = (f[None, :] >= f_lo) & (f[None, :] <= np.minimum(f_hi, EXPLAINED_MAX_ORDER * h_hz)[:, None])
    sel = pk & band
    o = f[None, :] / (ostep * h_hz[:, None])
    tol = (1.5 * df + 0.01 * f[None, :]) / (ostep * h_hz[:, None])
    on = np.abs(o - np.round(o)) <= np.minimum(tol, 0.25)
    w = np.where(sel, z, 0.0)
    tot = w.sum(axis=1)
    return np.where(tot > 0, (w * on).sum(axis=1) / np.maximum(tot, 1e-12), 0.5)


def relative_rate(xs: np.ndarray, fs: float, times_s: np.ndarray, *, win_s: float = 0.25, hop_s: float = 0.05,
                  f_lo: float = 20.0, f_hi: float = 900.0, step: float = 0.004, max_rate: float = 1.5,
                  span_s: float = 0.6, max_frames: int = 600) -> np.ndarray:
    """Relative speed change ``d ln(rpm)/dt`` [1/s] at ``times_s``, before any speed is known.

    A speed change moves every order line by the same factor, i.e. shifts the spectrum on a
    log-frequency axis by the same amount whatever the order (and whatever the hypothesis).
    Short frames (``win_s``) have their line prominence (dB over the local floor) resampled on
    a log-frequency grid (``step`` relative), consecutive frames are cross-correlated over lags up
    to ``max_rate`` [1/s], the correlations averaged over ``span_s`` and the best lag refined
    parabolically.  Used to de-chirp the first scoring pass of fast ramps, where the lines of a
    1 s frame smear over tens of per cent (the antberg clips ramp at 20-40 %/s).

    Parameters
    ----------
    xs : ndarray
        Signal at the scoring rate (about 2 kHz) [any unit].
    fs : float
        Its sample rate [Hz].
    times_s : ndarray
        Times where the rate is wanted [s].
    win_s, hop_s : float
        Short frame length and hop [s].
    f_lo, f_hi : float
        Band of the log-frequency spectrum [Hz].
    step : float
        Relative spacing of the log-frequency grid.
    max_rate : float
        Largest rate searched [1/s].
    span_s : float
        Averaging span of the correlations [s].
    max_frames : int
        Upper bound on the frame pairs (on long signals the pairs are spaced wider; the two
        frames of a pair stay ``hop_s`` apart).

    Returns
    -------
    ndarray
        ``d ln(rpm)/dt`` [1/s] per entry of ``times_s``.
    """
    from scipy.ndimage import uniform_filter1d

    n_win = max(16, int(round(win_s * fs)))
    dur = xs.size / fs
    if dur < 2 * win_s:
        return np.zeros(np.asarray(times_s).size)
    # frame pairs hop_s apart; on long signals the pairs are spaced wider (at most max_frames of them)
    # but each pair stays hop_s apart, so the lag range and the rate resolution do not change
    hop_c = max(hop_s, (dur - win_s - hop_s) / max(1, max_frames - 1))
    consecutive = hop_c <= hop_s * (1 + 1e-9)
    n_fft = 1 << int(math.ceil(math.log2(4 * n_win)))
    df = fs / n_fft
    f_hi = min(f_hi, 0.45 * fs)
    t0 = np.arange(0.5 * win_s, dur - 0.5 * win_s - (0.0 if consecutive else hop_s) + 1e-9, hop_c)
    lf = np.exp(np.arange(math.log(f_lo), math.log(f_hi), step))
    pos = lf / df
    i0 = pos.astype(np.int64)
    a = (pos - i0).astype(np.float32)
    nb = int(i0.max()) + 2
    win = np.hanning(n_win).astype(np.float32)

    def logf_prominence(tc):
        zl = np.empty((tc.size, lf.size), dtype=np.float32)
        for c in range(0, tc.size, 256):
            seg = _segments(xs, fs, tc[c : c + 256], n_win, None)
            seg = (seg - seg.mean(axis=1, keepdims=True)) * win
            sp = np.fft.rfft(seg, n=n_fft, axis=1)[:, :nb]
            p = sp.real**2 + sp.imag**2
            pdb = 10.0 * np.log10(p + 1e-30 + 1e-13 * p.max(axis=1, keepdims=True))
            z = np.clip(pdb - floor_db(pdb, df) - 3.8, 0.0, 30.0)
            zl[c : c + 256] = z[:, i0] * (1 - a) + z[:, i0 + 1] * a
        return zl - zl.mean(axis=1, keepdims=True)

    za = logf_prominence(t0)
    if consecutive:
        za, zb, tm = za[:-1], za[1:], 0.5 * (t0[:-1] + t0[1:])
    else:
        zb, tm = logf_prominence(t0 + hop_s), t0 + 0.5 * hop_s
    L = max(1, int(math.ceil(max_rate * hop_s / step)))
    lags = np.arange(-L, L + 1)
    m = lf.size
    # cross-correlation of the two frames of each pair at every lag at once (FFT along the
    # log-frequency axis, zero-padded: no wrap-around), normalised by the frames' energies
    n_c = 1 << int(math.ceil(math.log2(m + L + 1)))
    cc = np.fft.irfft(np.fft.rfft(zb, n=n_c, axis=1) * np.conj(np.fft.rfft(za, n=n_c, axis=1)), n=n_c, axis=1)
    e_a, e_b = np.sum(za * za, axis=1), np.sum(zb * zb, axis=1)  # cc[:, l] = sum_k za[k] zb[k + l]
    C = (cc[:, lags % n_c] / np.sqrt(e_a * e_b + 1e-12)[:, None]).astype(np.float32)
    C = uniform_filter1d(C, max(1, int(round(span_s / hop_c))), axis=0, mode="nearest")
    j = np.clip(np.argmax(C, axis=1), 1, lags.size - 2)
    r = np.arange(j.size)
    s0, s1, s2 = C[r, j - 1], C[r, j], C[r, j + 1]
    d = parabolic_offset(s0, s1, s2)
    g = (lags[j] + d) * step / hop_s
    return np.interp(np.asarray(times_s, dtype=float), tm, g)


def _viterbi(score: np.ndarray, max_step: int, penalty: float) -> np.ndarray:
    # O(states) per frame (distance transform); the same path as the banded scan viterbi_path
    # (tests/test_rpm.py), 14x faster on a 2 min track
    from ._kernels import viterbi_path_dt

    return viterbi_path_dt(np.ascontiguousarray(score, dtype=np.float32), int(max_step), float(penalty))


def _viterbi_drift(score: np.ndarray, max_step: int, penalty: float, drift_steps: np.ndarray | None) -> np.ndarray:
    """:func:`_viterbi` whose step cost is centred on the measured drift, not on a constant speed.

    ``drift_steps[i]`` (grid steps, length ``n - 1``) is the move from frame ``i`` to ``i + 1`` that the
    hypothesis-free relative rate (:func:`relative_rate`) measures: every order line, hence every
    hypothesis, moves by that factor.  A move of ``d`` states then costs ``penalty * (d - drift)**2``
    (the cumulative drift rounded to whole states, at most half a grid step off).  Done by shifting each
    frame's row by its cumulative drift, decoding with the plain kernel and shifting the path back."""
    n, m = score.shape
    if drift_steps is None or n < 2:
        return _viterbi(score, max_step, penalty)
    S = np.round(np.concatenate([[0.0], np.cumsum(np.asarray(drift_steps, dtype=float))])).astype(np.int64)
    if not np.any(S):
        return _viterbi(score, max_step, penalty)
    off = S.max() - S  # frame i's state j sits at column off[i] + j
    width = m + int(S.max() - S.min())
    low = np.float32(np.min(score) - 1e3)  # never entered while any real state is in reach
    W = np.full((n, width), low, dtype=np.float32)
    cols = off[:, None] + np.arange(m)[None, :]
    W[np.arange(n)[:, None], cols] = score
    p = _viterbi(W, max_step, penalty) - off
    return np.clip(p, 0, m - 1)


def _calibrated(margin: np.ndarray, spec: np.ndarray, env: np.ndarray, explained: np.ndarray) -> np.ndarray:
    """P(frame within 5 %) from the margin, the spectral and envelope evidence and the explained
    line share along the path."""
    z = (CALIB["a_margin"] * margin + CALIB["a_spec"] * spec + CALIB["a_env"] * env
         + CALIB.get("a_expl", 0.0) * explained + CALIB["b"])
    return 1.0 / (1.0 + np.exp(-np.clip(z, -50, 50)))


def _along_path(a: np.ndarray, path: np.ndarray, smooth_frames: int) -> np.ndarray:
    from scipy.ndimage import uniform_filter1d

    v = a[np.arange(path.size), path].astype(float)
    return uniform_filter1d(v, smooth_frames, mode="nearest") if smooth_frames > 1 else v


def path_margins(total: np.ndarray, path: np.ndarray, grid_step: float, smooth_frames: int,
                 away: float = 0.05, max_ratio: float = 3.5, chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Score at the path and margin to the best hypothesis more than ``away`` off it, per frame.

    Both are averaged over ``smooth_frames`` frames along the path (scores aligned by
    their ratio to the path speed), so that steady evidence accumulates.
    """
    from scipy.ndimage import uniform_filter1d

    n, m = total.shape
    dmax = int(math.ceil(math.log(max_ratio) / math.log1p(grid_step)))
    d = np.arange(-dmax, dmax + 1)
    near = int(math.ceil(math.log1p(away) / math.log1p(grid_step)))
    far = np.abs(d) > near
    s0 = np.empty(n, dtype=np.float32)
    comp = np.empty(n, dtype=np.float32)
    # in blocks of frames with a halo of smooth_frames on each side (the running mean of the interior
    # is then exactly the whole-track one): (frames x 2 dmax) arrays of one block only
    halo = smooth_frames if smooth_frames > 1 else 0
    for a in range(0, n, chunk):
        b = min(n, a + chunk)
        lo, hi = max(0, a - halo), min(n, b + halo)
        cols = path[lo:hi, None] + d[None, :]
        ok = (cols >= 0) & (cols < m)
        A = np.where(ok, total[np.arange(lo, hi)[:, None], np.clip(cols, 0, m - 1)], np.nan).astype(np.float32)
        if smooth_frames > 1:
            fill = np.where(np.isnan(A), -1.0, A)
            A = np.where(ok, uniform_filter1d(fill, smooth_frames, axis=0, mode="nearest"), np.nan)
        A = A[a - lo : b - lo]
        s0[a:b] = A[:, dmax]
        c = np.nanmax(np.where(far[None, :], A, np.nan), axis=1)
        comp[a:b] = np.where(np.isfinite(c), c, -1.0)
    return s0.astype(float), (s0 - comp).astype(float)


def estimate_speed(
    x: np.ndarray,
    fs: float,
    *,
    cylinders: int = 4,
    strokes: int = 4,
    rpm_range: tuple[float, float] | None = None,
    search_range: tuple[float, float] | None = None,
    hop_s: float | None = None,
    window_s: float = 1.0,
    max_order: float = 12.0,
    grid_step: float = 0.003,
    max_rate_per_s: float = 0.6,
    max_frames: int = 3000,
    smooth_frames: int = 5,
    return_scores: bool = False,
):
    """Estimate the engine speed from sound or vibration alone (see module docstring).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Signal [any unit], any rate (above 8 kHz it is decimated here).
    fs : float
        Sample rate [Hz].
    cylinders, strokes : int
        Engine layout (the caller decides: flags, config, else 4/4).
    rpm_range : (float, float), optional
        Known speed range [rpm] (``--rpm-range A:B``): the search is limited to it and
        the prior is flat inside it.
    search_range : (float, float), optional
        Search range [rpm] with the plausible-speed prior kept (legacy ``min_rpm``/``max_rpm``);
        default :data:`DEFAULT_RPM_RANGE`.
    hop_s, window_s : float
        Frame hop and window [s].  Default hop: :data:`HOP_S` (0.2 s) up to :data:`LONG_SIGNAL_S`
        (60 s), :data:`HOP_LONG_S` (0.4 s) beyond, where the 1 s frames still overlap by 60 %
        (synthetic 2 min idles, steady runs and ramps: median error 0.25 % against 0.22 %, frames
        within 5 % 100 % against 98.5 %, the same reliable flags, 41 % less time); and raised for
        very long signals so that there are at most ``max_frames`` frames.
    max_order : float
        Highest engine order predicted by a hypothesis [order].
    grid_step : float
        Relative spacing of the candidate speeds.
    max_rate_per_s : float
        Relative speed change per second the tracker follows freely.
    max_frames : int
        Upper bound on the number of frames.
    smooth_frames : int
        Median filter (frames) on the refined track.
    return_scores : bool
        Also return a dict of the intermediate arrays (for calibration and tests).

    Returns
    -------
    SpeedEstimate (and the dict when ``return_scores``)
    """
    if strokes not in (2, 4):
        raise ParameterError(f"strokes={strokes} must be 4 or 2")
    if cylinders < 1:
        raise ParameterError(f"cylinders={cylinders} must be >= 1")
    if rpm_range is not None:
        lo, hi = (float(v) for v in rpm_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ParameterError(f"rpm_range={rpm_range} must be (A, B) with 0 < A < B [rpm]")
        prior_range = (lo, hi)
    else:
        lo, hi = search_range if search_range is not None else DEFAULT_RPM_RANGE
        if not (0 < lo < hi):
            raise ParameterError(f"min_rpm={lo} must be > 0 and below max_rpm={hi}")
        prior_range = None
    # a narrow range still gets a few grid points
    n_c = max(3, int(math.floor(math.log(hi / lo) / math.log1p(grid_step))) + 1)
    cand = lo * (1 + grid_step) ** np.arange(n_c)
    cand = cand[cand <= hi * (1 + 1e-9)] if cand.size > 3 else np.geomspace(lo, hi, 3)
    def run(held, g0):
        # the prepared signals are handed over in a list and dropped here once refined (1 h: ~45 MB)
        kept = held.pop()
        kept_times = kept["times"]
        g0 = np.where(np.abs(g0) > DECHIRP_MIN_RATE, g0, 0.0)
        times, spec, env = frame_scores(None, fs, cylinders=cylinders, strokes=strokes, cand_rpm=cand,
                                        max_order=max_order, keep=kept, prepared=kept,
                                        g=g0 if np.percentile(np.abs(g0), 90) > DECHIRP_MIN_RATE else None)
        hop_eff = float(times[1] - times[0]) if times.size > 1 else hop_s
        prior = log_prior(cand, prior_range).astype(np.float32)[None, :]
        step_per_frame = max(1, int(math.ceil(math.log1p(max_rate_per_s * hop_eff) / math.log1p(grid_step))))
        # a step of 1 % between frames costs 0.01 score units (quadratic): the path does not chase
        # frame-to-frame noise of the scores, and still follows 10-20 %/s run-ups at small cost
        # (per 0.1 s of hop: the cost of a steady ramp does not depend on the hop)
        penalty = PENALTY_PER_PERCENT * (math.log1p(grid_step) / math.log(1.01)) ** 2 * (0.1 / hop_eff)

        # the step cost is centred on the measured line drift (every order, every hypothesis, moves with it):
        # centred on a constant speed it charged a ramp's true path ~0.15 per frame at 30 %/s, and a flat path
        # through the smeared lines of a fast ramp won (antberg audio_test_49 at 16 kHz: 779 rpm for ~3200)
        drift = None
        if DRIFT_CENTRED and times.size > 1:
            gm = np.interp(times, kept_times, g0)
            drift = 0.5 * (gm[1:] + gm[:-1]) * np.diff(times) / math.log1p(grid_step)

        def best_path(total):
            if total.shape[0] <= 1:
                return np.argmax(total, axis=1)
            return _viterbi_drift(total, 3 * step_per_frame, penalty, drift)

        total = spec + np.float32(ENV_GAIN) * env + prior
        path = best_path(total)
        # second pass where the speed changes: frames resampled along the relative speed ramp of the
        # first path (the same for every hypothesis), so that the lines of a run-up do not smear
        g = log_rate(cand[path], hop_eff, span_s=1.0)
        from scipy.ndimage import uniform_filter1d

        g = uniform_filter1d(g, max(1, int(round(1.0 / hop_eff))), mode="nearest")
        if np.percentile(np.abs(g), 90) > DECHIRP_MIN_RATE:
            g = np.where(np.abs(g) > DECHIRP_MIN_RATE / 2, g, 0.0)
            del spec, env, total  # the first pass's scores are not needed any more
            _, spec, env = frame_scores(None, fs, cylinders=cylinders, strokes=strokes, cand_rpm=cand,
                                        max_order=max_order, prepared=kept, g=g)
            total = spec + np.float32(ENV_GAIN) * env + prior
            path = best_path(total)
        rows = np.arange(total.shape[0])
        if cand.size >= 3:
            j = np.clip(path, 1, cand.size - 2)
            s0, s1, s2 = (total[rows, k].astype(float) for k in (j - 1, j, j + 1))
            delta = parabolic_offset(s0, s1, s2) + (j - path)
            rpm = cand[0] * (1 + grid_step) ** (path + delta) if prior_range is None or cand.size > 3 else cand[path]
        else:
            rpm = cand[path]
        rpm = refine_track(kept["xs"], kept["fs_s"], kept["starts"], kept["win"], rpm, kept["orders"], kept["wl"],
                           kept["f_hi"], span=0.05, explained=(expl := np.full(rpm.size, 0.5)))
        fast = np.flatnonzero(np.abs(log_rate(rpm, hop_eff)) > 0.03)
        if fast.size:  # a second pass where the speed changes fast (it starts nearer)
            rpm = refine_track(kept["xs"], kept["fs_s"], kept["starts"], kept["win"], rpm, kept["orders"], kept["wl"],
                               kept["f_hi"], span=0.015, frames=fast)
        kept_win = kept["win"]
        del kept
        rpm = np.clip(rpm, lo, hi)
        if rpm.size >= smooth_frames >= 3:
            from scipy.ndimage import median_filter

            rpm = median_filter(rpm, size=smooth_frames, mode="nearest")
        sm = max(1, int(round(2.0 / hop_eff)) | 1)
        s_path, margin = path_margins(total, path, grid_step, sm)
        sp_path, ev_path = _along_path(spec, path, sm), _along_path(env, path, sm)
        from scipy.ndimage import uniform_filter1d as _uf

        ex_path = _uf(expl, sm, mode="nearest") if sm > 1 else expl
        conf = _calibrated(margin, sp_path, ev_path, ex_path)
        track_conf = float(np.median(conf))
        reliable = bool(track_conf >= RELIABLE_CONFIDENCE)
        details = {
            "method": "order-structure hypothesis test + envelope periodicity, prior, Viterbi",
            "track_confidence": track_conf,
            "median_margin": float(np.median(margin)),
            "median_score": float(np.median(s_path)),
            "median_spectral_score": float(np.median(sp_path)),
            "median_envelope_score": float(np.median(ev_path)),
            "median_explained_share": float(np.median(ex_path)),
            "rpm_range": [float(lo), float(hi)],
            "prior": "flat in rpm_range" if prior_range is not None else
                     f"road engines: flat {PRIOR_CORE[0]:g}-{PRIOR_CORE[1]:g} rpm",
        }
        details["window_s"] = float(kept_win)
        tr = SpeedEstimate(times, rpm, conf, reliable, int(cylinders), int(strokes), (float(lo), float(hi)), details)
        if not return_scores:
            return tr, None
        return tr, {"cand": cand, "spec": spec, "env": env, "total": total, "path": path, "margin": margin,
                    "score": s_path, "spec_path": sp_path, "env_path": ev_path, "expl_path": ex_path}

    if hop_s is None:
        hop_s = HOP_S if np.asarray(x).size / fs <= LONG_SIGNAL_S else HOP_LONG_S
    kept = prepare(x, fs, window_s=window_s, hop_s=hop_s, max_frames=max_frames)
    # relative speed change before any hypothesis (log-frequency shift of the lines): a fast ramp
    # is de-chirped already in the first pass, else its lines smear over the 1 s frame
    g0 = relative_rate(kept["xs"], kept["fs_s"], kept["times"])
    fast_signal = bool(np.median(np.abs(g0)) > FAST_RATE and kept["win"] > FAST_WINDOW_S)
    held = [kept]
    del kept
    tr, sc = run(held, g0)
    if fast_signal:
        # a signal that ramps fast most of the time (tens of %/s): also scored on shorter frames, whose
        # resolution still separates the half orders of the speeds such ramps reach (> 1200 rpm) and
        # which do not smear where the ramp curves; the more confident track is kept
        k2 = prepare(x, fs, window_s=FAST_WINDOW_S, hop_s=min(hop_s, FAST_WINDOW_S / 2), max_frames=max_frames)
        g2 = relative_rate(k2["xs"], k2["fs_s"], k2["times"])
        held = [k2]
        del k2
        tr2, sc2 = run(held, g2)
        if tr2.details["track_confidence"] > tr.details["track_confidence"]:
            tr, sc = tr2, sc2
    return (tr, sc) if return_scores else tr
