"""Training of the rattle classifier (logistic regression on the rattle features).

Run ``python -m rattlediag.analysis._training`` to refit: it prints the model
dictionary that :data:`rattlediag.analysis.rattle._MODEL` holds.  Training set:
:func:`rattlediag.analysis.synth.random_case` seeds 0..199 (16 kHz, 4 s).
Development set (looked at while the features and the impact detector were
designed): seeds 10000..10199.  Test set: seeds 20000..20199, evaluated only by
``tests/test_analysis_rattle.py``; neither tuning nor feature design used it.
"""

from __future__ import annotations

import numpy as np

TRAIN_SEEDS = range(0, 200)
DEV_SEEDS = range(10000, 10200)
TEST_SEEDS = range(20000, 20200)


def case_features(seed: int):
    """Features and label of one generated case."""
    from .pipeline import analyze_array
    from .synth import random_case

    s = random_case(seed)
    r = analyze_array(s.p, s.fs, cylinders=s.params["cylinders"], strokes=s.params["strokes"])
    return r.features, s.rattle, r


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


def main() -> None:  # pragma: no cover - offline tool
    X, y = [], []
    for s in TRAIN_SEEDS:
        f, lab, _ = case_features(s)
        X.append(f.vector())
        y.append(float(lab))
    print(fit_logistic(np.array(X), np.array(y)))


if __name__ == "__main__":  # pragma: no cover
    main()
