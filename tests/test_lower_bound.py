"""The lower bound a limited optimal search reports (swa.search, "Lower bounds at a limit"): never
above the least goal time, which an unlimited search of the same model gives; the compiled loops
and the pure-Python ones report the same; none without a limit, nor without ``optimal``."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from random_models import left_shift_models, models, resource_models

from swa.check import check
from swa.jobshop import FT06, jobshop_model, random_jobshop
from swa.report import to_json, verdict


def _limited(model, algorithm: str, states: int, compiled: bool = True):
    return check(model, optimal=True, algorithm=algorithm, max_states=states, compiled=compiled)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(models(), resource_models(), left_shift_models()), st.integers(1, 40))
def test_the_lower_bound_is_below_the_optimum_on_random_networks(model, states):
    exact = check(model, optimal=True)
    for algorithm in ("dfs", "astar"):
        fast, slow = _limited(model, algorithm, states), _limited(model, algorithm, states, compiled=False)
        assert (fast.status, fast.lower_bound) == (slow.status, slow.lower_bound)
        event(f"{algorithm}: {fast.status}")
        if fast.status != "limit":
            assert fast.lower_bound is None
            continue
        assert fast.lower_bound is not None and fast.lower_bound >= 0
        if exact.time is not None:
            assert fast.lower_bound <= exact.time
        if fast.time is not None:
            assert fast.lower_bound <= fast.time


@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
@pytest.mark.parametrize("jobs", [FT06, random_jobshop(5, 5, 2)], ids=["ft06", "random-5x5-2"])
def test_the_lower_bound_of_job_shops_lies_between_the_root_bound_and_the_optimum(jobs, algorithm):
    model = jobshop_model(jobs, bounds=False)
    optimum = check(model, optimal=True).time
    bounds = []
    for states in (10, 30, 90):
        result = _limited(model, algorithm, states)
        assert result.status == "limit" and result.lower_bound <= optimum
        assert result.lower_bound == _limited(model, algorithm, states, compiled=False).lower_bound
        bounds.append(result.lower_bound)
    assert min(bounds) > 0


def test_the_lower_bound_is_reported_in_json_and_text():
    model = jobshop_model(FT06, bounds=False)
    limited = _limited(model, "astar", 100)
    document = to_json(limited)
    assert document["lower_bound"] == str(limited.lower_bound)
    assert f"no goal before {limited.lower_bound} (proved)" in verdict(limited)
    complete = check(model, optimal=True)
    assert complete.lower_bound is None and to_json(complete)["lower_bound"] is None
    first = check(model, algorithm="dfs", max_states=100)
    assert first.lower_bound is None
