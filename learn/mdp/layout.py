"""The fixed road layout of the MDP (paper, appendix D), as numpy tables.

The running example's network is subdivided by the start and goal nodes of the 9 cars of
``models/traffic/paper.yaml`` (``traffic.network.subdivide``): 24 pieces ("sections" in appendix
D). This layout never changes between episodes, even though random instances start elsewhere,
so the observation always has the same meaning.

A car's *route* here is its whole path from the path's first node up to its goal (random initial
states may start before the paper's start positions). A car's state is its *position*: the
distance driven from the path's first node.

The three rules of section 2 hold on the YAML's *sections* (docs/traffic.md, "Semantics"), not on
the pieces: between two cars they are precomputed per pair of cars and pair of route sections
(``rule_kind``), so checking a state, or a step in continuous time (``learn.mdp.dynamics``), is table
look-ups plus arithmetic. The piece legs (``leg_*``) give the observation's places.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from learn.mdp.distributions import Sampling, default_scenario_path, distribution, is_distribution_name
from traffic.network import Network, subdivide
from traffic.scenario import Scenario
from traffic.scenario_yaml import load

NONE, SAME_DIRECTION, OPPOSITE, LINEAR = 0, 1, 2, 3
"""Pair kinds: no rule; rule 1 (|rel_i - rel_j| >= e); rule 3 (forbidden); rule 2 (linear gap >= e)."""


class OrderedPairs(NamedTuple):
    """``Layout.ordered_pairs``: D = n (n - 1) ordered pairs of cars (mover i, stander j)."""

    mover: np.ndarray
    stander: np.ndarray
    const: np.ndarray
    """(D, S, S): the mover on its route section sa, the stander on its section sb: the gap is
    ``const + c_mover * rel_mover + c_stander * rel_stander``, its absolute value where ``same``."""
    c_mover: np.ndarray
    c_stander: np.ndarray
    same: np.ndarray
    start: np.ndarray
    """(D, S) where each route section of the mover starts."""
    length: np.ndarray
    """(D, S) how far the mover drives in each of its route sections before its goal (<= 0: none)."""
    stander_offset: np.ndarray
    """(D, S + step_sections) the stander's ``section_offset`` row."""


@dataclass(frozen=True)
class Layout:
    """Pieces, routes, the pair table of the three rules, and the physical parameters (floats)."""

    scenario: Scenario
    network: Network
    piece_names: tuple[str, ...]
    piece_lengths: np.ndarray
    """(P,) length of each piece, in the order of ``network.pieces``."""
    car_ids: tuple[str, ...]
    goal: np.ndarray
    """(n,) goal position of each car (distance from its path's first node)."""
    leg_piece: np.ndarray
    """(n, K) index of the piece of each leg of each route; -1 pads shorter routes."""
    leg_offset: np.ndarray
    """(n, K) position where each leg starts; +inf pads."""
    leg_length: np.ndarray
    leg_forward: np.ndarray
    pair_kind: np.ndarray
    """(n, n, K, K) the rules between car i on its piece leg ka and car j on its piece leg kb, as if
    pieces were sections (``learn.data.complete`` reads them; the env's rules are ``rule_*``)."""
    pair_const: np.ndarray
    pair_ci: np.ndarray
    pair_cj: np.ndarray
    """For LINEAR pairs the gap is const + ci * rel_i + cj * rel_j (rel: distance driven in the leg)."""
    section_offset: np.ndarray
    """(n, S + step_sections) position where each section of each route starts (sections before
    the goal); +inf pads, at least ``step_sections`` of them on every row."""
    rules: np.ndarray
    """(P, S, S, 4): for the pair of cars ``pairs[p]`` = (i, j), i < j, car i on its route section
    sa and car j on its section sb, the rule as (const, ci, cj, same): the gap is ``g = const +
    ci * rel_i + cj * rel_j`` (rel: distance driven in the section), ``|g|`` where ``same`` is 1
    (rule 1: ci = 1, cj = -1); rule 3 is the gap 0 and no rule the gap +inf."""
    step_sections: int
    """The most route sections a car can be on within one step (at most max_speed * time_step)."""
    car_code: np.ndarray
    """(n, 2) the car identifiers in {-1, 0, 1}^2 (appendix D)."""
    slots: int
    """Cars that can be on one piece at once: 6 on the running example (two paths, three cars each)."""
    security_distance: float
    max_speed: float
    max_acceleration: float
    max_deceleration: float
    time_step: float
    episode_steps: int
    sampling: Sampling = Sampling()
    """How initial states are drawn on this layout (:mod:`learn.mdp.distributions`); the paper's by default."""

    @property
    def n_cars(self) -> int:
        return len(self.car_ids)

    @functools.cached_property
    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The pairs of cars i < j, as two index arrays (the order of ``rules``)."""
        return np.triu_indices(self.n_cars, 1)

    @functools.cached_property
    def rule_columns(self) -> np.ndarray:
        """(4, P * S * S) ``rules`` flattened, one contiguous row per field (const, ci, cj, same)."""
        return np.ascontiguousarray(self.rules.reshape(-1, 4).T)

    @functools.cached_property
    def window_pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For every pair of cars and every two of their ``step_sections`` windows of one step: the
        flat (car * step_sections + window) index of each side and the pair's row in ``rules``."""
        m, width = self.step_sections, self.rules.shape[1]
        p, wa, wb = (x.ravel() for x in np.indices((len(self.pairs[0]), m, m)))
        return self.pairs[0][p] * m + wa, self.pairs[1][p] * m + wb, p * width * width

    @functools.cached_property
    def ordered_pairs(self) -> OrderedPairs:
        """Every ordered pair of cars (i, j), i != j, with the rules seen from i
        (``learn.mdp.clearing``): the pairs i < j as in ``rules``, then i > j swapped."""
        a, b = self.pairs
        width = self.rules.shape[1]
        mover, stander = np.concatenate([a, b]), np.concatenate([b, a])
        rows = np.concatenate([self.rules, np.swapaxes(self.rules, 1, 2)[..., [0, 2, 1, 3]]])
        start = self.section_offset[mover, :width]
        end = np.minimum(self.section_offset[mover, 1:width + 1], self.goal[mover][:, None])
        return OrderedPairs(mover, stander, *np.moveaxis(rows, -1, 0), start, end - start,
                            self.section_offset[stander])

    @property
    def n_pieces(self) -> int:
        return len(self.piece_names)

    @property
    def obs_size(self) -> int:
        return self.n_pieces * self.slots * 5

    @property
    def speed_step_up(self) -> float:
        """Largest speed increase in one step: action +1."""
        return self.max_acceleration * self.time_step

    @property
    def speed_step_down(self) -> float:
        """Largest speed decrease in one step: action -1."""
        return self.max_deceleration * self.time_step


