"""The lower impact band (docs/physics.md#lower-band): impacts heard through a shaft/bearing stage without a
high-frequency floor put their energy at 250-1600 Hz, under the impact band; the record is judged there when its
impulses are there, and every event there is judged by the commanded-train test."""

import math

import numpy as np
import pytest
from scipy.signal import butter, sosfilt

import rattlediag.analysis.pipeline as P
from rattlediag.analysis.pipeline import SpeedSource, analyze_array

FS, RPM, DUR = 16000.0, 800.0, 6.0
F_FIRE = RPM / 60.0 * 2.0
LOW = P.LOW_BAND_HZ
HIGH = (1000.0, 7200.0)


def _ms(band, y):
    return float(np.mean(sosfilt(butter(4, band, btype="band", fs=FS, output="sos"), y) ** 2))


def _background(n, rng):
    """Noise falling at 20 dB/decade above 200 Hz, as an engine's does (slower than a stage's 40 dB/decade)."""
    return sosfilt(butter(1, 200.0, fs=FS, output="sos"), rng.standard_normal(n))


@pytest.fixture(scope="module")
def default_rattle(tmp_path_factory):
    """The embedded configuration's rattle at 800 rpm (double-sided, through the default 450 Hz stage and housing),
    rendered alone: the product's own rattle."""
    import soundfile as sf

    from rattlediag import config
    from rattlediag.jobs.render import write_render

    f = tmp_path_factory.mktemp("lower") / "r.wav"
    side = write_render(f, config.default(), speed_rpm=RPM, duration_s=DUR, fs=FS, engine_noise=False, seed=0)
    x, fs = sf.read(f)
    assert fs == FS
    return x, int(side["impacts"])


def _analyze(y, monkeypatch=None, lower=True, **kw):
    if not lower:
        monkeypatch.setattr(P, "_low_band_inputs", lambda *a, **k: None)
    r = analyze_array(y, FS, speed=kw.pop("speed", SpeedSource(rpm=RPM)), with_orders=False, **kw)
    if not lower:
        monkeypatch.undo()
    return r


@pytest.mark.parametrize("seed", [0, 1])
def test_the_default_rattle_is_found_in_the_lower_band(default_rattle, seed, monkeypatch):
    """Over a background falling at 20 dB/decade, at +6 dB in 250-1600 Hz, the default rattle lies under the
    background in the impact band (the stage falls at 40 dB/decade above 450 Hz): the impact band finds a fraction
    of its impacts; the lower band finds them in most of the firing periods (the render has impacts in every one:
    4.2 per period, bounces included), with an impulse's repeatable shape, and never more than there are."""
    snr_low_dB = 6.0
    x, n_true = default_rattle
    bg = _background(x.size, np.random.default_rng(seed))
    g = math.sqrt(_ms(LOW, x) / _ms(LOW, bg) / 10 ** (snr_low_dB / 10))
    y = x + g * bg
    assert 10 * math.log10(_ms(HIGH, x) / _ms(HIGH, g * bg)) < snr_low_dB  # precondition: worse up there
    r = _analyze(y)
    assert r.impulsiveness["impact_band_Hz"] == list(LOW)
    assert r.features.n_impacts <= n_true
    assert r.features.firing_occupancy >= 0.6  # 0.9 (the band is chosen from 0.5)
    from rattlediag.analysis.rattle import impacts, rise_time_spread_s

    ps, plan, acfg = _pass_and_plan(y)
    low = P._low_band_inputs(ps, plan, acfg)
    pk = impacts(low, F_FIRE, _crank(ps), lower_band=True)
    assert rise_time_spread_s(low.env, pk, low.fs_env) < 0.5 * P.LOW_BAND_MAX_RISE_SPREAD_S  # 0.04-0.08 ms
    r0 = _analyze(y, monkeypatch, lower=False)
    assert r0.impulsiveness["impact_band_Hz"] == list(HIGH)
    assert r0.features.n_impacts < 0.5 * r.features.n_impacts  # 49 against 187


def _stage():
    from scipy.signal import bilinear

    wb, zb = 2 * math.pi * 450.0, 0.1
    return bilinear([wb**2], [1.0, 2 * zb * wb, wb**2], FS)


def _clicks(rng, jitter_deg, occupancy=1.0, f_fire=F_FIRE, phases=(0.3, 0.75)):
    """Clicks at ``phases`` of each firing period (two: both flanks of a double-sided rattle): impulses through a 450
    Hz second-order stage (damping 0.1), timing jitter ``jitter_deg`` [deg CA], amplitude lognormal 0.3, present in
    ``occupancy`` of the periods, 6 dB over the background in 250-1600 Hz."""
    from scipy.signal import lfilter

    n = int(FS * DUR)
    m = int(DUR * f_fire)
    u = np.concatenate([np.arange(m) + ph + rng.normal(0.0, jitter_deg / 180.0, m) for ph in phases])
    u = u[(rng.random(u.size) < occupancy) & (u > 0.5) & (u < DUR * f_fire - 1)]
    imp = np.zeros(n)
    np.add.at(imp, (u / f_fire * FS).astype(int), rng.lognormal(0.0, 0.3, u.size))
    x = lfilter(*_stage(), imp)
    bg = _background(n, rng)
    return x + bg * math.sqrt(_ms(LOW, x) / _ms(LOW, bg) / 10 ** 0.6), u.size


