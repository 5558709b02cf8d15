"""Space-time A* over (vertex, t) with unit-time moves and waits.

The heuristic is the exact hop distance to the goal (breadth-first search from the goal,
computed once per agent by ``search.roadmap.Roadmap.hop_distances_to`` and reused). Ties on
f = t + h are broken by the larger t (closer to the goal), then first in, first out, so runs are
deterministic.

No horizon is needed: once t reaches the agent's latest constraint time, nothing can block it
any more, the heuristic is exact, and the rest of the path is read off the distance table.
States therefore never pass that time and the search always terminates.
"""

from __future__ import annotations

import heapq

from search.constraints import ConstraintTable
from search.roadmap import UNREACHABLE


class SearchStats:
    __slots__ = ("calls", "expansions")

    def __init__(self):
        self.calls = 0
        self.expansions = 0


def descend(adj: list[list[int]], h: list[int], v: int) -> list[int]:
    """Shortest path from ``v`` to the goal of ``h`` (lowest vertex id among equal choices)."""
    out = []
    while h[v] > 0:
        d = h[v] - 1
        v = min(w for w in adj[v] if h[w] == d)
        out.append(v)
    return out


def space_time_astar(adj: list[list[int]], h: list[int], start: int, goal: int, table: ConstraintTable,
                     stats: SearchStats | None = None, max_expansions: int | None = None) -> list[int] | None:
    """Cost-optimal path ``[v_0 = start, ..., v_T = goal]`` obeying ``table``, or None."""
    if stats is not None:
        stats.calls += 1
    if h[start] >= UNREACHABLE or (start, 0) in table.vertex:
        return None
    vertex, motion = table.vertex, table.motion
    latest = table.latest
    n = len(adj)
    parent = {start: -1}  # state id t * n + v -> parent state id
    heap = [(h[start], 0, 0, start, 0)]
    counter = 1
    expansions = 0
    try:
        while heap:
            _, _, _, u, t = heapq.heappop(heap)
            expansions += 1
            if t >= latest:
                return trace(t * n + u, n, parent.__getitem__) + descend(adj, h, u)
            if u == goal and table.may_finish_at(t):
                return trace(t * n + u, n, parent.__getitem__)
            if max_expansions is not None and expansions > max_expansions:
                return None
            nt = t + 1
            sid = t * n + u
            base = nt * n
            for v in adj[u] + [u]:
                nid = base + v
                if nid in parent or (v, nt) in vertex or (u, v, nt) in motion:
                    continue
                hv = h[v]
                if hv >= UNREACHABLE:
                    continue
                parent[nid] = sid
                heapq.heappush(heap, (nt + hv, -nt, counter, v, nt))
                counter += 1
        return None
    finally:
        if stats is not None:
            stats.expansions += expansions


def trace(sid: int, n: int, parent_of) -> list[int]:
    """Vertices from the root state to state ``sid`` (state id = t * n + v; root's parent -1)."""
    out = []
    while sid != -1:
        out.append(sid % n)
        sid = parent_of(sid)
    out.reverse()
    return out
