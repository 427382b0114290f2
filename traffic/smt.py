"""The refinement problem (paper, section 5) as an SMT-LIB 2 script (QF_LRA), the very text the
refinement gives z3: what ``traffic smt`` writes (its command line: :mod:`traffic.cli`).

The script is satisfiable iff the scenario's time-optimal plan has a refinement with every car at
its goal by step N, at the scenario's timing tolerance. ``p.<car>.<k>`` is the position of a car
at step k, ``v.<car>.<k>`` its speed from step k to k + 1 (docs/traffic.md, "Refinement").
Without a horizon (``--horizon``): the largest horizon where approximate timing still matters (at most the
episode limit).
"""

from __future__ import annotations

from traffic.plan import Plan
from traffic.refine import car_tasks, encode, horizon_cap
from traffic.scenario import Scenario


def smt2(scenario: Scenario, plan: Plan, horizon: int | None = None) -> str:
    """The SMT-LIB 2 script of the refinement of ``plan`` for ``horizon`` steps."""
    params = scenario.params
    tasks = car_tasks(scenario, plan)
    tolerance = params.timing_tolerance
    steps = horizon_cap(tasks, params, tolerance) if horizon is None else horizon
    enc = encode(tasks, params, steps, tolerance)
    header = [
        f"; refinement of scenario {scenario.name} ({scenario.source}), paper section 5",
        f"; horizon {steps} steps of {params.time_step} time units, timing tolerance {tolerance},"
        f" plan time {plan.time}",
        "; p.<car>.<k>: position along the car's path at step k; v.<car>.<k>: speed from step k to k+1",
        "; sat iff every car can be at its goal by the last step under the rules of section 2",
        "(set-logic QF_LRA)",
    ]
    return "\n".join(header) + "\n" + enc.script() + "(check-sat)\n"
