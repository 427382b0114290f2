"""Exactness at any size: scaling every constant of a model by k scales its answers by k and
changes nothing else (issue 11). k ranges over huge integers and huge denominators, far past
64-bit widths, so any fixed-width sentinel or float in the engine, the bounds or the traces shows.
"""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from random_models import models

from swa.check import check
from swa.model import Model

FACTORS = st.sampled_from([
    Fraction(2**62), Fraction(1, 2**62), Fraction(2**62 - 1), Fraction(1, 2**62 + 1), Fraction(3**41, 7),
    Fraction(1, 10**40 + 3), Fraction(2**64 + 13, 2**63 - 25), Fraction(10**49), Fraction(5, 3),
])


def scale_model(model: Model, k: Fraction) -> Model:
    """Every constant (guards, invariants, resets, declared bounds) multiplied by ``k``."""
    def atoms(items):
        return tuple(replace(a, const=a.const * k) for a in items)

    processes = tuple(
        replace(p,
                locations=tuple(replace(loc, invariant=atoms(loc.invariant)) for loc in p.locations),
                edges=tuple(replace(e, guard=atoms(e.guard), resets=tuple(replace(r, value=r.value * k)
                                                                         for r in e.resets))
                            for e in p.edges))
        for p in model.processes
    )
    remaining = tuple(replace(r, terms=tuple(replace(t, const=t.const * k) for t in r.terms), offset=r.offset * k)
                      for r in model.remaining)
    return replace(model, processes=processes, remaining=remaining)


def _same_up_to_scale(a, b, k: Fraction) -> None:
    assert a.status == b.status and a.optimal == b.optimal and a.reachable == b.reachable
    assert b.time == (None if a.time is None else a.time * k)
    assert (a.stats.states_explored, a.stats.states_stored) == (b.stats.states_explored, b.stats.states_stored)
    assert len(a.trace) == len(b.trace)
    for s, t in zip(a.trace, b.trace, strict=True):
        assert (t.time, t.delay) == (s.time * k, s.delay * k)
        assert t.locations == s.locations and t.moves == s.moves and t.channels == s.channels
        assert t.clocks == {c: v * k for c, v in s.clocks.items()}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models(), FACTORS)
def test_scaling_every_constant_scales_the_answers(model, k):
    big = scale_model(model, k)
    for algorithm in ("bfs", "dfs", "astar"):
        optimal = algorithm != "bfs"
        _same_up_to_scale(check(model, optimal=optimal, algorithm=algorithm),
                          check(big, optimal=optimal, algorithm=algorithm), k)
