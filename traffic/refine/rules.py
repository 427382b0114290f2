"""The three rules of section 2 as constraints between two cars, at every instant (paper, section 5;
docs/traffic.md, "Semantics" and "Refinement").

Between every two cars whose routes share a section or a node, ordered by the plan (who gets on a
shared section first, who passes a shared node first). Within a step both cars move linearly, so a
distance that keeps one form during the step is bounded by its values at the step's two ends; each
rule is therefore written over whole steps:

* rule 1 (same section and direction): in every step during which both can be on the section, the
  first is ``gap`` ahead at both ends of the step; it also enters and leaves first;
* rule 3 (opposite directions): in a step that starts with the first still on the section and ends
  with the second on it, ``(p_first - its exit) - (p_second - its entry) >= 0`` at both ends, so the
  second gets on only once the first has left;
* rule 2 (through a shared node): in a step where neither car crosses the node, the form of their
  distance through it (both coming, both gone, one each side) at both ends; in a step where one
  crosses it, the first ``gap`` ahead of the second in node coordinates at both ends, or one of them
  ``gap`` from the node on one side at both ends, either of which implies every form at every
  instant (:func:`_node`).

``gap = security_distance + margin`` (:class:`traffic.refine.terms.Gap`). These are sufficient
conditions: a trajectory that meets them is safe at every instant (the validator checks it
exactly). They ask more than the rules only in a few steps: one in which a car crosses a node, or
gets on a shared section, while the other is near it (the node-coordinate gap, or one car's
distance, holds at both ends even where a weaker form would do), and the one in which a car reaches
its goal (its position at the end of that step still counts). Constraints are written only for the
steps where both cars can be there: from the first step the car can reach the place when
accelerating as hard as allowed,
to the step by which approximate timing forces it to have passed (:class:`traffic.refine.bounds.Reach`).
"""

from __future__ import annotations

from fractions import Fraction

from traffic.refine.bounds import Reach
from traffic.refine.tasks import CarTask
from traffic.refine.terms import SLACK, Gap, ahead, at_least, ge, implies, lt, num


def _window(reach: dict[str, Reach], *zones: tuple[CarTask, Fraction, Fraction]) -> range:
    """Steps ``k`` (the interval from step k to k + 1) during which every car of ``zones`` (car,
    lo, hi) can be within its ``[lo, hi)`` at some instant: it can be at ``lo`` or past it by step
    k + 1 and still before ``hi`` at step k."""
    first = max(reach[t.id].earliest(lo) - 1 for t, lo, _ in zones)
    last = min(reach[t.id].latest(hi) for t, _, hi in zones)
    return range(max(first, 0), last)


def conflicts(a: CarTask, b: CarTask):
    """What two cars share: ``(rule, arguments with a first, arguments with b first, the plan puts a
    first)`` per section (rule 1 or 3) and per node (rule 2). Who is first on a section: who gets on
    it first in the plan (for cars starting on it, the one ahead); through a node: who passes it
    first."""
    for ia, sa in enumerate(a.stretches):
        for ib, sb in enumerate(b.stretches):
            if sa.section == sb.section:
                rule = _same_direction if sa.forward == sb.forward else _opposite
                yield rule, (a, sa, b, sb), (b, sb, a, sa), _arrival(a, ia) <= _arrival(b, ib)
    for node in sorted(set(a.nodes) & set(b.nodes)):
        yield _node, (a, b, node), (b, a, node), a.passes[node] < b.passes[node]


def _arrival(task: CarTask, index: int) -> tuple[Fraction, Fraction]:
    """Sort key of the cars on one section: plan time of getting on it, then the one ahead first."""
    s = task.stretches[index]
    return task.entered[index], -(max(s.entry, task.start) - s.entry)