def test_a_commanded_train_in_the_lower_band_is_set_aside(rng):
    """Clicks repeating within the combustion's timing scatter (0.5 deg CA) are what combustion or an injector (a
    pilot and a main injection) gives through the structure: in the lower band all of them are set aside (the band
    is not switched); the same clicks scattering by 4 deg CA, as a loose gear's free flights do, are found there."""
    x, n = _clicks(rng, 0.5)
    r = _analyze(x)
    assert r.impulsiveness["impact_band_Hz"] == list(HIGH)
    x, n = _clicks(rng, 4.0)
    r = _analyze(x)
    assert r.impulsiveness["impact_band_Hz"] == list(LOW)
    assert 0.5 * n <= r.features.n_impacts <= n


@pytest.mark.parametrize("rpm", [700.0, 1000.0])
def test_the_renders_engine_noise_alone_is_set_aside_in_the_lower_band(rpm, monkeypatch):
    """The render's engine noise clicks once per firing (its 2 deg CA pressure rise) in the lower band too, abruptly
    and ringing its three sub-bands: at 700 rpm a quarter of them stand out (not most firing periods), at 1000 rpm
    most, and what sets them aside there is their repetition with the crank (the commanded-train test); with it
    switched off the band would be switched to them."""
    from rattlediag import config
    from rattlediag.analysis import rattle as R
    from rattlediag.synthesis.engine_noise import EngineNoise, engine_noise_for

    x = EngineNoise(engine_noise_for(config.default(), speed_rpm=rpm), fs=FS, seed=1).block(int(DUR * FS))
    firings = DUR * rpm / 30.0
    r = analyze_array(x, FS, speed=SpeedSource(rpm=rpm), with_orders=False)
    assert r.impulsiveness["impact_band_Hz"] == list(HIGH)
    assert r.features.n_impacts < 0.1 * firings
    monkeypatch.setattr(R, "COMMANDED_SCATTER_DEG", -1.0)
    r = analyze_array(x, FS, speed=SpeedSource(rpm=rpm), with_orders=False)
    if rpm == 1000.0:
        assert r.impulsiveness["impact_band_Hz"] == list(LOW)
        assert r.features.n_impacts > 0.6 * firings
    else:
        assert r.impulsiveness["impact_band_Hz"] == list(HIGH)


def _clatter(rng, coherence, jitter_deg=0.5, snr_db=15.0):
    """Combustion clatter through the same stage: one burst per firing at 0.3 of the period (timing jitter
    ``jitter_deg``), each burst's waveform (0.5 ms rise, 1 ms decay) a fixed template mixed with fresh noise
    (``coherence``: the template's share of its power), ``snr_db`` over the background in 250-1600 Hz."""
    from scipy.signal import lfilter

    n = int(FS * DUR)
    m = int(DUR * F_FIRE)
    u = np.arange(m) + 0.3 + rng.normal(0.0, jitter_deg / 180.0, m)
    u = u[(u > 0.5) & (u < DUR * F_FIRE - 1)]
    t = np.arange(int(0.006 * FS)) / FS
    win = (1 - np.exp(-t / 5e-4)) * np.exp(-t / 1e-3)
    tmpl = win * np.random.default_rng(7).standard_normal(t.size)
    src = np.zeros(n + t.size)
    for ui in u:
        i = int(ui / F_FIRE * FS)
        fresh = win * rng.standard_normal(t.size)
        w = math.sqrt(coherence) * tmpl / np.std(tmpl) + math.sqrt(1 - coherence) * fresh / np.std(fresh)
        src[i:i + t.size] += rng.lognormal(0.0, 0.2) * w
    x = lfilter(*_stage(), src)[:n]
    bg = _background(n, rng)
    return x + bg * math.sqrt(_ms(LOW, x) / _ms(LOW, bg) / 10 ** (snr_db / 10))


@pytest.mark.parametrize("coherence", [0.0, 0.5])
def test_combustion_clatter_once_per_firing_does_not_switch_the_band(coherence, rng, monkeypatch):
    """Clatter whose bursts are fresh noise in part or whole repeats within 0.5 deg CA, but the lower band cannot time
    a waveform that is not repeatable (its peaks and onsets scatter by several deg CA): it passes the commanded-train
    test.  What it does not have is an impact's repeatable shape: its rise times scatter (0.33-0.60 ms against
    0.04-0.19 ms for clicks and the default rattle, :data:`rattlediag.analysis.pipeline.LOW_BAND_MAX_RISE_SPREAD_S`);
    without that condition the band would be switched to it."""
    from rattlediag.analysis.rattle import rise_time_spread_s

    x = _clatter(rng, coherence)
    r = _analyze(x)
    assert r.impulsiveness["impact_band_Hz"] == list(HIGH)
    monkeypatch.setattr(P, "LOW_BAND_MAX_RISE_SPREAD_S", math.inf)
    assert _analyze(x).impulsiveness["impact_band_Hz"] == list(LOW)
    monkeypatch.undo()
    # the spread itself, against the same clicks with the repeatable shape of an impulse through the stage
    ps, plan, acfg = _pass_and_plan(x)
    low = P._low_band_inputs(ps, plan, acfg)
    th = _crank(ps)
    from rattlediag.analysis.rattle import impacts
    spread_clatter = rise_time_spread_s(low.env, impacts(low, F_FIRE, th, lower_band=True), low.fs_env)
    y, _ = _clicks(rng, 4.0, phases=(0.3,))
    ps, plan, acfg = _pass_and_plan(y)
    low = P._low_band_inputs(ps, plan, acfg)
    spread_clicks = rise_time_spread_s(low.env, impacts(low, F_FIRE, _crank(ps), lower_band=True), low.fs_env)
    assert spread_clicks < P.LOW_BAND_MAX_RISE_SPREAD_S < spread_clatter


