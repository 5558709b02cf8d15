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

from search.astar import SearchStats, cost_to_go, tail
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
    for v, t in table.waits:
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
    for v, tf in table.clear_vertex.items():  # forbidden for good from tf on
        out[v] = [(c, min(d, tf - 1)) for c, d in out.get(v, [(0, INF)]) if c < tf]
    return out


def sipp(
    adj,
    h,
    start: int,
    goal: int,
    table: ConstraintTable,
    stats: SearchStats | None = None,
    max_expansions: int | None = None,
    dist_to=None,
) -> list[int] | None:
    """Cost-optimal path obeying ``table`` (identical cost to ``space_time_astar``), or None.

    Landmarks (positive constraints: the agent at vertex v at time t) cut the search into
    segments: from the start (or the previous landmark) to the next landmark at exactly its
    time, then from the last landmark to the goal. The segments share nothing but their ends, so
    the concatenation is cost-optimal and feasible exactly when every segment is. ``dist_to(v)``
    (hop distances to v) is needed when there are landmarks."""
    if stats is not None:
        stats.calls += 1
    if not table.feasible or h[start] >= UNREACHABLE:
        return None
    iv = safe_intervals(table)
    counter = [0]  # expansions, over all segments

    def segment(v0, t0, target, cap):
        if target is None:
            return _segment(adj, h, v0, t0, iv, table, None, counter, max_expansions, goal, cap=cap)
        if dist_to is None:
            raise ValueError("sipp needs dist_to when the table has landmarks")
        return _segment(adj, dist_to(target[0]), v0, t0, iv, table, target, counter, max_expansions)

    try:
        return join_segments(start, goal, table, segment)
    finally:
        if stats is not None:
            stats.expansions += counter[0]


def join_segments(start: int, goal: int, table: ConstraintTable, segment) -> list[int] | None:
    """The landmark plan of ``sipp``, for any implementation of its segments:
    ``segment(v0, t0, target, cap)`` searches from v0 at time t0 to ``target = (v, t)`` (there at
    exactly t) or, when None, to the goal for good (arriving by ``cap`` unless None), and returns
    the vertices from t0 on, or None."""
    marks = sorted(table.landmarks.items())
    # landmarks on the goal after the last one elsewhere: an agent resting there meets them
    k = len(marks)
    while k and marks[k - 1][1] == goal:
        k -= 1
    lead, trail = marks[:k], marks[k:]
    path, t0 = [start], 0

    def to(tl, vl):  # extend ``path`` to be at vl at exactly tl
        nonlocal t0
        if tl == t0:
            ok = vl == path[-1]
        else:
            seg = segment(path[-1], t0, (vl, tl), None)
            ok = seg is not None
            if ok:
                path.extend(seg[1:])
        t0 = tl
        return ok

    for tl, vl in lead:
        if not to(tl, vl):
            return None
    for tl, _ in trail:
        # arriving by tl and resting meets this landmark and the later ones, and beats any path
        # that is still travelling at tl; failing that, the path passes the goal at tl
        seg = segment(path[-1], t0, None, tl)
        if seg is not None:
            return path + seg[1:]
        if not to(tl, goal):
            return None
    seg = segment(path[-1], t0, None, None)
    return None if seg is None else path + seg[1:]


def _segment(adj, h, start, t0, iv, table, target, counter, max_expansions, goal=-1, cap=None):
    """SIPP from ``start`` at time ``t0``: to ``target = (v, t)`` (there at exactly t), or, when
    ``target`` is None, to ``goal`` where the agent may stay for good (arriving by ``cap`` when
    given). ``h``: hop distances to the segment's end vertex. Vertices from t0 on, or None."""
    target_cap = cap if cap is not None else (target[1] if target is not None else INF)
    motion = table.motion
    whole = [(0, INF)]
    # the final segment: exact cost-to-go once the clear constraints hold (``cost_to_go``)
    static, dist = cost_to_go(table, adj, h, goal) if target is None else (None, h)
    clear_move = table.clear_move
    s_ivs = iv.get(start, whole)
    k0 = next((k for k, (c, d) in enumerate(s_ivs) if c <= t0 <= d), None)
    if k0 is None or h[start] >= UNREACHABLE:
        return None
    if target is not None:
        tv, tt = target
    if t0 + h[start] > target_cap:
        return None
    # the last segment may read the rest off the distance table once past every constraint
    latest = table.latest if target is None else INF
    info = {(start, k0): (t0, None)}  # state key (v, interval index) -> (arrival t, parent key)
    closed = set()
    heap = [(t0 + h[start], -t0, 0, start, k0)]
    pushed = 1
    while heap:
        _, negt, _, u, k = heapq.heappop(heap)
        if u < 0:  # a finished path: waits at the goal until the length constraint allows
            done = (-1 - u, k)
            return _trace(info, done) + [done[0]] * (-negt - info[done][0])
        key = (u, k)
        t = -negt
        if key in closed or info[key][0] != t:
            continue
        closed.add(key)
        counter[0] += 1
        end = iv.get(u, whole)[k][1]
        if target is not None:
            if u == tv and end >= tt:
                return _trace(info, key) + [u] * (tt - t)
        else:
            if t >= latest:
                return _trace(info, key) + tail(adj, table, h, dist, u)
            if u == goal and end == INF:
                if table.may_finish_at(t):
                    return _trace(info, key)
                wait = max(t, table.finish_after + 1)  # the last interval: nothing else forbids resting
                if wait > t and table.may_finish_at(wait) and wait <= target_cap:
                    heapq.heappush(heap, (wait, -wait, pushed, -1 - u, k))
                    pushed += 1
        if max_expansions is not None and counter[0] > max_expansions:
            return None
        last_leave = end + 1 if end < INF else INF  # latest arrival time elsewhere
        for v in adj[u]:
            hv = h[v]
            if hv >= UNREACHABLE:
                continue
            cm = clear_move.get((u, v)) if clear_move else None
            ivs = iv.get(v)
            if ivs is None:  # unconstrained vertex: one interval
                a = t + 1
                while (u, v, a) in motion:
                    a += 1
                if cm is not None and a >= cm:
                    continue
                if static is not None and a >= static:
                    hv = dist[v]
                if a > last_leave or hv >= UNREACHABLE or a + hv > target_cap:
                    continue
                _push(info, closed, heap, (v, 0), a, key, hv, pushed)
                pushed += 1
                continue
            pushed = _into_intervals(
                info, closed, heap, key, u, v, t, ivs, hv, last_leave, motion, cm, static, dist, target_cap, pushed
            )
    return None


def _into_intervals(info, closed, heap, key, u, v, t, ivs, hv, last_leave, motion, cm, static, dist, cap, pushed):
    """The moves from state ``key`` (at u, time t) into each safe interval ``ivs`` of v that it
    can reach (the earliest arrival in each, past forbidden moves); returns the push counter."""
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
        if cm is not None and a >= cm:
            break  # later intervals arrive later still
        ha = dist[v] if static is not None and a >= static else hv
        if a <= hi and ha < UNREACHABLE and a + ha <= cap:
            _push(info, closed, heap, (v, idx), a, key, ha, pushed)
            pushed += 1
    return pushed


def _push(info, closed, heap, nkey, a, parent, hv, counter):
    if nkey in closed:
        return
    old = info.get(nkey)
    if old is not None and old[0] <= a:
        return
    info[nkey] = (a, parent)
    heapq.heappush(heap, (a + hv, -a, counter, nkey[0], nkey[1]))


def _trace(info, key) -> list[int]:
    """Vertices per time step from the first state's arrival, with the waits between arrivals
    filled in."""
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
