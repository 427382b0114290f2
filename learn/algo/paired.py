"""Two controllers on the same initial states, compared pairwise (issue 24; docs/learn.md,
"Baselines and paired comparisons"): the discordant counts and the exact McNemar test.

On paired binary outcomes only the states where exactly one of the two succeeds say which is
better: under the null hypothesis (both equally good) each such state is a fair coin, so with
``b`` states where only the first succeeds and ``c`` where only the second does, the two-sided
exact p-value is ``min(1, 2 P(X <= min(b, c)))`` for X ~ Binomial(b + c, 1/2) (McNemar's test in
its exact form; computed here in integers, no approximation).
"""

from __future__ import annotations

from fractions import Fraction
from math import comb

import numpy as np


def mcnemar_exact(b: int, c: int) -> float:
    """The two-sided exact McNemar p-value of ``b`` and ``c`` discordant pairs (1.0 when there are none)."""
    n = b + c
    if n == 0:
        return 1.0
    tail = Fraction(sum(comb(n, k) for k in range(min(b, c) + 1)), 2**n)
    return float(min(Fraction(1), 2 * tail))


def paired(success: np.ndarray, other: np.ndarray, lengths: np.ndarray, other_lengths: np.ndarray,
           against: str) -> dict:
    """This controller (``success``, ``lengths``: one per state) against ``other`` on the same
    states: ``both``, ``only_this``, ``only_other``, ``neither``, the exact McNemar p-value, and on
    the states where both succeed the mean steps of each (None when there are none)."""
    success, other = np.asarray(success, bool), np.asarray(other, bool)
    both = success & other
    only_this, only_other = int((success & ~other).sum()), int((other & ~success).sum())
    return {"against": against, "both": int(both.sum()), "only_this": only_this, "only_other": only_other,
            "neither": int((~success & ~other).sum()), "mcnemar_p": mcnemar_exact(only_this, only_other),
            "mean_steps_both": float(np.mean(lengths[both])) if both.any() else None,
            "other_mean_steps_both": float(np.mean(other_lengths[both])) if both.any() else None}