def _crank(ps):
    from rattlediag.analysis.rpm import CrankAngleOnSamples, rpm_constant

    return CrankAngleOnSamples(rpm_constant(RPM, DUR), ps.x_low.size, FS / 4)


def test_a_single_flank_rattle_once_per_firing_is_found_by_its_repeatable_shape(rng):
    """One click per firing, scattering by 4 deg CA (a single-sided rattle, or the impact model's sticking rattle,
    heard through the stage): once per firing like combustion, but with an impulse's repeatable shape and a free
    flight's scatter, so the lower band takes it."""
    x, n = _clicks(rng, 4.0, phases=(0.3,))
    r = _analyze(x)
    assert r.impulsiveness["impact_band_Hz"] == list(LOW)
    assert r.features.multi_impact_fraction < 0.1  # precondition: once per firing
    assert 0.5 * n <= r.features.n_impacts <= n


def test_sparse_lower_band_events_do_not_switch_the_band(rng):
    """Abrupt events in a minority of the firing periods (a quarter here; the real idle recordings hold them in
    0.06-0.2) are not neutral rattle's impacts in most periods: the record stays judged in the impact band."""
    x, n = _clicks(rng, 4.0, occupancy=0.25)
    assert n >= P.LOW_BAND_MIN_IMPACTS
    assert _analyze(x).impulsiveness["impact_band_Hz"] == list(HIGH)


def test_no_lower_band_impact_without_a_period_or_when_the_band_reaches_down(rng):
    """No lower-band event counts without a period to judge its repetition by (its events are combustion as often as
    rattle); with ``analysis.band_low_Hz`` set under 375 Hz the impact band holds the lower band already."""
    from rattlediag.analysis import rattle as R
    from rattlediag.config import AnalysisConfig

    x, n = _clicks(rng, 4.0)
    assert _analyze(x).impulsiveness["impact_band_Hz"] == list(LOW)  # precondition
    low = P._low_band_inputs(*_pass_and_plan(x))
    assert R.impacts(low, F_FIRE, None, lower_band=True).size == 0
    r = _analyze(x, acfg=AnalysisConfig(band_low_Hz=300.0))
    assert r.impulsiveness["impact_band_Hz"] == [300.0, 7200.0]


def _pass_and_plan(x):
    """The first pass of :mod:`rattlediag.analysis.pipeline` over ``x`` (its decimated signal) and its plan."""
    from rattlediag.analysis.io import SignalSource
    from rattlediag.config import AnalysisConfig

    acfg = AnalysisConfig()
    src = SignalSource(path="<array>", kind="npz", fs=FS, n_frames=x.size, channel_names=("ch0",), subtype="float64",
                       full_scale=None, _data=np.atleast_2d(x))
    plan = P._plan(src, 0, None, SpeedSource(rpm=RPM), acfg)
    ps = P._stream(src, plan, acfg, weighting="Z", loudness=False, block_frames=1 << 17, max_display_frames=100,
                   progress=None)
    return ps, plan, acfg


@pytest.mark.real_data
@pytest.mark.parametrize("name", ["audio_train_1_rec.wav", "audio_test_1_rec.wav"])
def test_render_onto_a_real_idle_recording_round_trip(real_data, name, tmp_path):
    """The product's own rattle rendered onto a real idle car (`render --onto`, at the recording's own A-weighted
    level) is found: in the lower band, where its energy is; the recording alone stays judged in the impact band and
    is no rattle."""
    from rattlediag.analysis.io import read_signal
    from rattlediag.jobs.onto import render_onto

    rec = real_data / "antberg_engine" / name
    x, fs = read_signal(rec)
    r = analyze_array(x, fs, with_orders=False)
    assert r.impulsiveness["impact_band_Hz"][0] == 1000.0 and not r.verdict.detected
    level = render_onto(rec, tmp_path / "probe.wav", seed=0).sidecar["recording_level_dBA"]
    out = tmp_path / "onto.wav"
    render_onto(rec, out, rattle_level_dBA=level, seed=0)
    y, _ = read_signal(out)
    r = analyze_array(y, fs, with_orders=False)
    assert r.impulsiveness["impact_band_Hz"] == list(LOW)
    assert r.verdict.detected


