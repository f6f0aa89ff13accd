"""Test and training signals with known truth (engine orders, speed, rattle impacts).

The generator is independent of :mod:`rattlediag.synthesis` (it is the
detector's own ground truth): engine orders on a known speed profile, combustion
noise bursts at every firing, optional knock (short ringing bursts at random
firings), broadband background noise and, for rattle, impact pulses at
firing-locked crank-angle phases sent through a few damped housing modes.  As a real
idle engine (docs/physics.md#engine-noise-scatter), by default each firing has its own
combustion timing, the cylinders differ (half orders) and the governor's speed wanders
(the crank, and with it the orders, the firings and the rattle, follows it).

Split used for tuning and testing the rattle classifier (see
:mod:`rattlediag.testing.training`): :func:`random_case` with seeds 0..399 is the
training set, seeds 10000..10199 the development set used while designing the
features, seeds 20000..20199 the test set, which tuning never saw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["EngineSignal", "engine_signal", "random_case", "negative_case", "firing_times", "NEGATIVE_KINDS"]


@dataclass(frozen=True, eq=False)
class EngineSignal:
    """A generated signal and its truth.

    Attributes
    ----------
    p : ndarray, shape (n,)
        Sound pressure [Pa].
    fs : float
        Sample rate [Hz].
    rpm : ndarray, shape (n,)
        True engine speed per sample [rpm].
    theta : ndarray, shape (n,)
        True crank angle [rad] (0 at t = 0, gas-exchange TDC of cylinder 1).
    orders : dict
        Order -> amplitude [Pa] of the engine harmonics.
    impact_times_s : ndarray
        Times of the rattle impacts [s] (empty without rattle).
    rattle : bool
        Whether rattle impacts were added.
    params : dict
        The generator parameters.
    rattle_p : ndarray, shape (n,) or None
        The rattle part of ``p`` alone [Pa] (None without rattle).
    firing_times_s : ndarray or None
        Times of the combustion events [s] (the firings with their timing jitter).
    cylinder_factors : ndarray or None
        Relative strength of each cylinder's firing (in firing sequence; 1 + imbalance, minus the misfire).
    """

    p: np.ndarray
    fs: float
    rpm: np.ndarray
    theta: np.ndarray
    orders: dict
    impact_times_s: np.ndarray
    rattle: bool
    params: dict = field(default_factory=dict)
    rattle_p: np.ndarray | None = None
    """The rattle part of ``p`` alone [Pa] (None without rattle)."""
    firing_times_s: np.ndarray | None = None
    cylinder_factors: np.ndarray | None = None


# (frequency [Hz], damping ratio, relative weight) of the synthetic housing: the transfer-path modes the
# detector was trained with (rattlediag 0.1 defaults), frozen here so that the generator does not follow
# changes of the physical housing model in [transfer_path]
_SYNTH_MODES = ((620.0, 0.03, 0.5), (1150.0, 0.025, 0.8), (1850.0, 0.02, 1.0), (2700.0, 0.02, 1.0),
                (3600.0, 0.018, 0.8), (4900.0, 0.015, 0.6), (6400.0, 0.015, 0.4), (7900.0, 0.012, 0.25))


def _modes_filter(impulses: np.ndarray, fs: float, modes, rng) -> np.ndarray:
    from scipy.signal import lfilter

    out = np.zeros_like(impulses)
    for f, zeta, a in modes:
        if f >= 0.45 * fs:
            continue
        w = 2 * math.pi * f / fs
        r = math.exp(-zeta * w)
        wd = w * math.sqrt(1 - zeta * zeta)
        out += a * lfilter([0.0, r * math.sin(wd)], [1.0, -2 * r * math.cos(wd), r * r], impulses)
    return out


def _wander_lag(t: np.ndarray, sd: float, band_Hz, rng) -> tuple[np.ndarray, np.ndarray]:
    """A governor's speed wander: ``eps(t)`` (relative speed deviation, 64 cosines at frequencies uniform in the
    band, long-time sd ``sd``) and its integral ``lag(t) = int_0^t eps`` [s], on a 5 ms grid interpolated to ``t``."""
    k = 64
    f = rng.uniform(band_Hz[0], band_Hz[1], k)
    ph = rng.uniform(0.0, 2 * math.pi, k)
    a = np.full(k, sd * math.sqrt(2.0 / k))
    tg = np.arange(0.0, t[-1] + 0.01, 0.005) if t.size else np.zeros(1)
    w = 2 * math.pi * f
    arg = w * tg[:, None] + ph
    eps = np.interp(t, tg, np.cos(arg) @ a)
    lag = np.interp(t, tg, (np.sin(arg) - np.sin(ph)) @ (a / w))
    return eps, lag


def firing_times(theta: np.ndarray, fs: float, fo: float, phase_rad: float) -> np.ndarray:
    """Times [s] at which ``fo * theta`` crosses ``phase_rad + 2 pi k`` (firing-locked instants).

    Parameters
    ----------
    theta : ndarray, shape (n,)
        Crank angle per sample [rad], increasing.
    fs : float
        Sample rate [Hz].
    fo : float
        Firing order [order].
    phase_rad : float
        Firing-cycle phase of the instants [rad].
    """
    u = (fo * theta - phase_rad) / (2 * math.pi)
    k = np.floor(u)
    idx = np.flatnonzero(np.diff(k) > 0)
    # linear interpolation of the crossing between samples idx and idx+1
    frac = (k[idx + 1] - u[idx]) / (u[idx + 1] - u[idx])
    return (idx + frac) / fs


def engine_signal(
    *,
    fs: float = 16000.0,
    duration_s: float = 5.0,
    rpm: float | tuple[float, float] = 800.0,
    cylinders: int = 4,
    strokes: int = 4,
    order_amplitudes_Pa: dict | None = None,
    misfire: float = 0.0,
    combustion_Pa: float = 0.05,
    knock_Pa: float = 0.0,
    knock_probability: float = 0.3,
    noise_Pa: float = 0.01,
    rattle_Pa: float = 0.0,
    rattle_sides: int = 1,
    rattle_jitter_deg: float = 8.0,
    rattle_phases_deg: tuple[float, float] = (60.0, 200.0),
    rattle_miss: float = 0.05,
    modes: tuple | None = None,
    combustion_timing_sd_deg: float = 0.7,
    cylinder_imbalance_sd: float = 0.05,
    speed_wander_sd: float = 1.0e-3,
    speed_wander_band_Hz: tuple[float, float] = (0.1, 1.0),
    seed: int = 0,
) -> EngineSignal:
    """Generate engine (and optionally rattle) sound with known truth.

    Parameters
    ----------
    fs : float
        Sample rate [Hz].
    duration_s : float
        Duration [s].
    rpm : float or (float, float)
        Constant speed, or start and end speed of a linear run-up [rpm].
    cylinders, strokes : int
        Engine layout (firing order ``cylinders / (strokes/2)``).
    order_amplitudes_Pa : dict, optional
        Engine order -> amplitude [Pa]; default firing-order harmonics 0.2, 0.1, 0.05, 0.03 Pa.
    misfire : float
        0..1: the fraction of the combustion of cylinder 1 that is missing; adds
        half orders (a pulse train with one weak pulse per cycle) to the
        harmonic part and drops that cylinder's combustion bursts.
    combustion_Pa : float
        RMS of the combustion-noise bursts (band 300-2500 Hz, one per firing) [Pa].
    knock_Pa : float
        Peak of knock bursts (a 5-7 kHz ringing, at a random fraction of firings) [Pa].
    knock_probability : float
        Fraction of firings with knock.
    noise_Pa : float
        RMS of the broadband background noise [Pa].
    rattle_Pa : float
        Peak of a typical rattle impact response [Pa]; 0 for no rattle.
    rattle_sides : {1, 2}
        Impacts per firing period (single- or double-sided rattle).
    rattle_jitter_deg : float
        Scatter of the impact phase [firing-cycle degrees].
    rattle_phases_deg : (float, float)
        Phases of the drive and back impacts in the firing cycle [deg].
    rattle_miss : float
        Probability that an impact is missing (a fraction 0..1).
    modes : tuple of (f_Hz, damping_ratio, weight), optional
        Housing modes; default: the embedded transfer-path modes.
    combustion_timing_sd_deg : float
        Cycle-to-cycle scatter of each firing's combustion timing [deg CA] (the bursts and the knock; a Gaussian
        clipped at 4 sd) [estimate: 0.5-1 at idle].
    cylinder_imbalance_sd : float
        Standard deviation of the fixed cylinder-to-cylinder strength difference, relative (mean over the cylinders
        removed) [-] [estimate]: scales each cylinder's bursts and puts half orders into the harmonic part, each
        ``A_env(o)/N |sum_j f_j exp(-i o phi_j)|`` (the misfire's formula with every cylinder's factor ``f_j``).
    speed_wander_sd : float
        Standard deviation of the idle governor's relative speed deviation [-] (the measured real-idle figure
        8e-4..1.1e-3, docs/physics.md#engine-noise-scatter); the crank angle (orders, firings, rattle) follows it.
    speed_wander_band_Hz : (float, float)
        Band of the wander [Hz] (a flat spectrum inside).
    seed : int
        Random seed (the scatter and the wander draw from their own stream, so with them all 0 the signal is the
        one of the earlier generator).

    Returns
    -------
    EngineSignal
    """
    rng = np.random.default_rng(seed)
    rng2 = np.random.default_rng([seed, 0x5CA7])  # the scatter's own stream: the others' draws stay as they were
    n = int(round(duration_s * fs))
    t = np.arange(n) / fs
    r0, r1 = (rpm, rpm) if np.isscalar(rpm) else rpm
    tw = t
    eps = np.zeros(n)
    if speed_wander_sd > 0:
        # the crank of a steady (or linearly ramping) engine read at the "crank time" t + int eps
        eps, lag = _wander_lag(t, speed_wander_sd, speed_wander_band_Hz, rng2)
        tw = t + lag
    rpm_t = (r0 + (r1 - r0) * tw / duration_s) * (1.0 + eps)
    theta = 2 * math.pi / 60 * (r0 * tw + 0.5 * (r1 - r0) * tw * tw / duration_s)
    fo = cylinders / (strokes / 2)
    if order_amplitudes_Pa is None:
        order_amplitudes_Pa = {fo * l: a for l, a in zip(range(1, 5), (0.2, 0.1, 0.05, 0.03))}
    orders = dict(order_amplitudes_Pa)
    b = rng2.normal(0.0, cylinder_imbalance_sd, cylinders) if cylinder_imbalance_sd > 0 else np.zeros(cylinders)
    if cylinders > 1:
        b = b - b.mean()
    else:
        b = np.zeros(1)
    fac = 1.0 + b
    fac[0] -= misfire
    new_keys = []
    fire_o = np.array(sorted(o for o in orders if abs(o / fo - round(o / fo)) < 1e-9))
    if (misfire > 0 or np.any(b != 0)) and fire_o.size:
        # cylinder j's pulses scaled by f_j (1 + imbalance, cylinder 1 minus the misfire): harmonic o of the cycle
        # is c(o) sum_j f_j exp(-i o phi_j), c(o) = A_env(o)/N the single-cylinder pulse spectrum (A_env
        # interpolates the firing-harmonic amplitudes): the firing orders become (sum_j f_j / N) A, every half
        # order A_env(o)/N |sum_j (f_j - 1) exp(-i o phi_j)| (docs/physics.md#scatter: half orders proportional
        # to the difference; with the misfire alone misfire*A_env(o)/N, as before)
        env_a = np.array([orders[o] for o in fire_o])
        step = 0.5 if strokes == 4 else 1.0  # the cycle spans 720 deg (four-stroke) or 360 deg
        phi = np.arange(cylinders) * 2 * math.pi / fo  # crank angle of each firing of the cycle [rad]
        for k in range(1, int(round(fire_o[-1] / step)) + 1):
            o = k * step
            a_env = float(np.exp(np.interp(o, fire_o, np.log(env_a))))
            if abs(o / fo - round(o / fo)) > 1e-9:
                if o not in orders and misfire == 0:
                    new_keys.append(o)
                orders[o] = orders.get(o, 0.0) + a_env * float(np.abs(np.sum((fac - 1.0) * np.exp(-1j * o * phi)))) / cylinders
            else:
                orders[o] = orders[o] * float(np.sum(fac)) / cylinders
    p = np.zeros(n)
    for o, a in orders.items():
        # phases: the earlier generator's stream for the orders it had, the scatter's for the imbalance's new ones
        p += a * np.cos(o * theta + (rng2 if o in new_keys else rng).uniform(0, 2 * math.pi))
    from scipy.signal import butter, sosfilt

    fire = firing_times(theta, fs, fo, 0.0)
    cyc = np.arange(fire.size) % cylinders
    if combustion_timing_sd_deg > 0 and fire.size:
        # each firing's own combustion timing: deg CA -> s at the local speed
        dz = np.clip(rng2.standard_normal(fire.size), -4.0, 4.0) * combustion_timing_sd_deg
        fire = np.clip(fire + dz / (6.0 * np.interp(fire, t, rpm_t)), 0.0, None)
    # combustion noise: a band-limited noise burst after each firing (rise 0.5 ms, decay 3 ms)
    if combustion_Pa > 0:
        train = np.zeros(n)
        idx = np.minimum((fire * fs).astype(int), n - 1)
        amp = rng.lognormal(0.0, 0.3, fire.size) * fac[cyc]
        np.add.at(train, idx, amp)
        tk = np.arange(int(0.02 * fs)) / fs
        g = (1 - np.exp(-tk / 5e-4)) * np.exp(-tk / 3e-3)
        env = np.convolve(train, g)[:n]
        burst = sosfilt(butter(4, [300, min(2500, 0.45 * fs)], btype="band", fs=fs, output="sos"), rng.standard_normal(n))
        c = env * burst
        rms = np.sqrt(np.mean(c * c))
        p += c * (combustion_Pa / rms if rms > 0 else 0.0)
    if knock_Pa > 0:
        sel = rng.random(fire.size) < knock_probability
        imp = np.zeros(n)
        idx = np.minimum(((fire[sel] + 0.002) * fs).astype(int), n - 1)
        np.add.at(imp, idx, rng.uniform(0.3, 1.0, idx.size))
        fk = rng.uniform(5000, 7000)
        kn = _modes_filter(imp, fs, [(min(fk, 0.4 * fs), 0.04, 1.0)], rng)
        pk = np.max(np.abs(kn))
        p += kn * (knock_Pa / pk if pk > 0 else 0.0)
    if noise_Pa > 0:
        # background: white noise with a -3 dB/octave tilt above 200 Hz (one-pole low-pass)
        wn = rng.standard_normal(n)
        from scipy.signal import lfilter

        a = math.exp(-2 * math.pi * 200 / fs)
        pn = lfilter([1 - a], [1, -a], wn) + 0.1 * wn
        p += pn * noise_Pa / np.std(pn)
    impacts = np.zeros(0)
    rattle_p = None
    if rattle_Pa > 0:
        if modes is None:
            modes = _SYNTH_MODES
        times = []
        for side in range(rattle_sides):
            ph = math.radians(rattle_phases_deg[side])
            tt = firing_times(theta, fs, fo, ph)
            jit = rng.normal(0, math.radians(rattle_jitter_deg), tt.size) / (2 * math.pi * fo * np.interp(tt, t, rpm_t) / 60)
            tt = tt + jit
            tt = tt[(rng.random(tt.size) > rattle_miss) & (tt > 0) & (tt < duration_s - 1e-3)]
            times.append(tt)
        impacts = np.sort(np.concatenate(times))
        imp = np.zeros(n)
        np.add.at(imp, (impacts * fs).astype(int), rng.lognormal(0, 0.35, impacts.size))
        # contact pulse: half sine of 0.15 ms
        m = max(1, int(round(1.5e-4 * fs)))
        imp = np.convolve(imp, np.sin(np.pi * (np.arange(m) + 0.5) / m))[:n]
        rp = _modes_filter(imp, fs, modes, rng)
        pk = np.percentile(np.abs(rp), 99.9) if impacts.size else 0.0
        rattle_p = rp * (rattle_Pa / pk if pk > 0 else 0.0)
        p += rattle_p
    params = dict(
        fs=fs, duration_s=duration_s, rpm=rpm, cylinders=cylinders, strokes=strokes, misfire=misfire,
        combustion_Pa=combustion_Pa, knock_Pa=knock_Pa, noise_Pa=noise_Pa, rattle_Pa=rattle_Pa,
        rattle_sides=rattle_sides, combustion_timing_sd_deg=combustion_timing_sd_deg,
        cylinder_imbalance_sd=cylinder_imbalance_sd, speed_wander_sd=speed_wander_sd,
        speed_wander_band_Hz=tuple(speed_wander_band_Hz), seed=seed,
    )
    return EngineSignal(p=p, fs=fs, rpm=rpm_t, theta=theta, orders=orders, impact_times_s=impacts,
                        rattle=rattle_Pa > 0, params=params, rattle_p=rattle_p, firing_times_s=fire,
                        cylinder_factors=fac)


def random_case(seed: int, *, fs: float = 16000.0, duration_s: float = 4.0, rattle: bool | None = None) -> EngineSignal:
    """A random test/training case: idle or mild run-up, 3-6 cylinders, knock, misfire, rattle or not.

    Rattle cases have an impact peak drawn from -6..+12 dB re 13 times the broadband floor's RMS (the floor is
    1-4 times the combustion-noise RMS, as on real idle recordings); negatives include knock in half the cases
    and misfire in a third.

    Parameters
    ----------
    seed : int
        Seed of the case (the split of seeds is documented in :mod:`rattlediag.testing.training`).
    fs : float
        Sample rate [Hz].
    duration_s : float
        Length [s].
    rattle : bool, optional
        Force rattle on or off; None draws it (probability one half).

    Returns
    -------
    EngineSignal
    """
    rng = np.random.default_rng(seed + 7919)
    if rattle is None:
        rattle = bool(rng.random() < 0.5)
    cyl = int(rng.choice([3, 4, 4, 4, 6]))
    r = float(rng.uniform(650, 1000))
    rpm = r if rng.random() < 0.6 else (r, r * rng.uniform(1.2, 2.0))
    comb = float(rng.uniform(0.02, 0.08))
    fo = cyl / 2
    rel_db = float(rng.uniform(-6, 12))
    amps = {fo * l: float(rng.uniform(0.05, 0.4)) / l for l in range(1, 6)}
    return engine_signal(
        fs=fs, duration_s=duration_s, rpm=rpm, cylinders=cyl, order_amplitudes_Pa=amps,
        misfire=float(rng.uniform(0.3, 1.0)) if rng.random() < 0.33 else 0.0,
        combustion_Pa=comb, knock_Pa=float(comb * rng.uniform(2, 8)) if rng.random() < 0.5 else 0.0,
        knock_probability=float(rng.uniform(0.1, 0.6)),
        # the broadband floor under the combustion bursts: 1-4x their RMS (log-uniform; drawn where the old
        # 0.1-0.5x was, so the case's other draws are unchanged).  Real idle recordings (docs/physics.md#real-recordings:
        # antberg cars, rigsofrods diesel) have the 99th percentile of their 1-8 kHz envelope 9-12 dB over its
        # 10th; the old floor gave 26-37 dB, bursts far more impulsive than any real engine here, which passed as
        # impacts; 1-4x gives 9-19 dB (up to a harsher diesel than these).  The rattle is drawn relative to the
        # floor as it was to the combustion (13x the floor RMS = 4x the combustion RMS at the old mean 0.3x).
        noise_Pa=(noise := float(comb * math.exp(rng.uniform(0.0, math.log(4.0))))),
        rattle_Pa=float(noise * 10 ** (rel_db / 20) * 13) if rattle else 0.0,
        rattle_sides=int(rng.choice([1, 2])), rattle_jitter_deg=float(rng.uniform(3, 20)),
        rattle_phases_deg=(float(rng.uniform(0, 180)), float(rng.uniform(180, 360))),
        rattle_miss=float(rng.uniform(0, 0.3)), seed=seed,
    )


NEGATIVE_KINDS = ("injector", "valve", "sparse", "bearing")
"""Impulsive sources that are not neutral gear rattle (docs/physics.md#not-rattle), made by :func:`negative_case`."""


def _impulse_train(n: int, fs: float, times: np.ndarray, amps: np.ndarray, modes, rng) -> np.ndarray:
    """Short contact-like pulses at ``times`` [s] with amplitudes ``amps`` through ``modes``."""
    imp = np.zeros(n)
    ok = (times >= 0) & (times < (n - 2) / fs)
    np.add.at(imp, (times[ok] * fs).astype(int), amps[ok])
    m = max(1, int(round(1.5e-4 * fs)))
    imp = np.convolve(imp, np.sin(np.pi * (np.arange(m) + 0.5) / m))[:n]
    return _modes_filter(imp, fs, modes, rng)


def negative_case(seed: int, kind: str | None = None, *, fs: float = 16000.0, duration_s: float = 4.0) -> EngineSignal:
    """An engine signal with an impulsive source that is not neutral gear rattle.

    ``kind``: "injector" (one tick per firing, narrow phase, nearly constant level, one narrow
    resonance: low broadband energy), "valve" (ticks once per engine cycle of one or two valves:
    half orders), "sparse" (broadband impulses at random times, 0.2..3 per s, through housing-like
    modes), "bearing" (impulses periodic at a rate that is not an engine order, 60..250 Hz, with
    1 % slip and shaft-rate amplitude modulation, through one high resonance).  The engine part is
    :func:`random_case`'s without rattle.

    Parameters
    ----------
    seed : int
        Random seed.
    kind : str, optional
        One of :data:`NEGATIVE_KINDS` (default: drawn from the seed).
    fs : float
        Sample rate [Hz].
    duration_s : float
        Duration [s].
    """
    rng = np.random.default_rng(seed + 15485863)
    kind = kind or str(rng.choice(NEGATIVE_KINDS))
    if kind not in NEGATIVE_KINDS:
        raise ValueError(f"kind={kind!r} must be one of {NEGATIVE_KINDS}")
    base = random_case(seed, fs=fs, duration_s=duration_s, rattle=False)
    n = base.p.size
    cyl = base.params["cylinders"]
    fo = cyl / 2.0
    # levels drawn against the broadband floor, as random_case draws its rattle (13x the floor RMS)
    floor = base.params["noise_Pa"] * 13
    level = floor * 10 ** (rng.uniform(-3, 12) / 20)
    if kind == "injector":  # a tick: from under the floor to well above it (a loud tick is no impact)
        level = floor * 10 ** (rng.uniform(-6, 12) / 20)
    t = np.arange(n) / fs
    if kind == "injector":
        ph = rng.uniform(0, 2 * math.pi)
        tt = firing_times(base.theta, fs, fo, ph)
        tt = tt + rng.normal(0, math.radians(rng.uniform(0.3, 2.0)), tt.size) / (2 * math.pi * fo * np.interp(tt, t, base.rpm) / 60)
        amps = 1 + rng.normal(0, rng.uniform(0.03, 0.15), tt.size)
        # one structural resonance, lightly damped (0.3-4 %, log-uniform): one narrow line however loud
        modes = [(float(rng.uniform(1500, min(7000, 0.4 * fs))), float(np.exp(rng.uniform(np.log(0.003), np.log(0.04)))), 1.0)]
    elif kind == "valve":
        cyc = 2 * math.pi * 2  # 720 deg
        tt = np.concatenate([firing_times(base.theta, fs, 1.0 / 2.0, rng.uniform(0, 2 * math.pi))
                             for _ in range(int(rng.integers(1, 3)))])
        del cyc
        amps = rng.lognormal(0, 0.2, tt.size)
        modes = [(float(rng.uniform(2000, min(7000, 0.4 * fs))), float(rng.uniform(0.01, 0.05)), 1.0),
                 (float(rng.uniform(1000, 3000)), float(rng.uniform(0.02, 0.05)), float(rng.uniform(0.2, 1.0)))]
    elif kind == "sparse":
        rate = rng.uniform(0.2, 3.0)
        tt = np.sort(rng.uniform(0, duration_s, rng.poisson(rate * duration_s) + 1))
        amps = rng.lognormal(0, 0.5, tt.size)
        modes = tuple((f * rng.uniform(0.7, 1.4), z, w) for f, z, w in _SYNTH_MODES)
    else:  # bearing
        f_def = rng.uniform(60, 250)
        f_shaft = f_def / rng.uniform(2.3, 5.5)
        per = 1 / f_def * (1 + rng.normal(0, 0.01, int(duration_s * f_def * 1.2) + 2))
        tt = np.cumsum(per) - per[0] * rng.random()
        amps = (1 + 0.6 * np.cos(2 * math.pi * f_shaft * tt + rng.uniform(0, 6.3))) * rng.lognormal(0, 0.1, tt.size)
        modes = [(float(rng.uniform(2500, min(7000, 0.4 * fs))), float(rng.uniform(0.01, 0.04)), 1.0)]
    y = _impulse_train(n, fs, tt, amps, modes, rng)
    pk = np.percentile(np.abs(y), 99.9)
    y = y * (level / pk if pk > 0 else 0.0)
    params = dict(base.params, negative=kind)
    return EngineSignal(p=base.p + y, fs=fs, rpm=base.rpm, theta=base.theta, orders=base.orders,
                        impact_times_s=np.zeros(0), rattle=False, params=params, rattle_p=None)
