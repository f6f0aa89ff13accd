"""Engine noise: firing-order harmonics plus combustion noise modulated by the engine cycle.

A simple, reproducible masker for the rattle, not a combustion-acoustics model:

* harmonics of the firing frequency ``f_f = cylinders rpm / 60 / (strokes / 2)`` up to
  :data:`HARMONICS_MAX_HZ`, amplitudes falling as ``1/k`` with seeded random phases;
* combustion noise: Gaussian noise band-passed to 300 Hz .. 4 kHz (2nd-order Butterworth),
  multiplied by a pulse at every firing ``env = floor + exp(kappa (cos(2 pi f_f t) - 1))``.

Each part carries half of the A-weighted power; the total is scaled to the requested A-weighted
level analytically (harmonics exactly, the noise through its filter's A-weighted power gain and
the mean square of the envelope), so the level needs no calibration pass and blocks can stream.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from ..errors import ParameterError
from ..units import P_REF, firing_frequency_hz

__all__ = ["HARMONICS_MAX_HZ", "EngineNoise", "engine_noise"]

HARMONICS_MAX_HZ = 2000.0
"""Highest firing harmonic synthesised [Hz]."""

_BAND_HZ = (300.0, 4000.0)
_KAPPA = 12.0  # width of the combustion pulse: about 1/sqrt(kappa) rad of the firing period
_FLOOR = 0.15  # envelope between firings


class EngineNoise:
    """Generator of engine noise in blocks (state carried between blocks).

    Parameters
    ----------
    speed_rpm : float
        Engine speed [rpm].
    cylinders, strokes : int
        Engine layout (firing frequency).
    fs : float
        Sample rate [Hz].
    level_dBA : float
        A-weighted level of the engine noise [dB re 20 µPa].
    seed : int
        Seed of the phases and the noise.
    t0_s : float
        Time of the first sample [s] (sets the phase of the cycle).
    """

    def __init__(self, *, speed_rpm: float, cylinders: int, strokes: int, fs: float, level_dBA: float,
                 seed: int = 0, t0_s: float = 0.0):
        from scipy import signal

        from ..levels import a_weighting_db

        if not (speed_rpm > 0 and fs > 0):
            raise ParameterError(f"engine noise needs speed_rpm={speed_rpm!r} > 0 and fs={fs!r} > 0")
        self.fs = float(fs)
        self.t0 = float(t0_s)
        self.ff = firing_frequency_hz(speed_rpm, cylinders, strokes)
        self.level_dBA = float(level_dBA)
        rng = np.random.default_rng(seed)
        kmax = max(1, int(min(HARMONICS_MAX_HZ, 0.45 * fs) // self.ff))
        self.fk = self.ff * np.arange(1, kmax + 1)
        self.ak = 1.0 / np.arange(1, kmax + 1)
        self.phk = rng.uniform(0.0, 2 * math.pi, kmax)
        self.rng = rng
        hi = min(_BAND_HZ[1], 0.45 * fs)
        self.sos = signal.butter(2, [_BAND_HZ[0], hi], btype="bandpass", fs=fs, output="sos")
        self.zi = np.zeros((self.sos.shape[0], 2))
        # A-weighted mean squares at unit scale
        ms_harm = float(np.sum(self.ak**2 / 2.0 * 10.0 ** (a_weighting_db(self.fk) / 10.0)))
        f, h = signal.sosfreqz(self.sos, worN=16384, fs=fs)
        with np.errstate(divide="ignore"):
            wa = 10.0 ** (a_weighting_db(f) / 10.0)
        gain_a = float(2.0 / fs * np.trapezoid(np.abs(h) ** 2 * wa, f))  # unit-variance white noise
        ph = np.linspace(0, 2 * math.pi, 4096, endpoint=False)
        env_ms = float(np.mean((_FLOOR + np.exp(_KAPPA * (np.cos(ph) - 1.0))) ** 2))
        ms_noise = gain_a * env_ms
        target = P_REF**2 * 10.0 ** (self.level_dBA / 10.0)
        self.g_harm = math.sqrt(0.5 * target / ms_harm)
        self.g_noise = math.sqrt(0.5 * target / ms_noise)
        self.n_done = 0

    def block(self, n: int) -> np.ndarray:
        """The next ``n`` samples of engine noise [Pa]."""
        from scipy import signal

        t = self.t0 + (self.n_done + np.arange(n)) / self.fs
        self.n_done += n
        # sum_k a_k sin(k theta + phi_k) = Im(sum_k c_k z^k), z = exp(i theta), by Horner's rule
        z = np.exp(2j * math.pi * np.mod(self.ff * t, 1.0))
        c = self.ak * np.exp(1j * self.phk)
        acc = np.full(n, c[-1], dtype=complex)
        for ck in c[-2::-1]:
            acc *= z
            acc += ck
        harm = (acc * z).imag
        noise, self.zi = signal.sosfilt(self.sos, self.rng.standard_normal(n), zi=self.zi)
        env = _FLOOR + np.exp(_KAPPA * (np.cos(2 * math.pi * self.ff * t) - 1.0))
        return self.g_harm * harm + self.g_noise * noise * env

    def blocks(self, n_total: int, block: int) -> Iterator[np.ndarray]:
        """Consecutive blocks adding up to ``n_total`` samples."""
        for b0 in range(0, n_total, block):
            yield self.block(min(block, n_total - b0))

    def describe(self) -> dict:
        """JSON-ready description."""
        return {
            "level_dBA": self.level_dBA,
            "firing_frequency_Hz": self.ff,
            "harmonics": int(self.fk.size),
            "combustion_band_Hz": list(_BAND_HZ),
        }


def engine_noise(*, speed_rpm: float, cylinders: int, strokes: int, fs: float, duration_s: float,
                 level_dBA: float, seed: int = 0, t0_s: float = 0.0) -> np.ndarray:
    """Engine noise [Pa] of ``duration_s`` seconds at the A-weighted level ``level_dBA``.

    Parameters
    ----------
    speed_rpm : float
        Engine speed [rpm].
    cylinders, strokes : int
        Engine layout.
    fs : float
        Sample rate [Hz].
    duration_s : float
        Duration [s].
    level_dBA : float
        A-weighted level [dB re 20 µPa].
    seed : int
        Seed of the phases and the noise.
    t0_s : float
        Time of the first sample [s].

    Returns
    -------
    ndarray
        Sound pressure [Pa].
    """
    if not duration_s > 0:
        raise ParameterError(f"duration_s={duration_s!r} must be > 0")
    gen = EngineNoise(speed_rpm=speed_rpm, cylinders=cylinders, strokes=strokes, fs=fs, level_dBA=level_dBA,
                      seed=seed, t0_s=t0_s)
    return gen.block(int(round(duration_s * fs)))