# --- without a reliable speed (docs/physics.md#lower-band-without-a-speed) ---------------------------------------------

def _free(y, monkeypatch, fs=FS):
    """``y`` analysed with its tacholess speed taken as unreliable: the verdict rests on the speed-free evidence."""
    orig = P._speed_track

    def unreliable(*a, **k):
        track, _, w = orig(*a, **k)
        return track, False, w

    monkeypatch.setattr(P, "_speed_track", unreliable)
    monkeypatch.setattr(P, "LOW_BAND_SPEED_FREE", True)  # off by default (its docstring): these tests judge it on
    r = analyze_array(y, fs, with_orders=False)
    monkeypatch.setattr(P, "_speed_track", orig)
    assert not r.extra["speed_reliable"]
    doc = r.to_dict()["rattle"]
    assert doc["evidence"] == "speed_free" and r.verdict.notes[0].startswith("speed unreliable")
    return r, doc


@pytest.mark.parametrize("seed", [0, 1])
def test_without_a_speed_the_default_rattle_is_found_in_the_lower_band(default_rattle, seed, monkeypatch):
    """The default rattle at +6 dB over the 20 dB/decade background, without a reliable speed: its lower-band impacts'
    own period is the render's firing period (800 rpm, the truth the analysis is not given), they fill most of its
    periods with an impulse's shape, and the verdict rests on them; the impact band alone hears too few (the record
    would be judged there on a fraction of the impacts)."""
    x, n_true = default_rattle
    bg = _background(x.size, np.random.default_rng(seed))
    y = x + math.sqrt(_ms(LOW, x) / _ms(LOW, bg) / 10 ** 0.6) * bg
    r, doc = _free(y, monkeypatch)
    fr, ev = r.extra["speed_free"]
    assert doc["impact_band_Hz"] == list(LOW) and doc["lower_band"]
    assert ev.periodic and abs(ev.rate_Hz / F_FIRE - 1.0) < 0.02
    assert fr.firing_occupancy >= 0.6 and 0 < fr.n_impacts <= n_true
    assert r.features.n_impacts == fr.n_impacts  # the features beside the verdict are of its band and impacts
    assert r.verdict.detected
    monkeypatch.setattr(P, "_low_band_inputs", lambda *a, **k: None)
    r0, doc0 = _free(y, monkeypatch)
    assert doc0["impact_band_Hz"] == list(HIGH)
    assert r0.extra["speed_free"][0].n_impacts < 0.5 * fr.n_impacts


def test_without_a_speed_a_single_flank_rattle_is_taken_and_commanded_clicks_set_aside(rng, monkeypatch):
    """One click per firing through the stage: scattering by 4 deg CA (a loose gear's free flights) it is taken in
    the lower band on its own period, the firing rate; repeating within 0.5 deg CA (combustion, an injector) the
    commanded-train test on that period sets all of it aside, as the crank angle would."""
    x, n = _clicks(rng, 4.0, phases=(0.3,))
    r, doc = _free(x, monkeypatch)
    assert doc["impact_band_Hz"] == list(LOW)
    assert abs(r.extra["speed_free"][1].rate_Hz / F_FIRE - 1.0) < 0.02
    assert 0.5 * n <= r.extra["speed_free"][0].n_impacts <= n
    x, n = _clicks(rng, 0.5, phases=(0.3,))
    assert _free(x, monkeypatch)[1]["impact_band_Hz"] == list(HIGH)


def test_a_two_event_commanded_pattern_is_judged_on_its_own_period(rng, monkeypatch):
    """A pilot and a main injection (clicks at 0.3 and 0.75 of each firing period, 0.5 deg CA) are most periodic at
    twice the firing rate; read on that half period the two intervals (0.45 and 0.55 of the firing period) mix, and
    the train looks scattered.  The pattern's own period is where the events repeat with under half the jitter in
    seconds: there they are commanded.  The same clicks at 4 deg CA are commanded on neither period."""
    from rattlediag.analysis import rattle as R

    for jitter, commanded in ((0.5, True), (4.0, False)):
        x, _ = _clicks(rng, jitter)
        low = P._low_band_inputs(*_pass_and_plan(x))
        ev = R.lower_band_events(low, F_FIRE)
        env = np.asarray(low.env)
        assert R.own_period_commanded(env, ev, F_FIRE, low.fs_env) is commanded
        assert R.own_period_commanded(env, ev, 2 * F_FIRE, low.fs_env) is commanded
        if commanded:  # on the half period alone it would pass
            monkeypatch.setattr(R, "PATTERN_MAX_PERIODS", 1)
            assert R.own_period_commanded(env, ev, 2 * F_FIRE, low.fs_env) is False
            monkeypatch.undo()


@pytest.mark.parametrize("coherence", [0.0, 0.5])
def test_without_a_speed_combustion_clatter_is_rejected_by_its_shape(coherence, rng, monkeypatch):
    """Clatter once per firing whose bursts are fresh noise in part or whole: the lower band cannot time it (it
    passes the commanded-train test on its own period as on the crank angle), its rise times scatter: the shape,
    which needs no speed, keeps the record in the impact band; without that condition the band would switch."""
    x = _clatter(rng, coherence)
    assert _free(x, monkeypatch)[1]["impact_band_Hz"] == list(HIGH)
    monkeypatch.setattr(P, "LOW_BAND_MAX_RISE_SPREAD_S", math.inf)
    assert _free(x, monkeypatch)[1]["impact_band_Hz"] == list(LOW)


