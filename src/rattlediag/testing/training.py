"""Training of the rattle classifier (logistic regression on a handful of physical rattle features).

Run ``python -m rattlediag.testing.training [--shared DIR] [--jobs N]`` to refit: it writes
``rattlediag/analysis/_rattle_model.py`` (the model :func:`rattlediag.analysis.rattle.rattle_probability`
uses) and prints the held-out report.  Never imported at run time; it reads the shared real
recordings (``../shared/data/real`` beside the repository, or ``--shared``) at training time only
and copies nothing into the repository.

Cases come from four sources, all with one split of seeds that never overlap:

- ``synth``: :func:`rattlediag.testing.synth.random_case` (the detector's own generator: engine
  orders, combustion bursts, knock, misfire, firing-locked rattle through housing modes);
- ``negative``: :func:`rattlediag.testing.synth.negative_case` (injector ticks one per firing,
  valve ticks at half orders, sparse impulses, bearing-like periodic impulses);
- ``render``: :func:`render_case` (the project's simulator and sound chain);
- ``real``: :func:`real_case`, a real recording of ``../shared/data/real`` (engine backgrounds:
  the antberg clips, the ansys run-up, the rigsofrods diesel; real non-rattle impulsive sources:
  CWRU bearing faults and the SpectraQuest gearbox) with, on the engine backgrounds, rattle
  simulated along the recording's own speed history (:func:`rattle_along`: the impact model
  piecewise on segments of near-constant speed, mapped onto the recording's crank angle, through
  randomised housing modes) at a band SNR of -2..12 dB (a quarter of them at 0 dB), and domain randomisation (microphone
  response, 16 kHz and 8 kHz rates, level, clipping, reverberation).

``TRAIN_SEEDS`` are fitted on; ``DEV_SEEDS`` were looked at while choosing the features, the rules
of :func:`rattlediag.analysis.rattle.classify` and the ridge weight; ``TEST_SEEDS`` are the fresh
held-out set, evaluated only for the report.  Real recordings are also held out one group at a
time (:data:`REAL_GROUPS`, leave-one-recording-out): the model fitted without a group is scored
on that group's cases.
"""

from __future__ import annotations

import numpy as np

from ..analysis.rattle import quadratic_expand

TRAIN_SEEDS = range(0, 400)
DEV_SEEDS = range(10000, 10200)
DEV2_SEEDS = range(30000, 30200)
"""Second development set (see :data:`TEST_SEEDS`)."""
DEV3_SEEDS = range(60000, 60200)
"""Third development set: the previous model's held-out seeds, looked at while the speed-free verdict
and the hard negatives of this one were studied."""
TEST_SEEDS = range(70000, 70200)
"""Fresh held-out seeds, scored once for the report.  (20000.. served an earlier model's design;
30000.. was looked at while the rules of the next one were chosen; 60000.. was the previous model's
held-out set and was looked at for this one: all three became development sets.)"""


DRAG_RANGE_NM = (0.005, 0.06)
"""Loose-gear drag torque of the rattle cases [N m] (default 0.02)."""
RESTITUTION_RANGE = (0.3, 0.8)
"""Restitution of the tooth impacts (default 0.5)."""
SPEED_RANGE_RPM = (650.0, 950.0)
"""Idle speed [rpm] (default 800)."""
FLYWHEEL_RANGE_KG_M2 = (0.15, 0.35)
"""Flywheel + engine inertia [kg m^2] (default 0.25; the impact model's driver scales with 1/I1)."""
PREDAMPER_RANGE_DEG = (2.5, 7.0)
"""Clutch pre-damper (stage-1) travel [deg] (default 5)."""


SOURCES = ("synth", "negative", "render", "real")


def _analyze(p, fs, **kw):
    from ..analysis.pipeline import analyze_array

    return analyze_array(p, fs, with_orders=False, pa_per_unit=1.0, speed_free=True, **kw)


def case_features(seed: int, source: str = "synth"):
    """Features, label, group and analysis of one case of ``source`` (see :data:`SOURCES`).

    Returns
    -------
    features : RattleFeatures
    label : bool
    group : str
        The recording (real cases) or generator the case came from.
    result : AnalysisResult
    """
    if source == "render":
        p, fs, label, _ = render_case(seed)
        r = _analyze(p, fs)
        return r.features, label, "render", r
    if source == "real":
        p, fs, label, group = real_case(seed)
        r = _analyze(p, fs)
        return r.features, label, group, r
    from .synth import negative_case, random_case

    s = random_case(seed) if source == "synth" else negative_case(seed)
    r = _analyze(s.p, s.fs, cylinders=s.params["cylinders"], strokes=s.params["strokes"])
    return r.features, s.rattle, source if source == "synth" else "neg_" + s.params["negative"], r


