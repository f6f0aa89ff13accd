"""Streaming helpers: filters with carried state, decimation, running moments.

A long file is read once in blocks; these objects keep what has to survive a
block boundary, so the result does not depend on the block size.
"""

from __future__ import annotations

import math
import sys
import threading

import numpy as np

__all__ = ["StreamFilter", "StreamFIR", "Decimator", "Moments", "decimation_factor", "release_free_memory",
           "limit_heap_retention"]


def decimation_factor(fs: float, target_hz: float = 4000.0) -> int:
    """Integer factor q so that fs/q is close to, and not below, ``target_hz``."""
    return max(1, int(math.floor(fs / target_hz)))


class StreamFilter:
    """An SOS filter applied block after block (state carried)."""

    def __init__(self, sos: np.ndarray):
        from scipy.signal import sosfilt_zi

        self.sos = np.asarray(sos, dtype=float)
        self._zi0 = sosfilt_zi(self.sos)
        self.zi: np.ndarray | None = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        from scipy.signal import sosfilt

        if self.zi is None:
            self.zi = self._zi0 * 0.0  # start from rest: the signal is taken as zero before t = 0
        y, self.zi = sosfilt(self.sos, x, zi=self.zi)
        return y


class StreamFIR:
    """An FIR filter applied block after block (overlap-save with the last ``len(h) - 1`` inputs carried;
    FFT convolution, :func:`scipy.signal.oaconvolve`, so a 200-tap filter costs little more than a short one)."""

    def __init__(self, h: np.ndarray):
        self.h = np.asarray(h, dtype=float)
        self._tail = np.zeros(self.h.size - 1)  # the signal is taken as zero before t = 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        from scipy.signal import oaconvolve

        if self.h.size == 1 or np.size(x) == 0:
            return np.asarray(x, dtype=float) * self.h[0]
        xx = np.concatenate((self._tail, np.asarray(x, dtype=float)))
        self._tail = xx[xx.size - self._tail.size:]
        return oaconvolve(xx, self.h, mode="valid")


class Decimator:
    """Anti-aliased integer decimation in blocks (8th-order Butterworth at 0.8 of the new Nyquist)."""

    def __init__(self, fs: float, q: int):
        from scipy.signal import butter

        self.q = int(q)
        self.fs_out = fs / self.q
        self._filt = StreamFilter(butter(8, 0.8 / self.q, output="sos")) if self.q > 1 else None
        self._phase = 0  # index in the next block of the next kept sample

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.q == 1:
            return x.copy()
        y = self._filt(x)
        out = y[self._phase :: self.q]
        n = x.size
        self._phase = (self._phase - n) % self.q
        return out


_LOCAL = threading.local()


def _scratch(n: int) -> np.ndarray:
    """A (3, n) float64 scratch array of this thread, reused while n stays the same."""
    buf = getattr(_LOCAL, "buf", None)
    if buf is None or buf.shape[1] != n:
        buf = _LOCAL.buf = np.empty((3, n))
    return buf