def test_without_a_speed_sparse_events_do_not_switch_the_band(rng, monkeypatch):
    """Abrupt events in a quarter of the firing periods (scattering by 4 deg CA, periodic enough to give their own
    period) are not neutral rattle's impacts in most periods: without a speed too the record stays in the impact
    band; in most of the periods the same clicks are taken."""
    x, n = _clicks(rng, 4.0, occupancy=0.25, phases=(0.3,))
    assert n >= P.LOW_BAND_MIN_IMPACTS
    assert _free(x, monkeypatch)[1]["impact_band_Hz"] == list(HIGH)
    monkeypatch.setattr(P, "LOW_BAND_MIN_OCCUPANCY", 0.2)
    assert _free(x, monkeypatch)[1]["impact_band_Hz"] == list(LOW)


@pytest.mark.parametrize("rpm", [700.0, 1000.0])
def test_without_a_speed_the_renders_engine_noise_is_set_aside(rpm, monkeypatch):
    """The render's engine noise alone (its once-per-firing 2 deg CA pressure rise rings the lower band): without a
    reliable speed it is set aside on its own period as with the crank angle, and at 1000 rpm it is the
    commanded-train test that does it."""
    from rattlediag import config
    from rattlediag.analysis import rattle as R
    from rattlediag.synthesis.engine_noise import EngineNoise, engine_noise_for

    x = EngineNoise(engine_noise_for(config.default(), speed_rpm=rpm), fs=FS, seed=1).block(int(DUR * FS))
    assert _free(x, monkeypatch)[1]["impact_band_Hz"] == list(HIGH)
    monkeypatch.setattr(R, "COMMANDED_SCATTER_DEG", -1.0)
    band = _free(x, monkeypatch)[1]["impact_band_Hz"]
    assert band == (list(LOW) if rpm == 1000.0 else list(HIGH))


@pytest.mark.real_data
def test_render_onto_the_rigsofrods_idle_without_a_reliable_speed(real_data, tmp_path, monkeypatch):
    """The game's diesel idle has no reliable tacholess speed: the default rattle rendered onto it at 4 dB over its
    A-weighted level is found in the lower band on the speed-free evidence (with the speed-free lower band on), at its
    own period the firing rate of the speed onto rendered it at; the recording alone stays no rattle in the impact
    band."""
    from rattlediag.analysis.io import read_signal
    from rattlediag.jobs.onto import render_onto

    rec = real_data / "rigsofrods_diesel" / "default_diesel_idle.wav"
    monkeypatch.setattr(P, "LOW_BAND_SPEED_FREE", True)
    x, fs = read_signal(rec)
    r = analyze_array(x, fs, with_orders=False)
    assert not r.extra["speed_reliable"] and not r.verdict.detected
    assert r.impulsiveness["impact_band_Hz"][0] == 1000.0
    probe = render_onto(rec, tmp_path / "probe.wav", seed=0)
    out = tmp_path / "onto.wav"
    side = render_onto(rec, out, rattle_level_dBA=probe.sidecar["recording_level_dBA"] + 4.0, seed=0).sidecar
    y, _ = read_signal(out)
    r = analyze_array(y, fs, with_orders=False)
    doc = r.to_dict()["rattle"]
    assert not r.extra["speed_reliable"] and doc["evidence"] == "speed_free"
    assert doc["impact_band_Hz"] == list(LOW)
    ev = r.extra["speed_free"][1]
    f_render = 2.0 * side["rpm"]["median"] / 60.0
    assert abs(ev.rate_Hz / f_render - 1.0) < 0.03
    assert r.verdict.detected



def test_without_a_speed_the_own_period_is_no_longer_than_a_firing_period(rng, monkeypatch):
    """Impulses once per engine cycle (a valve train; a real idle car's own abrupt events, periodic at its cycle:
    the antberg cars tiled to 2 minutes, 5.4 events per second in 0.58 of the 6.8 Hz periods, 0.18 of the firing
    periods) fill most periods of their own, long period; read as the firing period (200 rpm) or half of one it is
    no idling engine's, and the lower band is not taken. Read as two firing periods (once per revolution at 400
    rpm, which the speed-free evidence admits elsewhere) it would be."""
    x, n = _clicks(rng, 4.0, f_fire=F_FIRE / 4, phases=(0.3,))
    assert n >= P.LOW_BAND_MIN_IMPACTS
    r, doc = _free(x, monkeypatch)
    assert doc["impact_band_Hz"] == list(HIGH)
    monkeypatch.setattr(P, "LOW_BAND_OWN_PERIOD_FIRINGS", (1.0, 0.5, 2.0))
    assert _free(x, monkeypatch)[1]["impact_band_Hz"] == list(LOW)