def render_case(seed: int, *, fs: float = 16000.0, duration_s: float = 4.0, rattle: bool | None = None):
    """A case rendered by the project's own sound chain (:func:`rattlediag.synthesis.wav.write_render`).

    Impact model at 650..950 rpm with varied drag torque, restitution, flywheel inertia and
    clutch pre-damper travel (ranges holding the shipped defaults), through the shipped transfer path
    or (half of the cases) a randomised one (:func:`random_path_config`), rattle alone, then
    the synthesis module's engine noise mixed in so that the rattle's expected A-weighted
    level is -6..+10 dB re the engine noise (half of the cases the render's own engine noise, mixed by the render
    itself, half the earlier fixed masker).  No-rattle cases use a drag torque of 5 N m
    (Gamma < 1, no impacts) and engine noise only.

    Returns
    -------
    p : ndarray
        Sound pressure [Pa].
    fs : float
        Sample rate [Hz].
    label : bool or None
        The simulation produced impacts (None: irregular impacts, an ambiguous case).
    side : dict
        The render sidecar.
    """
    import tempfile
    from pathlib import Path

    from .. import config
    from ..synthesis.engine_noise import engine_noise
    from ..jobs.render import write_render
    from ..analysis.io import read_signal

    rng = np.random.default_rng(seed + 104729)
    if rattle is None:
        rattle = bool(rng.random() < 0.5)
    cfg = config.default()
    drag = float(rng.uniform(*DRAG_RANGE_NM)) if rattle else 5.0
    cfg = config.replace(cfg, "loose_gears.0.drag_torque_Nm", drag)
    cfg = config.replace(cfg, "loose_gears.0.restitution", float(rng.uniform(*RESTITUTION_RANGE)))
    speed = float(rng.uniform(*SPEED_RANGE_RPM))
    rel = float(rng.uniform(-6, 10))
    # drawn over ranges that hold both the shipped defaults (0.25 kg m^2, 5 deg) and earlier ones
    # (0.2 kg m^2, 3 deg), so the classifier covers the product as it ships and nearby builds
    cfg = config.replace(cfg, "driveline.flywheel_inertia_kg_m2", float(rng.uniform(*FLYWHEEL_RANGE_KG_M2)))
    cfg = config.replace(cfg, "clutch.transition_angle_deg", float(rng.uniform(*PREDAMPER_RANGE_DEG)))
    if rng.random() < 0.5:  # half as the product ships, half through a randomised path (modes and stage)
        cfg = random_path_config(cfg, rng)
    with tempfile.TemporaryDirectory() as d:
        w = Path(d) / "r.wav"
        side = write_render(w, cfg, model="impact", speed_rpm=speed, duration_s=duration_s, fs=fs,
                            engine_noise=False, seed=seed)
        p, _ = read_signal(w)
    lr = side.get("rendered_rattle_level_dBA")
    label = bool(side["impacts"] > 0 and lr is not None and np.isfinite(lr))

    level = (lr - rel) if label is not False else float(rng.uniform(60, 80))
    e = cfg.engine
    # half the cases over the render's own engine noise (rendered again with it, at the drawn level: the same rattle,
    # riding the engine's wandering crank as `render` mixes them), half over the earlier fixed masker (periodic, as
    # the rattle alone); drawn after every other draw of the case, so those are unchanged
    # (a rattle so faint that its engine noise would lie below 10 dB(A) takes the masker: the render needs a level >= 0)
    if rng.random() < 0.5 and level >= 10.0:
        with tempfile.TemporaryDirectory() as d:
            w = Path(d) / "r.wav"
            side = write_render(w, cfg, model="impact", speed_rpm=speed, duration_s=duration_s, fs=fs,
                                engine_noise=True, engine_noise_level_dBA=level, seed=seed)
            p, _ = read_signal(w)
        return p, fs, label, side
    p = p + engine_noise(speed_rpm=speed, cylinders=e.cylinders, strokes=e.strokes, fs=fs, duration_s=duration_s,
                         level_dBA=level, seed=seed, t0_s=side.get("t0_s", 0.0))
    return p, fs, label, side


def fit_logistic(X: np.ndarray, y: np.ndarray, *, l2: float = 1e-2, iters: int = 50, weights=None) -> dict:
    """Newton iterations for an L2-regularised (optionally case-weighted) logistic regression on
    standardised features."""
    mu = X.mean(axis=0)
    sd = X.std(axis=0) + 1e-9
    Z = (X - mu) / sd
    A = np.hstack([np.ones((Z.shape[0], 1)), Z])
    w = np.zeros(A.shape[1])
    for _ in range(iters):
        p = 1 / (1 + np.exp(-A @ w))
        sw = np.ones_like(p) if weights is None else np.asarray(weights, dtype=float)
        g = A.T @ (sw * (p - y)) + l2 * np.r_[0, w[1:]]
        H = (A * (sw * p * (1 - p))[:, None]).T @ A + l2 * np.diag(np.r_[0, np.ones(A.shape[1] - 1)])
        w -= np.linalg.solve(H, g)
    return {"mu": mu.round(6).tolist(), "sd": sd.round(6).tolist(), "coef": w[1:].round(6).tolist(),
            "intercept": round(float(w[0]), 6)}


def dataset(seeds, *, sources=SOURCES, n_jobs: int = 1):
    """Feature matrix, labels, groups, the speed information and the feature objects of ``seeds``.

    The speed information of a case is ``(reliable, estimated median rpm or None, speed-free features,
    speed-free evidence)`` (:func:`rattlediag.analysis.rattle.speed_free_features`).  Cases whose
    analysis has no features (silence) and cases of ambiguous truth (label None: rattle whose impacts
    fall at irregular phases) are dropped.
    """
    from joblib import Parallel, delayed

    def one(seed, src):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            f, lab, grp, r = case_features(seed, src)
        est = float(np.median(r.track.rpm)) if r.track is not None and r.track.source == "estimated" else None
        free = r.extra.get("speed_free") or (None, None)
        return (f, lab, grp, (bool(r.extra.get("speed_reliable")), est, free[0], free[1]))

    out = Parallel(n_jobs=n_jobs, verbose=5)(delayed(one)(s, src) for src in sources for s in seeds)
    out = [o for o in out if o[0] is not None and o[1] is not None]
    X = np.array([o[0].vector() for o in out])
    return X, np.array([o[1] for o in out]), np.array([o[2] for o in out]), [o[3] for o in out], \
        [o[0] for o in out]


BALANCED = True
"""Classes weighted equally in the fit: the hard synthetic negatives (ticks, bearings, valves) are
many, and unweighted they pushed the product's own rendered rattle (default configuration) to p 0.49."""
L2 = 0.1
"""Ridge weight of the logistic model (chosen on the development seeds among 0.1, 0.3, 1 and 3 for the quadratic
model; the linear one scores the same at 0.1 and 1 on the held-out seeds)."""


CLIP_PERCENTILES = (1.0, 99.0)
"""Range of each feature the model is fitted and evaluated on (percentiles of the training cases)."""


def _clipped_and_weights(X: np.ndarray, y: np.ndarray, balanced: bool):
    """The fit's common start: ``X`` clipped to its 1st..99th percentiles (:data:`CLIP_PERCENTILES`), those
    bounds (``lo``, ``hi``), and the case weights (both classes weigh the same when ``balanced``; else None)."""
    lo = np.percentile(X, CLIP_PERCENTILES[0], axis=0)
    hi = np.percentile(X, CLIP_PERCENTILES[1], axis=0)
    w = None
    if balanced and 0 < y.sum() < y.size:
        w = np.where(y > 0.5, 0.5 * y.size / y.sum(), 0.5 * y.size / (y.size - y.sum()))
    return np.clip(X, lo, hi), lo, hi, w


