"""Safe-interval path planning (SIPP) for CBS constraints: the same optimal paths as space-time
A*, with one search state per (vertex, safe interval) instead of per (vertex, time step).

A vertex's safe intervals are the maximal time ranges in which the agent may stay there: a
vertex constraint at t removes t; a wait constraint (v -> v during step t) separates t - 1 from
t. Most vertices carry no constraint and have the single interval [0, inf). Moving u -> v leaves
u at the earliest time at or after the arrival at u for which the move is not forbidden, still
inside u's interval and v's. States are ordered by f = t + h(v), ties by larger t, then first
in, first out; with the exact hop-distance heuristic the first state expanded on an interval
has the earliest arrival there, so the result is cost-optimal.

As in ``search.astar``, once t reaches the latest constraint time the rest of the path is read
off the distance table.
"""

from __future__ import annotations

import bisect
import heapq

from search.astar import SearchStats, descend
from search.constraints import ConstraintTable
from search.roadmap import UNREACHABLE

INF = 1 << 60


def safe_intervals(table: ConstraintTable) -> dict[int, list[tuple[int, int]]]:
    """Vertex -> sorted list of safe intervals ``(start, end)`` (inclusive) for constrained
    vertices only; an absent vertex has the single interval ``(0, INF)``."""
    blocked: dict[int, set[int]] = {}
    splits: dict[int, set[int]] = {}
    for v, t in table.vertex:
        blocked.setdefault(v, set()).add(t)
    for u, v, t in table.motion:
        if u == v:
            splits.setdefault(v, set()).add(t)
    out = {}
    for v in set(blocked) | set(splits):
        b = blocked.get(v, set())
        s = splits.get(v, set())
        cuts = sorted(b | s)
        intervals = []
        start = 0
        for t in cuts:
            if t in b:  # t itself is forbidden
                if start <= t - 1:
                    intervals.append((start, t - 1))
                start = max(start, t + 1)
            else:  # cannot be here at both t - 1 and t
                if start <= t - 1:
                    intervals.append((start, t - 1))
                start = max(start, t)
        intervals.append((start, INF))
        out[v] = intervals
    return out


def sipp(
    adj,
    h,
    start: int,
    goal: int,
    table: ConstraintTable,
    stats: SearchStats | None = None,
    max_expansions: int | None = None,
) -> list[int] | None:
    """Cost-optimal path obeying ``table`` (identical cost to ``space_time_astar``), or None."""
    if stats is not None:
        stats.calls += 1
    if h[start] >= UNREACHABLE:
        return None
    iv = safe_intervals(table)
    motion = table.motion
    latest = table.latest
    whole = [(0, INF)]
    s_iv = iv.get(start, whole)
    if s_iv[0][0] > 0:
        return None  # the start is forbidden at time 0
    # state key (v, interval index); info: key -> (arrival t, parent key)
    info = {(start, 0): (0, None)}
    closed = set()
    heap = [(h[start], 0, 0, start, 0)]
    counter = 1
    expansions = 0
    try:
        while heap:
            _, negt, _, u, k = heapq.heappop(heap)
            key = (u, k)
            t = -negt
            if key in closed or info[key][0] != t:
                continue
            closed.add(key)
            expansions += 1
            if t >= latest:
                return _trace(info, key) + descend(adj, h, u)
            end = iv.get(u, whole)[k][1]
            if u == goal and end == INF and table.may_finish_at(t):
                return _trace(info, key)
            if max_expansions is not None and expansions > max_expansions:
                return None
            last_leave = end + 1 if end < INF else INF  # latest arrival time elsewhere
            for v in adj[u]:
                hv = h[v]
                if hv >= UNREACHABLE:
                    continue
                ivs = iv.get(v)
                if ivs is None:  # unconstrained vertex: one interval
                    a = t + 1
                    while (u, v, a) in motion:
                        a += 1
                    if a > last_leave:
                        continue
                    _push(info, closed, heap, (v, 0), a, key, hv, counter)
                    counter += 1
                    continue
                j = max(0, bisect.bisect_right(ivs, (t + 1, INF)) - 1)
                for idx in range(j, len(ivs)):
                    c, d = ivs[idx]
                    if c > last_leave:
                        break
                    if d < t + 1:
                        continue
                    a = max(t + 1, c)
                    hi = min(last_leave, d)
                    while a <= hi and (u, v, a) in motion:
                        a += 1
                    if a <= hi:
                        _push(info, closed, heap, (v, idx), a, key, hv, counter)
                        counter += 1
        return None
    finally:
        if stats is not None:
            stats.expansions += expansions


def _push(info, closed, heap, nkey, a, parent, hv, counter):
    if nkey in closed:
        return
    old = info.get(nkey)
    if old is not None and old[0] <= a:
        return
    info[nkey] = (a, parent)
    heapq.heappush(heap, (a + hv, -a, counter, nkey[0], nkey[1]))


def _trace(info, key) -> list[int]:
    """Vertices per time step, with the waits between arrivals filled in."""
    stops = []
    while key is not None:
        t, parent = info[key]
        stops.append((key[0], t))
        key = parent
    stops.reverse()
    path = [stops[0][0]]
    for (u, tu), (v, tv) in zip(stops, stops[1:]):
        path.extend([u] * (tv - tu - 1))
        path.append(v)
    return path