def _bearing_train(rng, f_defect=160.0, f_shaft=29.95, snr_db=12.0, slip=0.01, f_stage=450.0, am=1.0, dur=DUR):
    """An inner-race-like bearing train: impulses at ``f_defect`` with ``slip`` (each interval scattered by it),
    amplitude-modulated at the shaft rate (the load zone; ``am`` 0: an outer race's unmodulated train), through a
    second-order stage at ``f_stage`` (damping 0.1), ``snr_db`` over the background in 250-1600 Hz (the session-10
    review's case B1)."""
    from scipy.signal import bilinear, lfilter

    n = int(FS * dur)
    t = np.cumsum((1.0 / f_defect) * (1.0 + slip * rng.standard_normal(int(dur * f_defect) + 10)))
    t = t[t < dur - 0.05]
    imp = np.zeros(n)
    amp = rng.lognormal(0.0, 0.2, t.size) * (1 + am * np.cos(2 * np.pi * f_shaft * t)) ** 2 + 1e-3
    np.add.at(imp, (t * FS).astype(int), amp)
    wb = 2 * math.pi * f_stage
    x = lfilter(*bilinear([wb**2], [1.0, 0.2 * wb, wb**2], FS), imp)
    bg = _background(n, rng)
    return x + bg * math.sqrt(_ms(LOW, x) / _ms(LOW, bg) / 10 ** (snr_db / 10))


def _set_aside_by_its_grid(x, own_rate_Hz, monkeypatch):
    """``x`` without a speed is judged in the impact band and is no rattle; with the grid test off
    (``GRID_MAX_SCATTER`` -1) its lower band is taken, on its own rate ``own_rate_Hz`` (within 2 %)."""
    from rattlediag.analysis import rattle as R

    r, doc = _free(x, monkeypatch)
    assert doc["impact_band_Hz"] == list(HIGH) and not r.verdict.detected
    monkeypatch.setattr(R, "GRID_MAX_SCATTER", -1.0)
    r, doc = _free(x, monkeypatch)
    assert doc["impact_band_Hz"] == list(LOW)
    assert abs(r.extra["speed_free"][1].rate_Hz / own_rate_Hz - 1.0) < 0.02


@pytest.mark.parametrize("f_defect", [160.0, 200.0])
def test_without_a_speed_the_lower_band_sets_a_bearing_train_aside(f_defect, rng, monkeypatch):
    """A bearing's defect impacts (160 or 200 Hz, 1 % slip) amplitude-modulated at a 29.95 Hz shaft, through the
    450 Hz stage: the louder impulses of each load zone are the lower band's events, periodic at the shaft (a
    plausible "898 rpm" firing period, filled in most periods, with an impact's shape).  But their intervals are
    whole numbers of defect periods (5 or 6), within the slip: a grid far faster than any firing, which a rattle's
    flights do not keep.  The band is not taken and the record is no rattle; without the grid test it would be
    taken (the session-10 review's B1: rattle, p 0.95)."""
    _set_aside_by_its_grid(_bearing_train(rng, f_defect), 29.95, monkeypatch)


def test_without_a_speed_an_unmodulated_defect_train_is_set_aside(rng, monkeypatch):
    """An outer-race-like train, 85 Hz with 1 % slip through a 650 Hz stage, unmodulated: its own rate is the defect
    rate, an idling engine's only as twice a 1275 rpm firing rate (a double-sided rattle), and its events fall one per
    period at nearly constant spacing.  Read on that grid it is set aside; without the grid test it is taken."""
    _set_aside_by_its_grid(_bearing_train(rng, 85.0, snr_db=6.0, f_stage=650.0, am=0.0), 85.0, monkeypatch)


def test_a_fast_grid_is_a_defect_trains_not_a_rattles(rng, monkeypatch):
    """rattle.fast_grid_train on instants of known structure.  A defect train at 160 Hz with 1 or 2 % slip, of which
    the loudest impulse of each 29.95 Hz load zone is heard (intervals of 5 or 6 defect periods), is on its grid; so is
    one whose rate wanders by 1.5 % with the shaft (0.3 Hz), the grid fitted chunk by chunk.  Rattle-like instants,
    one impact near each firing (26.67 Hz) with 3 % flight scatter and a bounce 1-3 ms after a third of them, are on
    no grid of 40-400 Hz.  One impulse per own period, strictly periodic, fits the grids of its harmonics: it is no
    evidence of one (they are not tried, and the own-period comparison,
    :data:`rattlediag.analysis.rattle.GRID_OWN_RATIO`, holds without that)."""
    from rattlediag.analysis import rattle as R

    f_shaft, f_d, dur = 29.95, 160.0, 8.0
    for slip, wander in ((0.01, 0.0), (0.02, 0.0), (0.005, 0.015)):
        iv = (1.0 / f_d) * (1.0 + slip * rng.standard_normal(int(dur * f_d * 1.1)))
        t = np.cumsum(iv)
        t = np.cumsum(iv / (1.0 + wander * np.sin(2 * np.pi * 0.3 * t)))
        t = t[t < dur]
        a = rng.lognormal(0.0, 0.2, t.size) * (1 + np.cos(2 * np.pi * f_shaft * t)) ** 2
        zone = np.floor(t * f_shaft)
        keep = np.array([np.flatnonzero(zone == z)[np.argmax(a[zone == z])] for z in np.unique(zone)])
        assert R.fast_grid_train(t[keep], 1.5 * f_shaft, 400.0, f_shaft), (slip, wander)
    u = np.arange(int(dur * F_FIRE)) + 0.3 + 0.03 * rng.standard_normal(int(dur * F_FIRE))
    t = u / F_FIRE
    t = np.sort(np.concatenate([t, t[::3] + rng.uniform(1e-3, 3e-3, t[::3].size)]))
    assert not R.fast_grid_train(t, 1.5 * F_FIRE, 400.0, F_FIRE)
    t = (np.arange(240) + 0.003 * rng.standard_normal(240)) / f_shaft
    assert not R.fast_grid_train(t, 1.5 * f_shaft, 400.0, f_shaft)
    monkeypatch.setattr(R, "GRID_HARMONIC_GAP", -1.0)  # its harmonics tried too: the own-period comparison holds
    assert not R.fast_grid_train(t, 1.5 * f_shaft, 400.0, f_shaft)
    monkeypatch.setattr(R, "GRID_OWN_RATIO", math.inf)
    assert R.fast_grid_train(t, 1.5 * f_shaft, 400.0, f_shaft)