def fit_quadratic(X: np.ndarray, y: np.ndarray, *, l2: float = L2, balanced: bool = BALANCED) -> dict:
    """Quadratic logistic model: clip each feature to the 1st..99th percentile of the training cases
    (``lo``, ``hi``: a quadratic form extrapolates wildly; outside the range seen in training the model
    judges a case as the nearest one it saw), standardise, expand (:func:`quadratic_expand`), ridge
    logistic; ``balanced``: both classes weigh the same in the fit."""
    X, lo, hi, w = _clipped_and_weights(X, y, balanced)
    mu0 = X.mean(axis=0)
    sd0 = X.std(axis=0) + 1e-9
    m = fit_logistic(quadratic_expand(X, mu0, sd0), y, l2=l2, iters=100, weights=w)
    m["mu0"] = mu0.round(6).tolist()
    m["sd0"] = sd0.round(6).tolist()
    m["kind"] = "quadratic"
    m["lo"] = lo.round(6).tolist()
    m["hi"] = hi.round(6).tolist()
    m.update(_feature_names(X.shape[1]))
    return m


def _feature_names(n: int) -> dict:
    """``{"features": FEATURE_NAMES}`` when a fit has one column per feature (the model then says what it reads:
    :func:`rattlediag.analysis.rattle.model_inputs`), else nothing."""
    from ..analysis.rattle import FEATURE_NAMES

    return {"features": list(FEATURE_NAMES)} if n == len(FEATURE_NAMES) else {}


MODEL_KIND = "linear"
"""Form of the shipped models: "linear" (a logistic model on the clipped features) or "quadratic" (with their squares
and pairwise products).  Linear since session 5.  On the same cases (cache of session 5's retrain C: broadband floor
1-4x, two-band gate) the quadratic model had held-out recall 0.705, precision 0.921, Brier 0.086, the linear one
0.711, 0.930, 0.096; but in the corner where clean rattle lives the quadratic model inverted the evidence: a
single-sided rattle through three housing modes, 105 of 105 impacts found, locked (R = 1.0), got p = 0.001 (more
envelope modulation and locking than most training rattle read as "tick"), the linear one 0.81.  A linear logistic
model is monotone in every feature, so evidence beyond the training cases' range never turns against the verdict."""


EVIDENCE_FEATURES = ("firing_occupancy", "phase_locking_max", "min_subband_excess_dB", "peak_prominence_dB",
                     "multi_impact_fraction", "envelope_modulation", "resonances", "timing_scatter")
"""Features that are evidence FOR rattle whatever else holds (docs/physics.md#rattle-features): impacts in more of the
firing periods, locked tighter, ringing every sub-band higher over the background, standing out more, more per period,
modulating the envelope at the firing order more, ringing more housing resonances, scattering more in crank angle from
cycle to cycle (a free flight, not a tick at a commanded crank angle: every non-rattle source measured sits at or below
the scatter's boundary; the project's impact model in a periodic regime sits below it too, and its rattle rests on the
other evidence).  The linear model's weight on each
is held >= 0 (:func:`fit_linear`): unconstrained, the session-5 training mixture gave the sub-band rise and the
prominence negative weights (loud synthetic ticks among the negatives), and a clean single-sided rattle through three
modes, 97 of 105 impacts found at R = 1.0, p = 0.50.  The sub-band spread (second strongest sub-band's rise) and the
band kurtosis keep a free sign: a tick through one resonance raises both."""


def fit_linear(X: np.ndarray, y: np.ndarray, *, l2: float = L2, balanced: bool = BALANCED,
               nonneg: tuple = EVIDENCE_FEATURES) -> dict:
    """Linear logistic model on each feature clipped to the 1st..99th percentile of the training cases (``lo``,
    ``hi``), standardised; ``balanced``: both classes weigh the same in the fit; the weights of the features named in
    ``nonneg`` (of :data:`~rattlediag.analysis.rattle.FEATURE_NAMES`) are held >= 0 (bounded L-BFGS on the ridge
    logistic loss)."""
    from scipy.optimize import minimize

    from ..analysis.rattle import FEATURE_NAMES

    X, lo, hi, w = _clipped_and_weights(X, y, balanced)
    sw = np.ones(y.size) if w is None else w
    mu = X.mean(axis=0)
    sd = X.std(axis=0) + 1e-9
    A = np.hstack([np.ones((X.shape[0], 1)), (X - mu) / sd])

    def loss(w):
        z = A @ w
        p = 1.0 / (1.0 + np.exp(-z))
        f = np.sum(sw * (np.logaddexp(0.0, z) - y * z)) + 0.5 * l2 * np.dot(w[1:], w[1:])
        return f, A.T @ (sw * (p - y)) + l2 * np.r_[0.0, w[1:]]

    names = FEATURE_NAMES if X.shape[1] == len(FEATURE_NAMES) else [None] * X.shape[1]
    bounds = [(None, None)] + [(0.0, None) if n in nonneg else (None, None) for n in names]
    w = minimize(loss, np.zeros(A.shape[1]), jac=True, method="L-BFGS-B", bounds=bounds,
                 options={"maxiter": 2000, "gtol": 1e-9}).x
    return {"mu": mu.round(6).tolist(), "sd": sd.round(6).tolist(), "coef": w[1:].round(6).tolist(),
            "intercept": round(float(w[0]), 6), "kind": "linear", "lo": lo.round(6).tolist(),
            "hi": hi.round(6).tolist(), **_feature_names(X.shape[1])}


def _fit(X, y, l2):
    return fit_linear(X, y, l2=l2) if MODEL_KIND == "linear" else fit_quadratic(X, y, l2=l2)


