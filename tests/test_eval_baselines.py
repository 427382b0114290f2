"""``learn eval --baseline`` (issue 24): rule-based controllers on the policy's initial states, every
controller compared pairwise with full throttle behind the shield and with the solver (exact
McNemar); the solver's success at every CPU budget up to its limit from one run."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest
from learn_data import learn

from learn.algo.evaluate import Outcomes, summarize
from learn.algo.paired import mcnemar_exact, paired
from learn.algo.rules import RULES, rule_policy
from learn.solver_baseline import SolverOutcomes


def test_mcnemar_is_the_exact_binomial_test():
    assert mcnemar_exact(0, 0) == 1.0 and mcnemar_exact(4, 4) == 1.0
    assert mcnemar_exact(0, 3) == mcnemar_exact(3, 0) == 0.25  # 2 * (1/2)^3
    assert mcnemar_exact(10, 2) == float(2 * Fraction(1 + 12 + 66, 2**12))
    assert mcnemar_exact(0, 40) == float(Fraction(2, 2**40))  # tiny, exact, not 0
    assert mcnemar_exact(30, 31) == 1.0  # capped


def test_paired_counts_and_shared_steps():
    a, b = np.array([1, 1, 0, 0, 1], bool), np.array([1, 0, 1, 0, 1], bool)
    out = paired(a, b, np.array([60, 70, 85, 85, 62]), np.array([58, 0, 61, 0, 64]), "B")
    assert (out["both"], out["only_this"], out["only_other"], out["neither"]) == (2, 1, 1, 1)
    assert out["mcnemar_p"] == 1.0 and out["mean_steps_both"] == 61.0 and out["other_mean_steps_both"] == 61.0


def test_rules_give_their_actions():
    obs = np.zeros((3, 720), np.float32)
    assert [float(rule_policy(name, 9, 0)(obs)[0, 0]) for name in RULES[:3]] == [1.0, 0.5, 0.0]
    first, again = rule_policy("random", 9, 5)(obs), rule_policy("random", 9, 5)(obs)
    assert first.shape == (3, 9) and np.array_equal(first, again) and np.all(np.abs(first) <= 1)


def test_solver_success_at_smaller_budgets():
    outcomes = SolverOutcomes(("solved", "solved", "timeout", "solved"), np.array([0.4, 3.2, np.nan, 10.01]),
                              np.ones(4), np.array([60, 61, 0, 62]), np.zeros(4), 10.0)
    assert [int(outcomes.solved_within(b).sum()) for b in (0.3, 1, 5, 10)] == [0, 1, 2, 3]


def test_eval_baselines_without_a_policy(capsys):
    rc, out, _ = learn(capsys, "eval", "--baseline", "full-throttle", "--baseline", "zero", "--shield",
                       "--episodes", "3", "--json")
    assert rc == 0
    report = json.loads(out)
    assert report["policy"] is None and report["run"] is None and list(report["baselines"]) == ["full-throttle", "zero"]
    full = report["baselines"]["full-throttle"]
    itself = full["paired"]["full_throttle_shield"]
    assert (itself["only_this"], itself["only_other"], itself["mcnemar_p"]) == (0, 0, 1.0)
    assert itself["both"] == round(3 * full["success_rate"]) and full["paired"]["solver"] is None
    for s in report["baselines"].values():
        c = s["paired"]["full_throttle_shield"]
        assert c["both"] + c["only_this"] + c["only_other"] + c["neither"] == 3
        assert s["shield"] and s["overrides_per_episode"] == pytest.approx(s["override_rate"] * s["mean_length"])
        assert s["collisions_from_recoverable"] == 0
    rc, out, _ = learn(capsys, "eval", "--baseline", "half", "--episodes", "2")
    assert rc == 0 and "half  success" in out and "against full-throttle behind the shield" in out


def test_eval_needs_a_policy_or_a_baseline(capsys):
    rc, _, err = learn(capsys, "eval", "--episodes", "2")
    assert rc == 2 and "--baseline" in err


def test_collision_from_recoverable_rate_is_over_the_recoverable_states():
    collision = np.array([True, True, False, False, True])
    recoverable = np.array([True, False, True, True, False])
    n = len(collision)
    outcomes = Outcomes(~collision, collision, np.zeros(n), np.ones(n, np.int64), np.zeros(n, bool), recoverable,
                        recoverable, np.zeros(n, np.int64))
    s = summarize(outcomes)
    assert (s.collision_rate, s.collisions_from_recoverable, s.collision_from_recoverable_rate) == (0.6, 1, 1 / 3)
    none = summarize(Outcomes(*(getattr(outcomes, f) for f in ("success", "collision", "returns", "lengths",
                                                                "stalled")), np.zeros(n, bool), np.zeros(n, bool),
                              outcomes.overrides))
    assert none.collision_from_recoverable_rate == 0.0