def _interleaved(rng, f_b=23.3, jitter_b=0.3, jitter_a=0.3, snr_db=6.0):
    """Two click trains through the 450 Hz stage: A once per firing (26.67 Hz) at 0.3 of its period, B at an unrelated
    ``f_b`` (a fuel pump, an auxiliary) at 0.6 of its own, each with its timing jitter [deg of its period], amplitude
    lognormal 0.3, ``snr_db`` over the background in 250-1600 Hz; also the instants of each."""
    from scipy.signal import lfilter

    n = int(FS * DUR)

    def train(f, jit, ph):
        m = int(DUR * f)
        u = np.arange(m) + ph + rng.normal(0.0, jit / 180.0, m)
        return u[(u > 0.5) & (u < DUR * f - 1)] / f

    ta, tb = train(F_FIRE, jitter_a, 0.3), train(f_b, jitter_b, 0.6)
    t = np.concatenate([ta, tb])
    imp = np.zeros(n)
    np.add.at(imp, (t * FS).astype(int), rng.lognormal(0.0, 0.3, t.size))
    x = lfilter(*_stage(), imp)
    bg = _background(n, rng)
    return x + bg * math.sqrt(_ms(LOW, x) / _ms(LOW, bg) / 10 ** (snr_db / 10)), ta, tb


def _own_period_events(x):
    """The lower band of ``x``, its events, its envelope and their own rate, as the speed-free path finds them."""
    from rattlediag.analysis import rattle as R

    low = P._low_band_inputs(*_pass_and_plan(x))
    ev = R.lower_band_events(low, F_FIRE)
    return low, ev, np.asarray(low.env), R.speed_free_features(low, lower_band=True, events_at=ev)[1].rate_Hz


def _nearest(t, ref):
    return np.min(np.abs(t[:, None] - ref[None, :]), axis=1)


@pytest.mark.parametrize("f_b", [23.3, 31.1])
def test_without_a_speed_two_interleaved_commanded_trains_are_set_aside(f_b, rng, monkeypatch):
    """An injector's clicks once per firing and a pump's at an unrelated rate, each repeating within 0.3 deg: judged
    as one set on the own period, each train's events break the other's second differences, and a pulse of one
    ringing into the other's shifts its peak.  Peeled off train by train (the own period's phase cluster, then the
    rest on its own periodicity) both are commanded: the record stays in the impact band, no rattle.  Judged all or
    nothing, as before, the band is taken (the session-10 review's B2: rattle in 21 of 30)."""
    from rattlediag.analysis import rattle as R

    x, ta, tb = _interleaved(rng, f_b)
    low, ev, env, f_own = _own_period_events(x)
    assert min(abs(f_own / F_FIRE - 1.0), abs(f_own / f_b - 1.0)) < 0.02  # the own period is one train's
    assert not R.own_period_commanded(env, ev, f_own, low.fs_env)  # as one train it is not commanded
    assert R.commanded_events(env, ev, f_own, low.fs_env).mean() > 0.75  # each train's events, as heard
    r, doc = _free(x, monkeypatch)
    assert doc["impact_band_Hz"] == list(HIGH) and not r.verdict.detected
    monkeypatch.setattr(R, "COMMANDED_MAX_TRAINS", 0)
    assert _free(x, monkeypatch)[1]["impact_band_Hz"] == list(LOW)


def test_peeling_a_commanded_train_keeps_the_scattered_one(rng):
    """Clicks once per firing scattering by 4 deg (a loose gear's flights) beside a pump's commanded clicks at 23.3
    Hz (0.3 deg): the commanded train is set aside and the scattered one is kept, where judging the set as one
    would keep both."""
    from rattlediag.analysis import rattle as R

    x, ta, tb = _interleaved(rng, 23.3, jitter_a=4.0)
    low, ev, env, f_own = _own_period_events(x)
    t = R._peak_positions(env, ev) / low.fs_env
    mask = R.commanded_events(env, ev, f_own, low.fs_env)
    of_a = _nearest(t, ta) < _nearest(t, tb)
    assert of_a.sum() > 50 and (~of_a).sum() > 50
    assert mask[~of_a].mean() > 0.7 and mask[of_a].mean() < 0.1