class Moments:
    """Running sums for mean, RMS, kurtosis and peak of a signal (shifted to limit cancellation)."""

    def __init__(self) -> None:
        self.n = 0
        self.shift: float | None = None
        self.s1 = self.s2 = self.s3 = self.s4 = 0.0
        self.peak = 0.0

    def update(self, x: np.ndarray) -> None:
        if x.size == 0:
            return
        if self.shift is None:
            self.shift = float(np.mean(x))
        # the same sums as sum(d), sum(d^2), sum(d^3), sum(d^4), max|x|, with the temporaries in
        # three reused buffers (blocks of one size follow each other; no page faults per block)
        x = np.asarray(x, dtype=float)
        buf = _scratch(x.size)
        d = np.subtract(x, self.shift, out=buf[0])
        d2 = np.multiply(d, d, out=buf[1])
        t = buf[2]
        self.n += x.size
        self.s1 += float(np.sum(d))
        self.s2 += float(np.sum(d2))
        self.s3 += float(np.sum(np.multiply(d2, d, out=t)))
        self.s4 += float(np.sum(np.multiply(d2, d2, out=t)))
        self.peak = max(self.peak, float(np.max(x)), -float(np.min(x)))

    @property
    def mean(self) -> float:
        return (self.shift or 0.0) + self.s1 / self.n if self.n else 0.0

    @property
    def mean_square(self) -> float:
        """Mean of x^2 (about zero, not about the mean)."""
        if not self.n:
            return 0.0
        c = self.shift or 0.0
        m1 = self.s1 / self.n
        return self.s2 / self.n + 2 * c * m1 + c * c

    @property
    def variance(self) -> float:
        if not self.n:
            return 0.0
        m1 = self.s1 / self.n
        return max(self.s2 / self.n - m1 * m1, 0.0)

    @property
    def kurtosis(self) -> float:
        """Pearson kurtosis E[(x-mu)^4]/sigma^4 (3 for Gaussian noise, 1.5 for a sine)."""
        var = self.variance
        if not self.n or var <= 0:
            return float("nan")
        m1 = self.s1 / self.n
        m2, m3, m4 = self.s2 / self.n, self.s3 / self.n, self.s4 / self.n
        c4 = m4 - 4 * m1 * m3 + 6 * m1 * m1 * m2 - 3 * m1**4
        return c4 / (var * var)

    @property
    def crest_factor(self) -> float:
        """Peak over RMS (about zero); sqrt(2) for a sine."""
        ms = self.mean_square
        return self.peak / math.sqrt(ms) if ms > 0 else float("nan")


class Buffer:
    """An append-only 1-D array, preallocated to the expected length (grows by doubling if needed).

    Collecting blocks this way avoids the transient copy of ``np.concatenate`` over a list of parts.
    """

    def __init__(self, n_expected: int, dtype=np.float32):
        self._a = np.empty(max(int(n_expected), 16), dtype=dtype)
        self.n = 0

    def append(self, x: np.ndarray) -> None:
        m = self.n + x.size
        if m > self._a.size:
            b = np.empty(max(m, 2 * self._a.size), dtype=self._a.dtype)
            b[: self.n] = self._a[: self.n]
            self._a = b
        self._a[self.n : m] = x
        self.n = m

    def array(self) -> np.ndarray:
        """The collected samples (a view; the buffer is not reused afterwards)."""
        return self._a[: self.n]


_TRIM = None
_MALLOPT = None
_M_MMAP_THRESHOLD = -3  # glibc mallopt parameter


def _libc():
    global _TRIM, _MALLOPT
    if _TRIM is None:
        _TRIM = _MALLOPT = False
        if sys.platform.startswith("linux"):
            try:
                import ctypes

                lib = ctypes.CDLL("libc.so.6")
                _TRIM, _MALLOPT = lib.malloc_trim, lib.mallopt
                _TRIM.argtypes = [ctypes.c_size_t]
                _MALLOPT.argtypes = [ctypes.c_int, ctypes.c_int]
            except (OSError, AttributeError):
                _TRIM = _MALLOPT = False


def limit_heap_retention(mmap_threshold: int = 4 << 20) -> None:
    """Let glibc return every freed block of ``mmap_threshold`` bytes or more to the OS at once.

    glibc raises its mmap threshold (up to 32 MB) each time a large block is freed, after which
    blocks of several MB come from the heap and stay resident when freed; on a one-hour analysis
    that retained heap, not the live data, decides the peak resident set.  A fixed threshold (and
    with it glibc's default trim threshold) keeps the resident set at the live data.  Process-wide
    and permanent; called by analyze for long recordings only.  A no-op where not glibc/Linux.
    """
    _libc()
    if _MALLOPT:
        _MALLOPT(_M_MMAP_THRESHOLD, int(mmap_threshold))


def release_free_memory() -> None:
    """Hand heap memory that earlier stages freed back to the operating system (glibc ``malloc_trim``).

    glibc keeps freed blocks below its (adaptive, up to 32 MB) mmap threshold in the heap, so after
    the speed estimator a long analysis holds some 80 MB it no longer uses (one hour at 48 kHz);
    trimming between stages makes the peak resident set that of the live data.  A no-op where the
    C library has no ``malloc_trim`` (not glibc, not Linux).
    """
    _libc()
    if _TRIM:
        _TRIM(0)