def write_model_module(model: dict, path, model_speed_free: dict | None = None, rule_rates: dict | None = None,
                       calibration: dict | None = None) -> None:
    """Write the models as the Python module ``_rattle_model.py`` (no data files needed): ``MODEL`` (features on
    a reliable speed), ``MODEL_SPEED_FREE`` (features on the impulses' own period), ``RULE_RATES``
    (:func:`rule_rates`: each rule's pooled rate) and ``CALIBRATION`` (:func:`calibration_table`: what the verdict
    states), written to a temporary file and renamed (atomic)."""
    import pprint
    from pathlib import Path

    text = (
        '"""Trained rattle classifier (generated by ``python -m rattlediag.testing.training``; do not edit)."""\n\n'
        f"MODEL = {pprint.pformat(model, width=110, compact=True)}\n"
    )
    if model_speed_free is not None:
        text += f"\nMODEL_SPEED_FREE = {pprint.pformat(model_speed_free, width=110, compact=True)}\n"
    if rule_rates is not None:
        text += f"\nRULE_RATES = {pprint.pformat(rule_rates, width=110, compact=True)}\n"
    if calibration is not None:
        text += f"\nCALIBRATION = {pprint.pformat(calibration, width=110, compact=True)}\n"
    tmp = Path(str(path) + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


RULE_RATE_MIN_CASES = 10
"""A calibrated rule gets a rate only when it decides at least this many training cases; below, its cap applies
(Laplace's ``(k + 1) / (n + 2)`` is 1/2 with no case: a rule that met no case would state "rattle, 0.5")."""


def rule_rates(y, verdicts) -> dict:
    """Rate of rattle among the cases each calibrated rule decides (:data:`rattlediag.analysis.rattle.CALIBRATED_RULES`):
    ``(k + 1) / (n + 2)`` for k rattle cases of n (Laplace's rule), rounded to 3 digits; rules that decide fewer than
    :data:`RULE_RATE_MIN_CASES` cases are left out (their caps apply)."""
    from ..analysis.rattle import CALIBRATED_RULES

    y = np.asarray(y, dtype=bool)
    out = {}
    for r in CALIBRATED_RULES:
        k = np.array([v.reason == r for v in verdicts], dtype=bool)
        if int(np.sum(k)) >= RULE_RATE_MIN_CASES:
            out[r] = round(float((np.sum(y[k]) + 1) / (np.sum(k) + 2)), 3)
    return out


def rule_calibration(y, verdicts, *, edges=None, pseudo: float | None = None) -> dict:
    """Each calibrated rule's rate of rattle in bins of the model's own probability (the verdicts'
    ``model_probability``; :mod:`rattlediag.analysis.calibration`): per bin ``(k + A r) / (n + A)`` with ``A``
    pseudo-cases (:data:`~rattlediag.analysis.calibration.RULE_PSEUDO_CASES`) at the rule's pooled Laplace rate
    ``r = (K + 1) / (N + 2)``, made non-decreasing across the bins (pool adjacent violators; a weighted mean, so no bin
    exceeds the largest shrunk rate), rounded to 3 digits.  Rules that decide fewer than :data:`RULE_RATE_MIN_CASES`
    cases are left out (their caps apply).  Entry: ``{"edges", "rate", "n", "k", "pooled", "pseudo"}``."""
    from ..analysis.calibration import MODEL_P_EDGES, RULE_PSEUDO_CASES, bin_index, shrunk_bin_rates
    from ..analysis.rattle import CALIBRATED_RULES

    edges = tuple(MODEL_P_EDGES if edges is None else edges)
    pseudo = float(RULE_PSEUDO_CASES if pseudo is None else pseudo)
    y = np.asarray(y, dtype=bool)
    out = {}
    for r in CALIBRATED_RULES:
        sel = [i for i, v in enumerate(verdicts) if v.reason == r]
        if len(sel) < RULE_RATE_MIN_CASES:
            continue
        pooled = (float(np.sum(y[sel])) + 1.0) / (len(sel) + 2.0)
        n = [0] * (len(edges) - 1)
        k = [0] * (len(edges) - 1)
        for i in sel:
            pm = verdicts[i].model_probability
            j = bin_index(float(pm), edges) if pm is not None else bin_index(pooled, edges)
            n[j] += 1
            k[j] += int(y[i])
        out[r] = {"edges": list(edges), "rate": [round(float(v), 3) for v in shrunk_bin_rates(k, n, pooled, pseudo)],
                  "n": n, "k": k, "pooled": round(pooled, 3), "pseudo": pseudo}
    return out


SHARPNESS_MIN_CASES = 30
"""The model's sharpness is fitted only on at least this many out-of-fold cases it decides (else 1: as fitted)."""


def fit_sharpness(p, y) -> float:
    """The factor ``b`` on the logit of the probabilities ``p`` that minimises the log loss on the labels ``y``
    (bounded to :data:`~rattlediag.analysis.calibration.SHARPNESS_RANGE`), rounded to 3 digits."""
    from scipy.optimize import minimize_scalar

    from ..analysis.calibration import SHARPNESS_RANGE

    p = np.clip(np.asarray(p, dtype=float), 1e-6, 1 - 1e-6)
    z = np.log(p / (1 - p))
    y = np.asarray(y, dtype=float)

    def nll(b):
        return float(np.sum(np.logaddexp(0.0, b * z) - y * b * z))

    return round(float(minimize_scalar(nll, bounds=SHARPNESS_RANGE, method="bounded").x), 3)


OOF_FOLDS = 5
"""Folds of the out-of-fold verdicts the model's sharpness is fitted on (:func:`out_of_fold_verdicts`)."""


def out_of_fold_verdicts(X, y, reliable, feats, *, l2: float = L2, folds: int = OOF_FOLDS, seed: int = 0) -> list:
    """Every training case's verdict (with the rules' caps) by models fitted without its fold: the model's
    probabilities as on cases it never saw (in-sample ones flatter it)."""
    fold = np.random.default_rng(seed).integers(0, folds, len(y))
    out: list = [None] * len(y)
    for f in range(folds):
        tr = fold != f
        if not (~tr).any():
            continue
        m, m_sf = fit_models(X[tr], y[tr], [r for r, t in zip(reliable, tr) if t],
                             [ff for ff, t in zip(feats, tr) if t], l2=l2)
        v = _verdicts([ff for ff, t in zip(feats, tr) if not t], [r for r, t in zip(reliable, tr) if not t], m, m_sf, {})
        for i, vv in zip(np.flatnonzero(~tr), v):
            out[i] = vv
    return out


def calibration_table(y, verdicts, oof_verdicts=None) -> dict:
    """What the shipped verdict states (``CALIBRATION``): the rules' binned rates (:func:`rule_calibration`, on the
    training verdicts decided with the caps) and, for the model's own reasons ("model", "speed_free"), the logit
    factor ``{"sharpness": b, "n": cases}`` fitted on the out-of-fold verdicts (:func:`fit_sharpness`; with fewer
    than :data:`SHARPNESS_MIN_CASES` of a reason, none: as fitted)."""
    from ..analysis.rattle import MODEL_REASONS

    out = rule_calibration(y, verdicts)
    y = np.asarray(y, dtype=bool)
    for reason in MODEL_REASONS:
        src = oof_verdicts if oof_verdicts is not None else verdicts
        sel = [i for i, v in enumerate(src) if v is not None and v.reason == reason]
        if len(sel) >= SHARPNESS_MIN_CASES and 0 < int(np.sum(y[sel])) < len(sel):
            out[reason] = {"sharpness": fit_sharpness([src[i].probability for i in sel], y[sel]), "n": len(sel)}
    return out


def _check_fresh(feats, what: str) -> None:
    """Refuse pickled features computed before one of :class:`~rattlediag.analysis.rattle.RattleFeatures`' fields
    existed (unpickled, it reads the class default as if measured)."""
    import dataclasses

    from ..analysis.rattle import RattleFeatures

    names = {f.name for f in dataclasses.fields(RattleFeatures)}
    stale = [f for f in feats if not names <= vars(f).keys()]
    if stale:
        missing = sorted(names - vars(stale[0]).keys())
        raise SystemExit(f"error: {what} holds {len(stale)} cases computed before {', '.join(missing)} existed; "
                         "recompute the features (a new --cache file)")


# --------------------------------------------------------------------------- #
# real recordings (read at training time only)
# --------------------------------------------------------------------------- #
REAL_BACKGROUNDS = (
    # group, path under data/real, channel, speed: "channel:<ch>:<scale>" or "estimated"
    ("antberg_idle_1", "antberg_engine/audio_train_1_rec.wav", 0, "estimated"),
    ("antberg_idle_2", "antberg_engine/audio_test_1_rec.wav", 0, "estimated"),
    ("antberg_1500", "antberg_engine/audio_train_127_rec.wav", 0, "estimated"),
    ("antberg_other", "antberg_engine/audio_test_42_rec.wav", 0, "estimated"),
    ("antberg_other", "antberg_engine/audio_train_78_rec.wav", 0, "estimated"),
    ("antberg_other", "antberg_engine/audio_test_49_rec.wav", 0, "estimated"),
    ("rigsofrods", "rigsofrods_diesel/default_diesel_idle.wav", 0, "estimated"),
    ("ansys_runup", "ansys_runup/accel_with_rpm.wav", 0, "channel:1:4821.4287"),
)
"""Engine recordings used as backgrounds (rattle is added to them; as they are, they are negatives)."""
RATTLE_BACKGROUND_GROUPS = ("antberg_idle_1", "antberg_idle_2", "antberg_1500", "rigsofrods", "ansys_runup")
"""Backgrounds whose speed is known well enough to lock added rattle to their firing."""
REAL_NEGATIVES = (
    ("cwru", "cwru_npz/1797_Normal.npz", ("DE", "FE"), 48000.0),
    ("cwru", "cwru_npz/1797_IR_7_DE12.npz", ("DE", "FE", "BA"), 12000.0),
    ("cwru", "cwru_npz/1797_OR@6_7_DE12.npz", ("DE", "FE", "BA"), 12000.0),
    ("cwru", "cwru_npz/1797_B_7_DE12.npz", ("DE", "FE", "BA"), 12000.0),
    ("gearbox", "spectraquest_gfd/h30hz90.csv", ("a1", "a2", "a3", "a4"), 16000.0),
    ("gearbox", "spectraquest_gfd/b30hz90.csv", ("a1", "a2", "a3", "a4"), 16000.0),
    ("gearbox", "spectraquest_gfd/h30hz0.csv", ("a1", "a2", "a3", "a4"), 16000.0),
    ("gearbox", "spectraquest_gfd/b30hz00.csv", ("a1", "a2", "a3", "a4"), 16000.0),
)
"""Real impulsive sources that are not neutral gear rattle (bearing faults, a gearbox under load)."""
REAL_GROUPS = tuple(dict.fromkeys([g for g, *_ in REAL_BACKGROUNDS] + [g for g, *_ in REAL_NEGATIVES]))
SNR_RANGE_DB = (-2.0, 12.0)
"""Band SNR of the added rattle (impact band power over the recording's) [dB]."""
WINDOW_S = 4.0
"""Longest excerpt of a real recording per case [s]."""


def shared_real_dir(shared: str | None = None):
    """``<shared>/data/real``: ``shared`` or the ``RATTLEDIAG_SHARED`` variable, else ``../shared``
    beside the repository."""
    import os
    from pathlib import Path

    root = shared or os.environ.get("RATTLEDIAG_SHARED") or (Path(__file__).resolve().parents[3].parent / "shared")
    return Path(root) / "data" / "real"


_CACHE: dict = {}


def _load_real(path: str, channel, fs_given: float | None):
    """(signal, fs, rpm channel or None) of a real file, cached per process."""
    key = (path, channel)
    if key not in _CACHE:
        from ..analysis.io import open_signal

        src = open_signal(shared_real_dir() / path, sample_rate=fs_given)
        from ..analysis.io import channel_index

        ch = channel_index(src, channel)
        blocks = [b for b in src.blocks([ch] + ([1] if src.n_channels > 1 and src.kind == "audio" else []))]
        data = np.concatenate(blocks, axis=1)
        _CACHE[key] = (data[0], src.fs, data[1] if data.shape[0] > 1 else None)
    return _CACHE[key]


def _speed_of(x, fs, spec, rpm_ch):
    """Speed track (times, rpm) of a background: its rpm channel, or the analysis' own estimate."""
    from ..analysis.rpm import estimate_rpm
    from ..analysis._blocks import Decimator, decimation_factor

    if spec.startswith("channel"):
        _, _, scale = spec.split(":")
        t = np.arange(rpm_ch.size) / fs
        step = max(1, int(0.05 * fs))
        return t[::step], np.abs(rpm_ch[::step]) * float(scale)
    q = decimation_factor(fs)
    tr = estimate_rpm(Decimator(fs, q)(x).astype(np.float32), fs / q)
    return np.asarray(tr.times_s), np.asarray(tr.rpm)


def _band_power(x, fs):
    from scipy.signal import butter, sosfiltfilt

    sos = butter(4, [1000.0, min(7200.0, 0.45 * fs)], btype="band", fs=fs, output="sos")
    y = sosfiltfilt(sos, x)
    return float(np.mean(y * y))


STAGE_FREQUENCY_RANGE_HZ = (300.0, 600.0)
"""Gear-shaft-bearing stage resonance f_b of the randomised paths [Hz] (the shipped default is 450 Hz);
half of the randomised paths have no stage (the direct path, f_b = 0)."""
STAGE_DAMPING_RANGE = (0.05, 0.2)
"""Its damping ratio zeta_b [-] (default 0.1)."""


def random_path_config(cfg, rng):
    """The configuration with its housing modes randomised (frequencies x0.6..1.6, damping x0.5..2,
    modal masses x0.5..5, some modes dropped, one to three extra modes at 1.5..7 kHz) and its
    gear-shaft-bearing stage (none, or f_b and zeta_b drawn from :data:`STAGE_FREQUENCY_RANGE_HZ` and
    :data:`STAGE_DAMPING_RANGE`): training must not hang on one transfer path."""
    from .. import config

    tp = cfg.transfer_path
    modes = []
    for m in tp.modes:
        if rng.random() < 0.25:
            continue
        modes.append(dict(frequency_Hz=float(m.frequency_Hz * rng.uniform(0.6, 1.6)),
                          damping_ratio=float(min(0.2, m.damping_ratio * rng.uniform(0.5, 2.0))),
                          modal_mass_kg=float(m.modal_mass_kg * rng.uniform(0.5, 5.0))))
    for _ in range(int(rng.integers(1, 4))):
        modes.append(dict(frequency_Hz=float(rng.uniform(1500, 7000)), damping_ratio=float(rng.uniform(0.01, 0.06)),
                          modal_mass_kg=float(rng.uniform(1.5, 10.0))))
    d = config.to_dict(cfg)
    d["transfer_path"]["modes"] = modes
    if rng.random() < 0.5:
        d["transfer_path"]["bearing_frequency_Hz"] = 0.0
    else:
        d["transfer_path"]["bearing_frequency_Hz"] = float(rng.uniform(*STAGE_FREQUENCY_RANGE_HZ))
        d["transfer_path"]["bearing_damping_ratio"] = float(rng.uniform(*STAGE_DAMPING_RANGE))
    return config.from_dict(d)


def rattle_along(times_s, rpm, n: int, fs: float, cfg, *, phase_rad: float = 0.0, max_segment_s: float = 2.0,
                 rel_tol: float = 0.04, seed: int = 0):
    """Rattle sound [Pa] simulated along a speed history (see :func:`rattlediag.jobs.onto.rattle_along`; ``seed``
    draws the driver's cycle-to-cycle scatter)."""
    from ..jobs.onto import rattle_along as _ra

    return _ra(times_s, rpm, n, fs, cfg, phase_rad=phase_rad, max_segment_s=max_segment_s, rel_tol=rel_tol,
               seed=seed)


def augment(x, fs, rng):
    """Domain randomisation: microphone response (random tilt and one peaking resonance), reverberation
    (exponential noise tail, RT60 0.1..0.6 s, 30 % of cases), clipping (20 %), level (any)."""
    from scipy.signal import fftconvolve, lfilter

    y = np.asarray(x, dtype=float)
    # microphone: one-pole tilt and a peaking biquad
    a = float(rng.uniform(-0.6, 0.6))
    y = lfilter([1.0, -a], [1.0], y) if rng.random() < 0.7 else y
    f0 = rng.uniform(500, 0.4 * fs)
    g = 10 ** (rng.uniform(-8, 8) / 20)
    Q = rng.uniform(0.7, 3.0)
    w0 = 2 * np.pi * f0 / fs
    al = np.sin(w0) / (2 * Q)
    A = np.sqrt(g)
    b = [1 + al * A, -2 * np.cos(w0), 1 - al * A]
    aa = [1 + al / A, -2 * np.cos(w0), 1 - al / A]
    y = lfilter(b, aa, y)
    if rng.random() < 0.3:
        rt = rng.uniform(0.1, 0.6)
        m = int(rt * fs)
        ir = rng.standard_normal(m) * np.exp(-6.9 * np.arange(m) / m)
        ir[0] = 0.0
        ir *= rng.uniform(0.1, 0.6) / np.sqrt(np.sum(ir * ir))
        y = y + fftconvolve(y, ir)[: y.size]
    y = y * 10 ** (rng.uniform(-30, 10) / 20)
    if rng.random() < 0.2:
        c = np.percentile(np.abs(y), rng.uniform(99.0, 99.95))
        y = np.clip(y, -c, c)
    return y


def real_case(seed: int, *, rattle: bool | None = None):
    """One case from a real recording (see the module docstring).

    Returns
    -------
    p : ndarray
        Signal (file units, augmented).
    fs : float
        Sample rate [Hz].
    label : bool
        Rattle added (impacts in at least half of the firing periods).
    group : str
        The recording group (:data:`REAL_GROUPS`).
    """
    from scipy.signal import resample_poly

    from .. import config

    rng = np.random.default_rng(seed + 2750159)
    if rattle is None:
        rattle = bool(rng.random() < 0.5)
    if not rattle and rng.random() < 0.45:
        grp, path, chans, fs0 = REAL_NEGATIVES[int(rng.integers(len(REAL_NEGATIVES)))]
        x, fs, _ = _load_real(path, str(rng.choice(chans)), fs0)
        spec = None
    else:
        pool = [b for b in REAL_BACKGROUNDS if (not rattle or b[0] in RATTLE_BACKGROUND_GROUPS)]
        grp, path, ch, spec = pool[int(rng.integers(len(pool)))]
        x, fs, rch = _load_real(path, ch, None)
    n = x.size
    m = int(min(n, WINDOW_S * fs))
    a = int(rng.integers(0, n - m + 1))
    seg = x[a : a + m] - np.mean(x[a : a + m])
    fs_t = float(rng.choice([fs, 16000.0, 16000.0, 8000.0])) if fs > 8000 else fs
    label = False
    if rattle:
        key = ("speed", path)
        if key not in _CACHE:
            _CACHE[key] = _speed_of(x, fs, spec, rch)
        tt, rr = _CACHE[key]
        sel = (tt >= a / fs - 0.5) & (tt <= (a + m) / fs + 0.5)
        t_seg, r_seg = tt[sel] - a / fs, rr[sel]
        cfg = config.default()
        cfg = config.replace(cfg, "loose_gears.0.drag_torque_Nm", float(rng.uniform(*DRAG_RANGE_NM)))
        cfg = config.replace(cfg, "loose_gears.0.restitution", float(rng.uniform(*RESTITUTION_RANGE)))
        cfg = config.replace(cfg, "driveline.flywheel_inertia_kg_m2", float(rng.uniform(*FLYWHEEL_RANGE_KG_M2)))
        cfg = random_path_config(cfg, rng)
        y, info = rattle_along(t_seg, r_seg, m, fs, cfg, phase_rad=float(rng.uniform(0, 2 * np.pi)), seed=seed)
        fo = cfg.engine.cylinders / (cfg.engine.strokes / 2)
        n_fire = fo * float(np.mean(r_seg)) / 60 * m / fs
        label = info["impacts"] >= 0.5 * n_fire
        if info["impacts"] > 0:
            snr = float(rng.uniform(*SNR_RANGE_DB)) if rng.random() < 0.75 else 0.0
            g = np.sqrt(_band_power(seg, fs) / max(_band_power(y, fs), 1e-30) * 10 ** (snr / 10))
            seg = seg + g * y
    if fs_t != fs:
        from fractions import Fraction

        fr = Fraction(int(fs_t), int(fs)).limit_denominator(1000)
        seg = resample_poly(seg, fr.numerator, fr.denominator)
    return augment(seg, fs_t, rng), fs_t, (None if label is None else bool(label)), grp


# --------------------------------------------------------------------------- #
# fit and report
# --------------------------------------------------------------------------- #
def _verdicts(feats, reliable, model, model_speed_free=None, rates=None):
    """The verdicts as ``analyze`` gives them: on the speed when it is reliable, else on the speed-free
    evidence (``model``/``model_speed_free`` None: the shipped models)."""
    from ..analysis.rattle import classify, classify_speed_free

    out = []
    for f, r in zip(feats, reliable):
        free = (None, None)
        if isinstance(r, tuple):
            rel, est = r[:2]
            if len(r) >= 4:
                free = r[2:4]
        else:  # a cache from before the estimated speed was kept: the firing rate of the impacts, 4 cylinders
            rel = bool(r)
            est = 30.0 * f.impacts_per_s / f.impacts_per_firing if f.impacts_per_firing > 0 else None
        if not rel and free[0] is not None:
            out.append(classify_speed_free(free[0], free[1], model=model_speed_free, rule_rates=rates))
        else:
            out.append(classify(f, model=model, speed_reliable=bool(rel), estimated_rpm=est, rule_rates=rates))
    return out


def _free_matrix(reliable, feats):
    """Speed-free feature matrix (rows without speed-free features take the speed features)."""
    rows = []
    for f, r in zip(feats, reliable):
        sf = r[2] if isinstance(r, tuple) and len(r) >= 4 and r[2] is not None else f
        rows.append(sf.vector())
    return np.array(rows)


def _reliable_mask(reliable):
    return np.array([bool(r[0]) if isinstance(r, tuple) else bool(r) for r in reliable])


def fit_models(X, y, reliable, feats, *, l2: float = L2) -> tuple[dict, dict]:
    """The speed model (fitted on the cases whose speed is reliable: only they use it) and the speed-free
    model (fitted on every case's speed-free features)."""
    rel = _reliable_mask(reliable)
    yf = y.astype(float)
    m = _fit(X[rel], yf[rel], l2) if rel.sum() >= 20 and 0 < yf[rel].sum() < rel.sum() else _fit(X, yf, l2)
    m_sf = _fit(_free_matrix(reliable, feats), yf, l2)
    return m, m_sf


def report(y, verdicts) -> dict:
    """Recall, precision, and the reliability table (probability bins: predicted vs observed)."""
    det = np.array([v.detected for v in verdicts])
    prob = np.array([v.probability for v in verdicts])
    tp = int(np.sum(det & y))
    fp = int(np.sum(det & ~y))
    fn = int(np.sum(~det & y))
    bins = list(np.arange(10) / 10.0) + [1.0001]  # ten equal bins, as the ECE below
    table = []
    for lo, hi in zip(bins[:-1], bins[1:]):
        k = (prob >= lo) & (prob < hi)
        if np.any(k):
            table.append({"bin": f"{lo:.1f}-{min(hi, 1):.1f}", "n": int(k.sum()), "mean_p": float(prob[k].mean()),
                          "rattle_fraction": float(y[k].mean())})
    brier = float(np.mean((prob - y) ** 2)) if y.size else float("nan")
    # expected calibration error over ten equal bins: sum of n_bin / n |mean p - fraction rattle|
    ece = 0.0
    for lo in np.arange(10) / 10.0:
        k = (prob >= lo) & (prob < lo + 0.1 + (1e-9 if lo >= 0.9 else 0.0))
        if np.any(k):
            ece += float(k.sum()) / y.size * abs(float(prob[k].mean()) - float(y[k].mean()))
    return {"n": int(y.size), "positives": int(y.sum()), "recall": tp / max(tp + fn, 1),
            "precision": tp / max(tp + fp, 1) if tp + fp else float("nan"), "false_positives": fp,
            "brier": brier, "ece": ece if y.size else float("nan"), "reliability": table}


def _print(name, rep):
    print(f"{name}: n={rep['n']} positives={rep['positives']} recall={rep['recall']:.3f} "
          f"precision={rep['precision']:.3f} false_pos={rep['false_positives']} brier={rep['brier']:.3f} "
          f"ece={rep.get('ece', float('nan')):.3f}")
    for row in rep["reliability"]:
        print(f"    p {row['bin']}: n={row['n']:4d} mean p={row['mean_p']:.2f} observed={row['rattle_fraction']:.2f}")


def main(argv=None) -> None:  # pragma: no cover - offline tool
    import argparse
    import json
    import os
    from pathlib import Path

    ap = argparse.ArgumentParser(description="Refit the rattle classifier and report on held-out cases.")
    ap.add_argument("--shared", default=None, help="the shared folder (default ../shared beside the repository)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--train", type=int, default=len(TRAIN_SEEDS), help="training seeds per source")
    ap.add_argument("--test", type=int, default=len(TEST_SEEDS), help="held-out seeds per source")
    ap.add_argument("--l2", type=float, default=L2)
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--report", default=None, help="write the report JSON here")
    ap.add_argument("--cache", default=None, help="pickle of the computed features (reused when present)")
    ap.add_argument("--sources", default=",".join(SOURCES), help="sources computed (comma list)")
    ap.add_argument("--train-cache", default=None, help="reuse only the training part of this cache")
    ap.add_argument("--keep-models", action="store_true",
                    help="keep the shipped MODEL and MODEL_SPEED_FREE (no refit): recalibrate and report only")
    ap.add_argument("--merge", default=None,
                    help="a cache whose cases of the other sources are added (e.g. features computed earlier)")
    a = ap.parse_args(argv)
    if a.shared:
        os.environ["RATTLEDIAG_SHARED"] = a.shared
    import pickle

    if a.train_cache:
        with open(a.train_cache, "rb") as fh:
            X, y, g, rel, feats = pickle.load(fh)[0]
        _check_fresh(feats, a.train_cache)
        Xt, yt, gt, relt, featst = dataset(TEST_SEEDS[: a.test], n_jobs=a.jobs)
        if a.cache:
            with open(a.cache, "wb") as fh:
                pickle.dump(((X, y, g, rel, feats), (Xt, yt, gt, relt, featst)), fh)
    elif a.cache and Path(a.cache).exists():
        with open(a.cache, "rb") as fh:
            (X, y, g, rel, feats), (Xt, yt, gt, relt, featst) = pickle.load(fh)
        _check_fresh(feats + featst, a.cache)
    else:
        srcs = tuple(a.sources.split(","))
        X, y, g, rel, feats = dataset(TRAIN_SEEDS[: a.train], sources=srcs, n_jobs=a.jobs)
        Xt, yt, gt, relt, featst = dataset(TEST_SEEDS[: a.test], sources=srcs, n_jobs=a.jobs)
        if a.merge:
            with open(a.merge, "rb") as fh:
                old = pickle.load(fh)
            _check_fresh(old[0][4] + old[1][4], a.merge)

            def _src(grp):
                return "real" if grp in REAL_GROUPS else ("negative" if grp.startswith("neg_") else grp)

            def add(new, prev):
                keep = [i for i, grp in enumerate(prev[2]) if _src(grp) not in srcs]
                return (None, np.r_[new[1], prev[1][keep]], np.r_[new[2], prev[2][keep]],
                        list(new[3]) + [prev[3][i] for i in keep], list(new[4]) + [prev[4][i] for i in keep])

            X, y, g, rel, feats = add((X, y, g, rel, feats), old[0])
            Xt, yt, gt, relt, featst = add((Xt, yt, gt, relt, featst), old[1])
        if a.cache:
            with open(a.cache, "wb") as fh:
                pickle.dump(((X, y, g, rel, feats), (Xt, yt, gt, relt, featst)), fh)
    from ..analysis.rattle import FEATURE_NAMES

    X = np.array([f.vector() for f in feats])  # the current feature selection (the cache keeps all)
    Xt = np.array([f.vector() for f in featst])
    del FEATURE_NAMES
    if a.keep_models:
        from ..analysis import _rattle_model as shipped

        m, m_sf = shipped.MODEL, getattr(shipped, "MODEL_SPEED_FREE", None)
    else:
        m, m_sf = fit_models(X, y, rel, feats, l2=a.l2)
    # the calibrated rules' rates from the training cases (decided with the caps: {}), the model's sharpness from
    # out-of-fold verdicts, then every verdict with them
    capped = _verdicts(feats, rel, m, m_sf, {})
    pooled = rule_rates(y, capped)
    print("rule rates (training cases):", pooled)
    rates = calibration_table(y, capped, out_of_fold_verdicts(X, y, rel, feats, l2=a.l2))
    print("calibration (training cases):", rates)
    out = {"train": report(y, _verdicts(feats, rel, m, m_sf, rates)), "rule_rates": pooled, "calibration": rates}
    out["test_uncalibrated"] = report(yt, _verdicts(featst, relt, m, m_sf, out["rule_rates"]))
    _print("held-out with the pooled rule rates and the model as fitted (before the calibration)",
           out["test_uncalibrated"])
    _print("train (in-sample)", out["train"])
    vt = _verdicts(featst, relt, m, m_sf, rates)
    out["test"] = report(yt, vt)
    _print(f"held-out seeds {TEST_SEEDS.start}..{TEST_SEEDS.start + a.test - 1} (all sources)", out["test"])
    relm = _reliable_mask(relt)
    for name, k in (("speed reliable (verdict on the speed)", relm), ("speed unreliable (speed-free verdict)", ~relm)):
        if k.any():
            out["test_" + name.split(" (")[0].replace(" ", "_")] = rep = report(yt[k], [v for v, kk in zip(vt, k) if kk])
            _print("  held-out, " + name, rep)
    # every held-out case through the speed-free path alone (as if no speed were reliable)
    unrel = [(False,) + tuple(r[1:]) if isinstance(r, tuple) else False for r in relt]
    out["test_all_speed_free"] = rep = report(yt, _verdicts(featst, unrel, m, m_sf, rates))
    _print("  held-out, every case speed-free", rep)
    for src in ("synth", "render", "real"):
        k = np.array([(gg == src) if src != "real" else (gg in REAL_GROUPS) for gg in gt])
        if k.any():
            out[f"test_{src}"] = report(yt[k], [v for v, kk in zip(vt, k) if kk])
            _print(f"  held-out {src}", out[f"test_{src}"])
    k = np.array([gg.startswith("neg_") for gg in gt])
    if k.any():
        out["test_negative"] = report(yt[k], [v for v, kk in zip(vt, k) if kk])
        _print("  held-out synthetic negatives", out["test_negative"])
    # leave one recording out: refit without the group (training and held-out cases), score its held-out cases
    out["loro"] = {}
    for grp in REAL_GROUPS:
        keep = g != grp
        kt = gt == grp
        if not kt.any():
            continue
        mg, mg_sf = fit_models(X[keep], y[keep], [r for r, kk in zip(rel, keep) if kk],
                               [f for f, kk in zip(feats, keep) if kk], l2=a.l2)
        rep = report(yt[kt], _verdicts([f for f, kk in zip(featst, kt) if kk], [r for r, kk in zip(relt, kt) if kk],
                                       mg, mg_sf, rates))
        out["loro"][grp] = rep
        _print(f"  leave-one-recording-out {grp}", rep)
    if not a.no_write:
        write_model_module(m, Path(__file__).resolve().parents[1] / "analysis" / "_rattle_model.py", m_sf,
                           out["rule_rates"], calibration=rates)
        print("wrote analysis/_rattle_model.py")
    if a.report:
        Path(a.report).write_text(json.dumps(out, indent=1), encoding="utf-8")


if __name__ == "__main__":  # pragma: no cover
    main()