@functools.cache
def default_layout() -> Layout:
    """The layout of the paper's running example (built once)."""
    return build_layout()


def resolve_layout(scenario: Layout | Scenario | str | Path | None) -> Layout:
    """A layout as given, the paper's (None), a named distribution's (a string without ``/`` not
    ending in ``.yaml``, see :mod:`learn.mdp.distributions`), or built from a Scenario or YAML path."""
    if isinstance(scenario, Layout):
        return scenario
    if is_distribution_name(scenario):
        return distribution_layout(str(scenario))
    return default_layout() if scenario is None else build_layout(scenario)


def build_layout(scenario: Scenario | str | Path | None = None) -> Layout:
    """The layout of ``scenario`` (a Scenario, a YAML path, or None for the paper's example)."""
    if not isinstance(scenario, Scenario):
        scenario = load(scenario if scenario is not None else default_scenario_path())
    network = subdivide(scenario)
    pieces = network.pieces
    index = {p.name: k for k, p in enumerate(pieces)}
    cars = scenario.cars
    if len(cars) > 9:
        raise ValueError(f"{len(cars)} cars: the identifiers {{-1, 0, 1}}^2 of appendix D name at most 9")
    routes = [_route(scenario, pieces, car.path, car.goal) for car in cars]
    n, width = len(cars), max(len(r) for r in routes)
    leg_piece = np.full((n, width), -1, dtype=np.int64)
    leg_offset = np.full((n, width), np.inf)
    leg_length = np.zeros((n, width))
    leg_forward = np.zeros((n, width), dtype=bool)
    for i, route in enumerate(routes):
        for k, (name, forward, offset) in enumerate(route):
            leg_piece[i, k], leg_offset[i, k] = index[name], offset
            leg_length[i, k], leg_forward[i, k] = float(pieces[index[name]].length), forward
    tables = _pair_tables(routes, pieces, leg_length, width)
    sections = [_route(scenario, scenario.sections, car.path, car.goal) for car in cars]
    s_width = max(len(r) for r in sections)
    reach = float(scenario.params.max_speed * scenario.params.time_step)
    step_sections = max(_most_touched(route, reach) for route in sections)
    section_offset = np.full((n, s_width + step_sections), np.inf)
    section_length = np.zeros((n, s_width))
    for i, route in enumerate(sections):
        for k, (name, _, offset) in enumerate(route):
            section_offset[i, k], section_length[i, k] = offset, float(scenario.section(name).length)
    rules = _rule_rows(_pair_tables(sections, scenario.sections, section_length, s_width))
    users = np.zeros(len(pieces), dtype=np.int64)
    for route in routes:
        for name in {leg[0] for leg in route}:
            users[index[name]] += 1
    params = scenario.params
    layout = Layout(
        scenario=scenario,
        network=network,
        piece_names=tuple(p.name for p in pieces),
        piece_lengths=np.array([float(p.length) for p in pieces]),
        car_ids=tuple(c.id for c in cars),
        goal=np.array([float(c.goal) for c in cars]),
        leg_piece=leg_piece,
        leg_offset=leg_offset,
        leg_length=leg_length,
        leg_forward=leg_forward,
        pair_kind=tables[0],
        pair_const=tables[1],
        pair_ci=tables[2],
        pair_cj=tables[3],
        section_offset=section_offset,
        rules=rules,
        step_sections=step_sections,
        car_code=np.array([[k // 3 - 1, k % 3 - 1] for k in range(n)], dtype=np.float32),
        slots=int(users.max()),
        security_distance=float(params.security_distance),
        max_speed=float(params.max_speed),
        max_acceleration=float(params.max_acceleration),
        max_deceleration=float(params.max_deceleration),
        time_step=float(params.time_step),
        episode_steps=params.episode_steps,
    )
    for field in fields(layout):  # shared by every env (and cached): read-only
        value = getattr(layout, field.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return layout


def _route(scenario: Scenario, pieces, path: str, goal) -> list[tuple[str, bool, float]]:
    """(piece, forward, start position) of every piece of ``path`` before ``goal``; ``pieces`` may
    be the network's pieces or the scenario's sections themselves."""
    legs: list[tuple[str, bool, float]] = []
    offset = 0
    for step in scenario.path(path).steps:
        section = scenario.section(step.section)
        own, node = [], section.start
        while node != section.end:  # chain the section's pieces from its start node
            piece = next(p for p in pieces if getattr(p, "section", p.name) == section.name and p.start == node)
            own.append(piece)
            node = piece.end
        for piece in own if step.forward else own[::-1]:
            if offset < goal:
                legs.append((piece.name, step.forward, float(offset)))
            offset += piece.length
    return legs


def _most_touched(route: list[tuple[str, bool, float]], reach: float) -> int:
    """How many legs of ``route`` a stretch [p, p + reach] can touch, at most (p on leg k, before
    the start of leg k + 1)."""
    starts = [offset for _, _, offset in route] + [np.inf]
    return max(1 + sum(1 for s in starts[k + 1:-1] if s <= starts[k + 1] + reach) for k in range(len(route)))


def _rule_rows(tables) -> np.ndarray:
    """``Layout.rules`` from the (n, n, S, S) tables of :func:`_pair_tables`."""
    kind, const, ci, cj = tables
    i, j = np.triu_indices(kind.shape[0], 1)
    kind, const, ci, cj = kind[i, j], const[i, j], ci[i, j], cj[i, j]
    same = kind == SAME_DIRECTION
    rows = np.zeros(kind.shape + (4,))
    rows[..., 0] = np.where(kind == NONE, np.inf, np.where(kind == LINEAR, const, 0.0))
    rows[..., 1] = np.where(same, 1.0, np.where(kind == LINEAR, ci, 0.0))
    rows[..., 2] = np.where(same, -1.0, np.where(kind == LINEAR, cj, 0.0))
    rows[..., 3] = same
    return rows


def _pair_tables(routes, pieces, leg_length: np.ndarray, width: int):
    """The three rules of section 2 for car i on leg ka and car j on leg kb.

    1. same directed piece: |rel_i - rel_j| >= e;
    2. neighbouring pieces (two pieces meeting at a node): the distances of the two cars to that
       node add up to at least e. This contains the paper's rule 2 (a car following another across
       a node; two cars heading for one node from opposite sides) and also covers two cars merging
       into or diverging from one node, which the paper's wording leaves out; it is the rule of the
       independent validator (``traffic.validate``), so a validated plan never collides here;
    3. same piece, opposite directions: never.
    """
    ends = {p.name: (p.start, p.end) for p in pieces}
    n = len(routes)
    kind = np.zeros((n, n, width, width), dtype=np.int8)
    const, ci, cj = (np.zeros((n, n, width, width)) for _ in range(3))
    for i, j in ((i, j) for i in range(n) for j in range(n) if i != j):
        for ka, (pa, da, _) in enumerate(routes[i]):
            for kb, (pb, db, _) in enumerate(routes[j]):
                if pa == pb:
                    kind[i, j, ka, kb] = SAME_DIRECTION if da == db else OPPOSITE
                    continue
                entry_a, exit_a = ends[pa] if da else ends[pa][::-1]
                entry_b, exit_b = ends[pb] if db else ends[pb][::-1]
                shared = {entry_a, exit_a} & {entry_b, exit_b}
                if len(shared) > 1:
                    raise ValueError(f"pieces {pa} and {pb} meet at two nodes: a gap through one node is ambiguous")
                if not shared:
                    continue
                (node,) = shared
                # distance to the node: L - rel when it is the exit, rel when it is the entry
                la, lb = leg_length[i, ka], leg_length[j, kb]
                c0 = (la if node == exit_a else 0.0) + (lb if node == exit_b else 0.0)
                kind[i, j, ka, kb] = LINEAR
                const[i, j, ka, kb] = c0
                ci[i, j, ka, kb] = -1.0 if node == exit_a else 1.0
                cj[i, j, ka, kb] = -1.0 if node == exit_b else 1.0
    return kind, const, ci, cj


@functools.cache
def distribution_layout(name: str) -> Layout:
    """The layout of a distribution's scenario, drawing its initial states with its sampling."""
    d = distribution(name)
    scenario = load(d.scenario_path())
    if d.episode_steps is not None:
        scenario = replace(scenario, params=replace(scenario.params, episode_steps=d.episode_steps))
    return replace(build_layout(scenario), sampling=d.sampling)
