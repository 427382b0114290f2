"""Random routes on a SUMO grid made by ``netgenerate --grid`` (models/traffic/sumo/README.md).

    python bench/sumo_grid_routes.py --columns 4 --rows 4 --cars 24 --seed 1 > grid4x4.rou.xml

Junctions are named as netgenerate names them (column letter, row digit: A0, B0, ..., D3), each edge
by its two junctions. Each route is a random walk of 3 to 6 edges that visits no junction twice;
two cars drive each route, both departing at time 0, at departPos 4 and 9 on its first edge (5
apart, at least 4 from each junction: more than the default security distance 3 from any car on
another street). No two routes start on the same street (in either direction): a car ahead on its
first edge would break the security distance at time 0, and two cars on one street in opposite
directions are forbidden at any distance (docs/traffic.md, rule 3).
"""

from __future__ import annotations

import argparse
import random
import string


def junctions(columns: int, rows: int) -> list[str]:
    return [f"{string.ascii_uppercase[c]}{r}" for c in range(columns) for r in range(rows)]


def neighbours(name: str, columns: int, rows: int) -> list[str]:
    c, r = string.ascii_uppercase.index(name[0]), int(name[1:])
    steps = ((c + 1, r), (c - 1, r), (c, r + 1), (c, r - 1))
    return [f"{string.ascii_uppercase[x]}{y}" for x, y in steps if 0 <= x < columns and 0 <= y < rows]


def walk(rng: random.Random, columns: int, rows: int, used: set[frozenset[str]]) -> list[str] | None:
    """A random walk of 3 to 6 edges from a random junction, or None if it starts on a used street."""
    node = rng.choice(junctions(columns, rows))
    route, length = [node], rng.randint(3, 6)
    while len(route) <= length:
        ways = [n for n in neighbours(route[-1], columns, rows) if n not in route]
        if not ways:
            break
        route.append(rng.choice(ways))
    if len(route) < 4 or frozenset(route[:2]) in used:
        return None
    return route


def routes_xml(columns: int, rows: int, cars: int, seed: int) -> str:
    rng = random.Random(seed)
    used: set[frozenset[str]] = set()
    lines = [f"<!-- {cars} cars on {(cars + 1) // 2} random routes of the {columns} x {rows} grid, written by"
             f" bench/sumo_grid_routes.py (columns {columns}, rows {rows}, cars {cars}, seed {seed}) -->",
             "<routes>"]
    vehicles = []
    for k in range((cars + 1) // 2):
        route = None
        while route is None:
            route = walk(rng, columns, rows, used)
        used.add(frozenset(route[:2]))
        edges = " ".join(a + b for a, b in zip(route, route[1:], strict=False))
        lines.append(f'    <route id="r{k}" edges="{edges}"/>')
        vehicles += [f'    <vehicle id="c{k}a" route="r{k}" depart="0" departPos="4"/>',
                     f'    <vehicle id="c{k}b" route="r{k}" depart="0" departPos="9"/>']
    return "\n".join(lines + vehicles[:cars] + ["</routes>"]) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--columns", type=int, default=4)
    parser.add_argument("--rows", type=int, default=4)
    parser.add_argument("--cars", type=int, default=24)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    print(routes_xml(args.columns, args.rows, args.cars, args.seed), end="")


if __name__ == "__main__":
    main()