@pytest.mark.real_data
def test_a_bearing_train_over_the_real_diesel_idle_is_no_rattle(real_data, monkeypatch):
    """The session-10 review's real case: the rigsofrods diesel idle (its tacholess speed not reliable by itself),
    resampled to 16 kHz and tiled to two minutes (each 4-s tile with a random sign and shift), with a bearing train
    amplitude-modulated at a 29.95 Hz shaft added 12 dB over it in 250-1600 Hz: the speed is found unreliable, and
    the record is no rattle (before the grid test: rattle, p 0.94)."""
    from scipy.signal import resample_poly

    from rattlediag.analysis.io import read_signal

    x0, fs0 = read_signal(real_data / "rigsofrods_diesel" / "default_diesel_idle.wav")
    x0 = resample_poly(np.asarray(x0, dtype=float), 160, 441) if fs0 == 44100 else x0
    assert fs0 in (44100, FS)
    rng = np.random.default_rng(7)
    n = int(FS * 120.0)
    tiles = []
    while sum(t.size for t in tiles) < n:
        tiles.append(np.roll(x0, int(rng.integers(x0.size))) * rng.choice([-1, 1]))
    bg = np.concatenate(tiles)[:n]
    x = _bearing_train(np.random.default_rng(12), snr_db=np.inf, dur=120.0)
    y = x + bg * math.sqrt(_ms(LOW, x) / _ms(LOW, bg) / 10 ** 1.2)
    monkeypatch.setattr(P, "LOW_BAND_SPEED_FREE", True)
    r = analyze_array(y, FS, with_orders=False)
    assert not r.extra["speed_reliable"]
    assert not r.verdict.detected


def test_without_a_speed_unequal_flanks_are_read_on_the_firing_period(rng, monkeypatch):
    """A double-sided rattle whose flanks fall at 0.3 and 0.75 of each firing period (3 deg CA of flight scatter) is
    most periodic at twice the firing rate, where its intervals alternate (0.9 and 1.1 half periods): an idling
    engine's rate only as two flanks per firing, and significantly periodic at its half.  The lower band's own period
    is the firing period (the occupancy and the cycle are read there); taken at the half period it read "1599 rpm" or
    missed the occupancy (session-10 review S1, 4 of 6)."""
    from rattlediag.analysis import rattle as R

    with_step, without = [], []
    for _ in range(4):
        x, _n = _clicks(rng, 3.0)
        with_step.append(_own_period_events(x)[3] / F_FIRE)
        monkeypatch.setattr(R, "_double_sided_half", lambda f, *a: f)
        without.append(_own_period_events(x)[3] / F_FIRE)
        monkeypatch.undo()
    at_firing = int(np.sum(np.abs(np.array(with_step) - 1.0) < 0.03))
    assert at_firing >= 3, with_step  # one of four may stay at twice (its half not significantly periodic)
    assert at_firing > int(np.sum(np.abs(np.array(without) - 1.0) < 0.03)), without  # more than without the step


def test_without_a_speed_the_lower_band_is_off_by_default(rng, monkeypatch):
    """The speed-free lower band is off (pipeline.LOW_BAND_SPEED_FREE: a constant 200 Hz bearing train amplitude-
    modulated at its shaft, 6 dB, still passes its grid test): a bearing-like train through a stage is judged in the
    impact band, never rattle."""
    x = _bearing_train(rng, 200.0, snr_db=6.0)
    orig = P._speed_track

    def unreliable(*a, **k):
        track, _, w = orig(*a, **k)  # one estimate, not two
        return track, False, w

    monkeypatch.setattr(P, "_speed_track", unreliable)
    r = analyze_array(x, FS, with_orders=False)
    assert not r.extra["speed_reliable"] and r.to_dict()["rattle"]["evidence"] == "speed_free"
    assert r.impulsiveness["impact_band_Hz"] == list(HIGH) and not r.verdict.detected


@pytest.mark.xfail(strict=True, reason=(
    "known limit, why the speed-free lower band is off (session-11 review B1'): a constant 200 Hz bearing train "
    "amplitude-modulated at its 29.95 Hz shaft, 6 dB over the background, reads a grid scatter of 0.09-0.10, over "
    "GRID_MAX_SCATTER (0.09), which cannot rise (the impact model's rattle reads 0.104 and up): with the switch on "
    "seed 0 here is rattle p 0.93 (6 of seeds 0-23)"))
def test_without_a_speed_a_faint_shaft_modulated_bearing_is_set_aside(monkeypatch):
    for seed in range(8):
        r, _ = _free(_bearing_train(np.random.default_rng(seed), 200.0, snr_db=6.0), monkeypatch)
        assert not r.verdict.detected, (seed, r.verdict.probability)
