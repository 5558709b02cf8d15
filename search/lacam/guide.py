"""Move preferences: the order in which PIBT tries an agent's candidate moves.

PIBT tries each agent's moves (its neighbours and its wait) by a per-agent key on the target
vertex, lowest first, ties broken by "no other agent stands there", then the seeded noise
(``search.lacam.pibt.candidates``). A guide gives that key as ``Tables.guide[i][v]``, an integer
per agent and vertex, fixed for the instance; both implementations read the same table, so the
compiled kernel and the reference stay step for step equal under every guide. Only the order of
the candidates changes: priorities, pushes, shoves and the search's costs keep the hop distances.

- ``distance`` (the default): the hop distance to the agent's goal, PIBT's own order.
- ``congestion``: the distance on a roadmap whose moves cost more where many agents' shortest
  paths run. Every agent's shortest path is traced (down its distances, ties to the lower
  vertex id); a move along edge {u, v} then costs ``1 + CONGESTION_WEIGHT * k``, ``k`` the number
  of those paths using that edge in either direction (opposing flows are what jam a corridor),
  and the guide is each agent's least cost to its goal on those weights, scaled by ``SCALE``
  and rounded. It is per-instance work and runs on the search's clock.
"""

from __future__ import annotations

import numpy as np

SCALE = 1000  # keys are weighted distances in thousandths of a step
CONGESTION_WEIGHT = 0.5
GUIDES = ("distance", "congestion")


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


__all__ = ["CONGESTION_WEIGHT", "GUIDES", "SCALE", "congestion_guide", "guide_of", "shortest_paths"]