def _same_direction(f, sf, s, ss, reach, pos, gap: Gap) -> list[str]:
    """Rule 1 at every instant: ``f`` (first on the section) stays ``gap`` ahead while both are on
    it; entries and exits in the plan's order. Both move linearly within a step, so in a step during
    which both can be on the section (``f`` before ``fhi`` at its start, at ``flo`` or past by its end,
    the same for ``s``) the gap at the two ends of the step bounds it at every instant between."""
    out = []
    (flo, fhi), (slo, shi) = f.occupies(sf), s.occupies(ss)
    pf, ps = pos[f.id], pos[s.id]
    shift = gap.base + sf.entry - ss.entry  # (pf - f's entry) - (ps - s's entry) >= gap
    for k in _window(reach, (f, flo, fhi), (s, slo, shi)):
        rule = implies([lt(pf[k], fhi), ge(pf[k + 1], flo), lt(ps[k], shi), ge(ps[k + 1], slo)],
                        [ahead(pf[j], ps[j], shift, None, gap.slack(j)) for j in (k, k + 1)])
        out += [rule] if rule else []
    if ss.entry > s.start and sf.entry > f.start:
        for k in range(reach[s.id].earliest(ss.entry), reach[f.id].latest(sf.entry)):
            out.append(f"(=> (>= {ps[k]} {num(ss.entry)}) (>= {pf[k]} {num(sf.entry)}))")
    if shi == ss.exit:
        for k in range(reach[s.id].earliest(shi), reach[f.id].latest(fhi)):
            out.append(f"(=> (>= {ps[k]} {num(shi)}) (>= {pf[k]} {num(fhi)}))")
    return out


def _opposite(f, sf, s, ss, reach, pos, gap: Gap) -> list[str]:
    """Rule 3 at every instant: ``s`` gets on the section only once ``f`` has left it (no distance:
    ``gap`` is not used).

    ``f`` is on it while ``pf < fhi``, ``s`` from the instant ``ps >= slo``. In a step that starts
    with ``f`` still on (or before) it and ends with ``s`` on it, both move linearly, so ``(pf - fhi)
    - (ps - slo) >= 0`` at both ends of the step holds at every instant of it, in particular when
    ``s`` gets on (``ps = slo``): ``f`` is past ``fhi`` then."""
    (_, fhi), (slo, _) = f.occupies(sf), s.occupies(ss)
    pf, ps = pos[f.id], pos[s.id]
    out = []
    for k in range(max(reach[s.id].earliest(slo) - 1, 0), reach[f.id].latest(fhi)):
        rule = implies([lt(pf[k], fhi), ge(ps[k + 1], slo)],
                        [ahead(pf[k], ps[k], fhi - slo), ahead(pf[k + 1], ps[k + 1], fhi - slo)])
        out += [rule] if rule else []
    return out


