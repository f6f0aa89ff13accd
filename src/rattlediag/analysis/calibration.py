"""Calibration of the rattle verdict's probability (docs/physics.md#verdict-calibration).

A verdict's probability is a claim: of the records given that number, that fraction should be rattle.  Two maps,
both fitted by :mod:`rattlediag.testing.training` on its training cases and shipped in ``_rattle_model.py``
(``CALIBRATION``), are applied here:

- **A rule's verdict** (a rule vetoed rattle: "no_impacts", "sparse", "periodic_non_engine", "tick") states the rate
  of rattle among the training cases the rule decided *whose model probability fell in the same bin*
  (:data:`MODEL_P_EDGES`): a rule that vetoes a record the model rated high says so in a higher number than one that
  vetoes a record the model rated low.  Each bin's rate is shrunk toward the rule's pooled rate by
  :data:`RULE_PSEUDO_CASES` pseudo-cases, ``(k + A r) / (n + A)``, so a bin with few cases cannot claim more than its
  cases hold; the bins are made non-decreasing in the model probability (pool adjacent violators); and every rule
  probability stays at most :data:`RULE_PROB_CEILING`: a rule's verdict is "not detected", and its number never
  says "more likely than not".
- **The model's own verdict** ("model", "speed_free") is sharpened by one factor ``b`` on its logit,
  ``p' = 1 / (1 + exp(-b logit p))``, fitted on out-of-fold training probabilities (a temperature).  It keeps the
  decision (``p' >= 1/2`` exactly when ``p >= 1/2``) and corrects the ridge-regularised, class-balanced fit's
  under-confidence.

Pure functions on plain numbers: nothing here reads data or imports the training code.
"""

from __future__ import annotations

import math

MODEL_P_EDGES = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
"""Bins of the model's own probability within which a rule's rate of rattle is measured [-]."""
RULE_PSEUDO_CASES = 10.0
"""Pseudo-cases at the rule's pooled rate added to each bin (a bin's own rate counts fully only with many more
cases).  Looked at on the training held-out and on tuning seeds of the judge's generator among 2, 5, 10, 20: Brier
within 0.002 of each other on both; held-out ECE 0.045, 0.043, 0.038, 0.036; 10 is the middle kept."""
RULE_PROB_CEILING = 0.45
"""Largest probability a rule's verdict states [-]: a rule says "not detected", so its number stays under 1/2 (at
0.45 the stated "no" is still at least 0.55 sure).  Where a rule's cases are rattle more often than that, the rule and
the evidence disagree; the number then says "about even", and the note says why the rule vetoed."""
SHARPNESS_RANGE = (0.5, 3.0)
"""Range of the model's logit factor ``b`` the training fit may choose [-] (1: as fitted)."""


def bin_index(p: float, edges=MODEL_P_EDGES) -> int:
    """Index of the bin of ``edges`` holding ``p`` (the last bin includes its upper edge)."""
    for j in range(len(edges) - 2, 0, -1):
        if p >= edges[j]:
            return j
    return 0


def pool_adjacent_violators(values, weights) -> list:
    """The non-decreasing sequence nearest to ``values`` in weighted least squares (blocks of violators pooled
    into their weighted mean; :func:`scipy.optimize.isotonic_regression`); each output is a weighted mean of inputs,
    so it stays within their range."""
    from scipy.optimize import isotonic_regression

    return [float(v) for v in isotonic_regression([float(v) for v in values],
                                                  weights=[float(w) for w in weights]).x]


def shrunk_bin_rates(k, n, prior: float, pseudo: float = RULE_PSEUDO_CASES) -> list:
    """Per bin ``(k + pseudo prior) / (n + pseudo)``, then pooled to be non-decreasing (weights ``n + pseudo``).

    Parameters
    ----------
    k, n : sequence of int
        Rattle cases and cases per bin.
    prior : float
        The rule's pooled rate [-].
    pseudo : float
        Pseudo-cases at ``prior`` per bin.
    """
    raw = [(ki + pseudo * prior) / (ni + pseudo) for ki, ni in zip(k, n)]
    return pool_adjacent_violators(raw, [ni + pseudo for ni in n])


def rule_rate(entry, p_model: float | None, ceiling: float = RULE_PROB_CEILING) -> float:
    """The probability a rule's verdict states.

    Parameters
    ----------
    entry : float or dict
        The rule's calibration: a constant rate, or ``{"edges", "rate", "pooled", ...}`` (binned in the model
        probability).
    p_model : float or None
        The model's own probability for the record (None: the pooled rate).
    ceiling : float
        Upper bound [-] (:data:`RULE_PROB_CEILING`).
    """
    if isinstance(entry, dict):
        if p_model is None or not math.isfinite(p_model):
            r = float(entry["pooled"])
        else:
            r = float(entry["rate"][bin_index(float(p_model), entry["edges"])])
    else:
        r = float(entry)
    return min(r, ceiling)


def sharpen(p: float, b: float) -> float:
    """``1 / (1 + exp(-b logit p))``: the model probability with its logit scaled by ``b`` (0 and 1 stay)."""
    if p <= 0.0 or p >= 1.0 or b == 1.0:
        return float(p)
    z = b * math.log(p / (1.0 - p))
    return 1.0 / (1.0 + math.exp(-max(min(z, 60.0), -60.0)))
