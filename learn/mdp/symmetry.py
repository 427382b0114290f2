"""Car symmetries of a layout: permutations of the cars under which the MDP is the same (issue 24).

A permutation ``perm`` (car ``k`` of a state becomes car ``perm[k]``) is a *symmetry* when every
quantity the dynamics read (``learn.mdp.dynamics``: ``step``, ``move``, ``pair_gaps``, ``crosses``)
is invariant under it: each car's goal and route sections (``Layout.goal``,
``Layout.section_offset``) equal those of its image, and the rules between every two cars i, j
(``Layout.rules``, seen from i) equal those between ``perm[i]`` and ``perm[j]``. The rewards are
sums and means over cars, the success is "every car off the road", so then
``step(permute(s), permute(a)) == permute(step(s, a))`` exactly: a solver episode from s, permuted,
is an episode from the permuted state with the same rewards, success and safety (tested in
tests/test_symmetry.py against the dynamics). On ``four_way.yaml`` (the ``coordination``
benchmark) all 24 permutations of its four cars are symmetries; on the paper's network only the
identity is. Equality is exact on the float tables: a permutation that the tables' rounding tells
apart is not used, which only loses data, never adds a wrong transition.
"""

from __future__ import annotations

import numpy as np

from learn.mdp.dynamics import Cars
from learn.mdp.features import decode, observation
from learn.mdp.layout import Layout


def _oriented_rules(layout: Layout) -> np.ndarray:
    """(n, n, S, S, 4): the rule rows of car i on its section sa and car j on sb, seen from i (the
    pairs i > j of ``Layout.rules`` transposed, their coefficients swapped); the diagonal is unused."""
    n, width = layout.n_cars, layout.rules.shape[1]
    table = np.zeros((n, n, width, width, 4))
    a, b = layout.pairs
    table[a, b] = layout.rules
    table[b, a] = np.swapaxes(layout.rules, 1, 2)[..., [0, 2, 1, 3]]
    return table


def car_symmetries(layout: Layout) -> tuple[tuple[int, ...], ...]:
    """Every symmetry of ``layout`` (module docstring), the identity first; a backtracking search
    that assigns the cars' images one by one and checks each new car against those assigned."""
    n, rules = layout.n_cars, _oriented_rules(layout)
    alike = [[j for j in range(n) if layout.goal[i] == layout.goal[j]
              and np.array_equal(layout.section_offset[i], layout.section_offset[j])] for i in range(n)]
    found: list[tuple[int, ...]] = []

    def extend(perm: list[int]) -> None:
        i = len(perm)
        if i == n:
            found.append(tuple(perm))
            return
        for j in alike[i]:
            if j not in perm and all(np.array_equal(rules[i, k], rules[j, perm[k]])
                                     and np.array_equal(rules[k, i], rules[perm[k], j]) for k in range(i)):
                extend(perm + [j])

    extend([])
    return tuple(found)


def permute_cars(cars: Cars, perm: tuple[int, ...]) -> Cars:
    """The state in which car ``perm[k]`` is what car ``k`` of ``cars`` is (batches: the last axis)."""
    inverse = np.argsort(perm)
    return Cars(*(np.asarray(field)[..., inverse] for field in cars))


def permute_actions(actions: np.ndarray, perm: tuple[int, ...]) -> np.ndarray:
    """The actions with car ``perm[k]`` doing what car ``k`` did."""
    return np.asarray(actions)[..., np.argsort(perm)]


def augment(layout: Layout, observations: np.ndarray, actions: np.ndarray, features: bool = False,
            perms: tuple[tuple[int, ...], ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Observations (the paper's, without features) and actions with their images under every symmetry
    (``car_symmetries`` unless ``perms`` is given), the originals first: ``len(perms)`` times as many rows.
    The images are observed afresh from the decoded cars (``learn.mdp.features.decode``: positions
    up to float32 rounding), with the per-car features when ``features``."""
    perms = car_symmetries(layout) if perms is None else perms
    cars = decode(layout, np.asarray(observations, np.float32))
    obs = [observation(layout, permute_cars(cars, p), features) for p in perms]
    return np.concatenate(obs), np.concatenate([permute_actions(actions, p) for p in perms]).astype(np.float32)