def _node(f: CarTask, s: CarTask, node: str, reach: dict[str, Reach], pos: dict[str, tuple[str, ...]],
          gap: Gap) -> list[str]:
    """Rule 2 through ``node`` at every instant, ``f`` passing it first (the plan's order).

    With ``u = p - (path position of node)`` for each car, the rules near the node read: both before
    it (two sections coming in) ``-u_f - u_s >= gap``; both past it ``u_f + u_s >= gap``; ``f`` past and
    ``s`` before ``u_f - u_s >= gap``. In a step where neither car crosses the node the configuration
    holds for the whole step and the distance is linear in time: its two ends suffice. In a step
    where one crosses, ``u_f - u_s >= gap`` at both ends; it is linear, so it holds at every instant
    of the step, and it implies each of the three forms (``u_f - u_s <= u_f + u_s`` when ``u_s >= 0``,
    ``u_f - u_s <= -u_f - u_s`` when ``u_f <= 0``). Or, instead, one of the two cars at least ``gap``
    from the node on one side at both ends (``u <= -gap`` at both, or ``u >= gap`` at both): linear,
    so at every instant, and each form is at least that car's ``|u|``. Without this alternative a car
    standing exactly e before the node (where plans make cars wait) could not let the other cross
    it: ``tests/regression/solve_stand_at_e.yaml``. Only the steps during which
    both can be less than ``gap`` from the node get constraints: further away no rule can bind
    (in a slack encoding ``gap + slack``: the zone grows with the variable, :func:`_near`).

    A car whose goal is the node reaches it in a crossing step too: it leaves the road only at the
    instant it is there, and until then its distance to the node still counts, so the crossing form
    binds it as any other (two cars arriving at their shared goal node from two sections at one
    instant are 0 apart through it in the limit: ``tests/regression/goal_merge.yaml``). Only the
    order is not asked of a second car whose goal is the node: once there it is off the road.
    """
    nf, ns = f.nodes[node], s.nodes[node]
    zf, zs = _zone(f, nf, gap.widest), _zone(s, ns, gap.widest)
    if zf[0] >= zf[1] or zs[0] >= zs[1]:
        return []
    pf, ps = pos[f.id], pos[s.id]
    out = []
    tf, ts, tgap, tshift = num(nf), num(ns), num(gap.base), num(gap.base + nf - ns)
    bf, bs = _zone(f, nf, gap.base), _zone(s, ns, gap.base)
    zone = [num(z) for z in (*bf, *bs)]
    empty = ["false"] if bf[0] >= bf[1] or bs[0] >= bs[1] else []  # only in a slack encoding

    def near_sum(j: int) -> str:
        return f"(+ (- {pf[j]} {tf}) (- {ps[j]} {ts}))"

    for k in _window(reach, (f, *zf), (s, *zs)):
        if gap.slack(k + 1) is None:
            near = [*empty, lt(pf[k], bf[1], zone[1]), ge(pf[k + 1], bf[0], zone[0]), lt(ps[k], bs[1], zone[3]),
                    ge(ps[k + 1], bs[0], zone[2])]
        else:
            near = _near(f, nf, pf, k, gap) + _near(s, ns, ps, k, gap)
        if "false" in near:
            continue
        ends = (k, k + 1)
        first_ahead = [ahead(pf[j], ps[j], gap.base + nf - ns, tshift, gap.slack(j)) for j in ends]
        crossing = [f"(and {lt(p[k], n, tn)} {ge(p[k + 1], n, tn)})" for p, n, tn in ((pf, nf, tf), (ps, ns, ts))]
        away = [_away(p, tn, ends, before, tgap, gap) for p, tn in ((pf, tf), (ps, ts)) for before in (True, False)]
        either = f"(or (and {' '.join(first_ahead)}) {' '.join(away)})"
        cases = [
            (f"(or {' '.join(crossing)})", [either]),
            (f"(and {lt(pf[k + 1], nf, tf)} {lt(ps[k + 1], ns, ts)})",
             [at_least(f"(- {near_sum(j)})", tgap, gap.slack(j)) for j in ends]),
            (f"(and {ge(pf[k], nf, tf)} {ge(ps[k], ns, ts)})",
             [at_least(near_sum(j), tgap, gap.slack(j)) for j in ends]),
            (f"(and {ge(pf[k], nf, tf)} {lt(ps[k + 1], ns, ts)})", first_ahead),
        ]
        for condition, consequences in cases:
            rule = implies([*near, condition], consequences)
            out += [rule] if rule else []
        if ns < s.goal:  # the order through the node: s is not past it while f is not
            rule = implies([ge(ps[k + 1], ns, ts)], [ge(pf[k + 1], nf, tf)])
            out += [rule] if rule else []
    return out


def _away(p: tuple[str, ...], node: str, ends: tuple[int, int], before: bool, tgap: str, gap: Gap) -> str:
    """A car ``gap`` from a node (its path position ``node``, as text) on one side at both ends of a
    step: before it (``u <= -gap``) or past it (``u >= gap``); :func:`_node`'s alternative in a crossing
    step."""
    terms = [f"(- {node} {p[j]})" if before else f"(- {p[j]} {node})" for j in ends]
    return "(and " + " ".join(at_least(term, tgap, gap.slack(j)) for term, j in zip(terms, ends, strict=True)) + ")"


def _zone(t: CarTask, n: Fraction, distance: Fraction) -> tuple[Fraction, Fraction]:
    """``[lo, hi)``: the positions at which car ``t`` is less than ``distance`` from its path
    position ``n`` (a node) and on the road."""
    return max(t.start, n - distance), min(t.goal, n + distance)


def _near(t: CarTask, n: Fraction, p: tuple[str, ...], k: int, gap: Gap) -> list[str]:
    """In a slack encoding, for a step ``k`` whose end has slack: car ``t`` can be in its
    :func:`_zone` of distance ``gap.base + slack`` around ``n`` during the step, i.e. before
    ``min(goal, n + distance)`` at step k and at or past ``max(start, n - distance)`` at step k + 1
    (each bound written only where it can be the smaller, resp. larger, one)."""
    out = []
    if t.goal < n + gap.widest:
        out.append(lt(p[k], t.goal))
    if n + gap.base < t.goal:
        out.append(f"(< (- {p[k]} {SLACK}) {num(n + gap.base)})")
    if t.start > n - gap.widest:
        out.append(ge(p[k + 1], t.start))
    if n - gap.base > t.start:
        out.append(f"(>= (+ {p[k + 1]} {SLACK}) {num(n - gap.base)})")
    return out
