"""Conflict-avoidance tables: how many of the other agents' current paths a move would conflict
with, for the low level's tie-breaking among cost-optimal paths (ICBS/CBSH) and ECBS's focal
search.

Both kinds answer ``move_conflicts(u, vs, t)`` (per candidate move ``u -> v`` during step t, the
number of other agents it conflicts with) and ``rest_conflicts(v, t)`` (the (agent, step)
conflicts of resting at ``v`` from time t on), and expose ``horizon`` (the last time at which
another agent still moves).

- ``GraphCAT``: hashed occupancy for the ``graph`` model (same vertex at the same time, swaps).
- ``search.conflicts.ReservationTable``: the geometric models (``swept``, ``kinematic``), with a
  broad phase over all agents and the exact pair test of ``search.conflicts``.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence

import numpy as np

from search.conflicts import ReservationTable, vertex_reach


def path_conflicts(cat, path) -> int:
    """The (agent, step) conflicts of ``path`` with the table's paths, counted as the low level
    counts them: each move (or wait) of steps 1..T, then resting at the end from T on."""
    T = len(path) - 1
    total = cat.rest_conflicts(int(path[T]), T)
    for t in range(1, T + 1):
        total += cat.move_conflicts(int(path[t - 1]), [int(path[t])], t)[0]
    return total


class GraphCAT:
    """Vertex occupancy and swaps of the other agents' paths (``graph`` conflicts)."""

    def __init__(self, paths: Sequence, agent: int):
        self.at: dict[tuple[int, int], int] = {}  # (v, t) -> agents there, t <= their arrival
        self.swap: dict[tuple[int, int, int], int] = {}  # (u, v, t) -> agents moving u -> v in step t
        self.resting: dict[int, list[int]] = {}  # v -> sorted arrival times of agents resting there
        self.visits: dict[int, list[int]] = {}  # v -> sorted times some agent is there (before resting)
        self.horizon = 0
        for k, p in enumerate(paths):
            if k == agent or p is None:
                continue
            p = [int(x) for x in p]
            end = len(p) - 1
            self.horizon = max(self.horizon, end)
            for t, v in enumerate(p):
                self.at[(v, t)] = self.at.get((v, t), 0) + 1
                self.visits.setdefault(v, []).append(t)
                if t and p[t - 1] != v:
                    key = (p[t - 1], v, t)
                    self.swap[key] = self.swap.get(key, 0) + 1
            self.resting.setdefault(p[-1], []).append(end)
        for lst in self.resting.values():
            lst.sort()
        for lst in self.visits.values():
            lst.sort()

    def move_conflicts(self, u: int, vs: Sequence[int], t: int) -> list[int]:
        out = []
        at, swap, resting = self.at, self.swap, self.resting
        for v in vs:
            c = at.get((v, t), 0)
            r = resting.get(v)
            if r:
                c += bisect.bisect_left(r, t)  # arrived before t, still there
            if u != v:
                c += swap.get((v, u, t), 0)
            out.append(c)
        return out

    def rest_conflicts(self, v: int, t: int) -> int:
        vis = self.visits.get(v)
        c = 0 if not vis else len(vis) - bisect.bisect_right(vis, t)
        r = self.resting.get(v)
        return c + (len(r) if r else 0)


class CATFactory:
    """Builds the table for one low-level call on one instance (per-roadmap lists made once)."""

    def __init__(self, instance):
        self.model = instance.conflict_model
        self.positions = instance.roadmap.positions
        self.radii = np.asarray(instance.radii, dtype=np.float64)
        if self.model != "graph":
            self.reach = vertex_reach(instance.roadmap)
            self.lists = (self.positions.tolist(), self.reach.tolist())
            self.pair_cache: dict = {}
            self.moves_of = [nb + [v] for v, nb in enumerate(instance.roadmap.adjacency)]

    def __call__(self, paths: Sequence, agent: int):
        if self.model == "graph":
            return GraphCAT(paths, agent)
        return ReservationTable(
            self.positions, self.radii, self.model, paths, agent, self.reach, self.lists, self.pair_cache, self.moves_of
        )


__all__ = ["CATFactory", "GraphCAT"]
