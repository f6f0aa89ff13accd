"""Training of the rattle classifier (logistic regression on the rattle features).

Run ``python -m rattlediag.analysis._training`` to refit: it writes ``_rattle_model.py``
(the model dictionary :func:`rattlediag.analysis.rattle.rattle_probability` uses).  Both
generators, :func:`rattlediag.analysis.synth.random_case` (the detector's own generator) and
:func:`render_case` (the project's simulator and sound chain, 16 kHz, 4 s), share one split
of seeds, which never overlap:

- ``TRAIN_SEEDS`` 0..399: the cases the logistic model is fitted on;
- ``DEV_SEEDS`` 10000..10199: the development set, looked at while the features, the impact
  detector, the model form, the ridge weight :data:`L2` and the confidence caps of
  :func:`rattlediag.analysis.rattle.classify` were chosen;
- ``TEST_SEEDS`` 20000..20199: the held-out test set, evaluated only by
  ``tests/test_analysis_rattle.py`` (all 200 synthetic cases, the first 100 rendered ones);
  neither tuning nor design used it.

The rendered cases draw the loose gear's drag torque and restitution, the idle speed, the
flywheel inertia and the clutch pre-damper travel from ranges that hold the shipped defaults
(``DRAG_RANGE_NM`` ... ``PREDAMPER_RANGE_DEG``), so the model covers the product as it ships
rather than one pinned build; every other parameter is the embedded default configuration.
"""

from __future__ import annotations

import numpy as np

TRAIN_SEEDS = range(0, 400)
DEV_SEEDS = range(10000, 10200)
TEST_SEEDS = range(20000, 20200)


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


def case_features(seed: int, source: str = "synth"):
    """Features, label and analysis of one case: ``source`` "synth" (:func:`synth.random_case`)
    or "render" (:func:`render_case`, the project's sound chain)."""
    from .pipeline import analyze_array
    from .synth import random_case

    if source == "render":
        p, fs, label, _ = render_case(seed)
        r = analyze_array(p, fs)
        return r.features, label, r
    s = random_case(seed)
    r = analyze_array(s.p, s.fs, cylinders=s.params["cylinders"], strokes=s.params["strokes"])
    return r.features, s.rattle, r


def render_case(seed: int, *, fs: float = 16000.0, duration_s: float = 4.0, rattle: bool | None = None):
    """A case rendered by the project's own sound chain (:func:`rattlediag.synthesis.wav.write_render`).

    Impact model at 650..950 rpm with varied drag torque, restitution, flywheel inertia and
    clutch pre-damper travel (ranges holding the shipped defaults), rattle alone, then
    the synthesis module's engine noise mixed in so that the rattle's expected A-weighted
    level is -6..+10 dB re the engine noise.  No-rattle cases use a drag torque of 5 N m
    (Gamma < 1, no impacts) and engine noise only.

    Returns
    -------
    p : ndarray
        Sound pressure [Pa].
    fs : float
        Sample rate [Hz].
    label : bool
        The simulation produced impacts.
    side : dict
        The render sidecar.
    """
    import tempfile
    from pathlib import Path

    from .. import config
    from ..synthesis.engine_noise import engine_noise
    from ..synthesis.wav import write_render
    from .io import read_signal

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
    with tempfile.TemporaryDirectory() as d:
        w = Path(d) / "r.wav"
        side = write_render(w, cfg, model="impact", speed_rpm=speed, duration_s=duration_s, fs=fs,
                            engine_noise=False, seed=seed)
        p, _ = read_signal(w)
    lr = side.get("rendered_rattle_level_dBA")
    label = bool(side["impacts"] > 0 and lr is not None and np.isfinite(lr))
    level = (lr - rel) if label else float(rng.uniform(60, 80))
    e = cfg.engine
    p = p + engine_noise(speed_rpm=speed, cylinders=e.cylinders, strokes=e.strokes, fs=fs, duration_s=duration_s,
                         level_dBA=level, seed=seed, t0_s=side.get("t0_s", 0.0))
    return p, fs, label, side


def fit_logistic(X: np.ndarray, y: np.ndarray, *, l2: float = 1e-2, iters: int = 50) -> dict:
    """Newton iterations for an L2-regularised logistic regression on standardised features."""
    mu = X.mean(axis=0)
    sd = X.std(axis=0) + 1e-9
    Z = (X - mu) / sd
    A = np.hstack([np.ones((Z.shape[0], 1)), Z])
    w = np.zeros(A.shape[1])
    for _ in range(iters):
        p = 1 / (1 + np.exp(-A @ w))
        g = A.T @ (p - y) + l2 * np.r_[0, w[1:]]
        H = (A * (p * (1 - p))[:, None]).T @ A + l2 * np.diag(np.r_[0, np.ones(A.shape[1] - 1)])
        w -= np.linalg.solve(H, g)
    return {"mu": mu.round(6).tolist(), "sd": sd.round(6).tolist(), "coef": w[1:].round(6).tolist(),
            "intercept": round(float(w[0]), 6)}


SOURCES = ("synth", "render")


def dataset(seeds, *, n_jobs: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Feature matrix and labels of ``seeds`` for both sources (synth first, then render)."""
    from joblib import Parallel, delayed

    def one(seed, src):
        f, lab, _ = case_features(seed, src)
        return f.vector(), bool(lab)

    out = Parallel(n_jobs=n_jobs)(delayed(one)(s, src) for src in SOURCES for s in seeds)
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


L2 = 0.1
"""Ridge weight of the quadratic logistic model (chosen on the development seeds among 0.1, 0.3, 1 and 3)."""


def quadratic_expand(X: np.ndarray, mu0, sd0) -> np.ndarray:
    """Standardised features and all their pairwise products (squares included)."""
    Z = (np.atleast_2d(X) - np.asarray(mu0)) / np.asarray(sd0)
    n = Z.shape[1]
    return np.hstack([Z] + [(Z[:, i] * Z[:, j])[:, None] for i in range(n) for j in range(i, n)])


def fit_quadratic(X: np.ndarray, y: np.ndarray, *, l2: float = L2) -> dict:
    """Quadratic logistic model: standardise, expand (:func:`quadratic_expand`), ridge logistic."""
    mu0 = X.mean(axis=0)
    sd0 = X.std(axis=0) + 1e-9
    m = fit_logistic(quadratic_expand(X, mu0, sd0), y, l2=l2, iters=100)
    m["mu0"] = mu0.round(6).tolist()
    m["sd0"] = sd0.round(6).tolist()
    m["kind"] = "quadratic"
    return m


def write_model_module(model: dict, path) -> None:
    """Write the model as the Python module ``_rattle_model.py`` (no data files needed)."""
    import pprint
    from pathlib import Path

    text = (
        '"""Trained rattle classifier (generated by ``python -m rattlediag.analysis._training``; do not edit)."""\n\n'
        f"MODEL = {pprint.pformat(model, width=110, compact=True)}\n"
    )
    Path(path).write_text(text, encoding="utf-8")


def main() -> None:  # pragma: no cover - offline tool
    from pathlib import Path

    X, y = dataset(TRAIN_SEEDS, n_jobs=2)
    m = fit_quadratic(X, y.astype(float))
    write_model_module(m, Path(__file__).with_name("_rattle_model.py"))
    print("wrote _rattle_model.py")


if __name__ == "__main__":  # pragma: no cover
    main()
