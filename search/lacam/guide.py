"""Move preferences: the order in which PIBT tries an agent's candidate moves.

PIBT tries each agent's moves (its neighbours and its wait) by a per-agent key on the target
vertex, lowest first, ties broken by "no other agent stands there", then the seeded noise
(``search.lacam.pibt.candidates``). A guide gives that key as ``Tables.guide[i][v]``, an integer
per agent and vertex, fixed for the instance; both implementations read the same table, so the
compiled kernel and the reference stay step for step equal under every guide. Only the order of
the candidates changes: priorities, pushes, shoves and the search's costs keep the hop distances.

- ``distance`` (the default): the hop distance to the agent's goal, PIBT's own order.
A ``MovePreference`` goes further: asked once per configuration (``scores(config, previous)``, one
batched call, not one per agent), it scores every agent's candidates, and PIBT tries them in
that order instead. It is what a learned policy implements (in ``jgt``, which may import
``search``, not the other way round); ``DistancePreference`` is the guide's own order through
that interface. Construct it (and compile what it runs) before the clock; ``begin`` runs on it.

- ``congestion``: the distance on a roadmap whose moves cost more where many agents' shortest
  paths run. Every agent's shortest path is traced (down its distances, ties to the lower
  vertex id); a move along edge {u, v} then costs ``1 + CONGESTION_WEIGHT * k``, ``k`` the number
  of those paths using that edge in either direction (opposing flows are what jam a corridor),
  and the guide is each agent's least cost to its goal on those weights, scaled by ``SCALE``
  and rounded. It is per-instance work and runs on the search's clock.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

SCALE = 1000  # keys are weighted distances in thousandths of a step
CONGESTION_WEIGHT = 0.5
GUIDES = ("distance", "congestion")


class MovePreference(Protocol):
    def begin(self, instance, tables) -> None:
        """Per instance, before its search (on the search's clock)."""

    def scores(self, config: list[int], previous: list[int]) -> np.ndarray:
        """``[M, D]`` floats, ``D`` at least the largest out-degree + 1: agent i's score of its
        j-th candidate move from ``config[i]`` (``tables.adj[config[i]]`` in order, then the
        wait), lower tried first; ties as without a preference (unoccupied, then noise).
        ``previous``: the configuration the search reached ``config`` from (its node's parent
        at the time of the call; ``config`` itself at the root), each agent's last move."""
        ...


def candidate_table(tables) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex its candidates as a padded array: ``[N, D]`` target vertices (neighbours in
    order, then the vertex itself; padding -1) and ``[N]`` counts, ``D`` the largest out-degree + 1."""
    n = len(tables.adj)
    width = 1 + max((len(a) for a in tables.adj), default=0)
    out = np.full((n, width), -1, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    for v, nb in enumerate(tables.adj):
        out[v, : len(nb)] = nb
        out[v, len(nb)] = v
        count[v] = len(nb) + 1
    return out, count


class DistancePreference:
    """The tables' guide (PIBT's own order by default) as a move preference: the same order,
    the same configurations, one call per configuration (``tests/test_lacam.py``)."""

    def begin(self, instance, tables) -> None:
        self.cands, _ = candidate_table(tables)
        big = float(2**30)
        self.keys = np.array([[min(float(x), big) for x in row] + [big] for row in tables.guide])  # [M, N + 1]
        self.rows = np.arange(tables.num_agents)[:, None]

    def scores(self, config: list[int], previous: list[int] | None = None) -> np.ndarray:
        c = self.cands[np.asarray(config)]  # [M, D]; padding -1 reads the last column
        return self.keys[self.rows, c]


def shortest_paths(tables) -> list[list[int]]:
    """Per agent, one shortest path from its start to its goal (down ``dist``, lower id first)."""
    out = []
    for a, s in enumerate(tables.starts):
        d = tables.dist[a]
        p = [s]
        v = s
        while d[v] > 0:
            v = min((x for x in tables.adj[v] if d[x] == d[v] - 1), default=-1)
            if v < 0:  # unreachable goal: the instance check refuses these before a search
                break
            p.append(v)
        out.append(p)
    return out


def congestion_guide(instance, tables, weight: float = CONGESTION_WEIGHT) -> list[list[int]]:
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    rm = instance.roadmap
    n = rm.num_vertices
    src = np.repeat(np.arange(n), np.diff(rm.indptr))
    dst = rm.indices.astype(np.int64)
    lo, hi = np.minimum(src, dst), np.maximum(src, dst)
    use: dict[tuple[int, int], int] = {}
    for p in shortest_paths(tables):
        for u, v in zip(p, p[1:]):
            e = (min(u, v), max(u, v))
            use[e] = use.get(e, 0) + 1
    k = np.array([use.get((int(x), int(y)), 0) for x, y in zip(lo, hi)], dtype=np.float64)
    cost = 1.0 + weight * k
    # least cost from every vertex to each goal: Dijkstra from the goal on the reversed moves
    reverse = csr_matrix((cost, (dst, src)), shape=(n, n))
    goals = sorted(set(tables.goals))
    far = dijkstra(reverse, directed=True, indices=goals)
    row = {g: i for i, g in enumerate(goals)}
    big = 2**30
    out = []
    for g in tables.goals:
        d = far[row[g]]
        keys = np.where(np.isfinite(d), np.rint(d * SCALE), big).astype(np.int64)
        out.append(keys.tolist())
    return out


def guide_of(name: str, instance, tables) -> list[list[int]]:
    """The guide table ``name`` (one of ``GUIDES``) of an instance's tables."""
    if name == "distance":
        return tables.dist
    if name == "congestion":
        return congestion_guide(instance, tables)
    raise ValueError(f"unknown guide {name!r}")


__all__ = [
    "CONGESTION_WEIGHT",
    "GUIDES",
    "SCALE",
    "DistancePreference",
    "MovePreference",
    "candidate_table",
    "congestion_guide",
    "guide_of",
    "shortest_paths",
]
