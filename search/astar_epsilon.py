"""A*-epsilon (focal search) over (vertex, t): ECBS's low level.

OPEN holds states by f = t + h; FOCAL holds the states with f <= w * f_min, ordered by the number
of conflicts accumulated along the path with the other agents' current paths (tested with
``ReservationTable``, vectorised over all other agents), then by f, then by larger t, then first
in, first out. The returned path costs at most w times f_min, and f_min (returned too) is a lower
bound on the agent's optimal cost under its constraints. Landmarks (positive constraints) prune
the states that cannot reach the next one in time and raise f as in ``search.astar``.

Once t reaches both the latest constraint and the end of every other path, nothing changes any
more; the rest of the path is read off the exact distance table.
"""

from __future__ import annotations

import heapq

from search.astar import SearchStats, arrival_bound, descend, trace
from search.conflicts import ReservationTable
from search.constraints import ConstraintTable
from search.roadmap import UNREACHABLE


def _settled_tail(adj, h, u: int, t: int, reservations) -> tuple[list[int], int]:
    """Past every constraint: the rest of a shortest path from u (``descend``) and its
    conflicts with the reservations, from time t on."""
    rest = descend(adj, h, u)
    extra = 0
    prev = u
    for k, v in enumerate(rest):
        extra += int(reservations.move_conflicts(prev, [v], t + k + 1)[0])
        prev = v
    return rest, extra


def _relax(info, open_heap, focal, pending, sid, c, nt, n, succ, counts, fs, bound, counter) -> int:
    """The successors of state ``sid`` (``c`` conflicts so far): each into OPEN when new, its
    record lowered when it has fewer conflicts, and into FOCAL when its f is within ``bound``
    (else waiting by f); returns the FOCAL counter. An f below 0: a landmark out of reach."""
    for v, k, nf in zip(succ, counts, fs):
        if nf < 0:
            continue
        nid = nt * n + v
        nc = c + k
        old = info.get(nid)
        if old is None:
            info[nid] = [nc, sid, nf, False]
            heapq.heappush(open_heap, (nf, nid))
        elif not old[3] and nc < old[0]:
            old[0], old[1] = nc, sid
        else:
            continue
        if nf <= bound:
            heapq.heappush(focal, (nc, nf, -nt, counter, nid))
            counter += 1
        elif old is None:
            heapq.heappush(pending, (nf, nid))
    return counter


def focal_astar(
    adj,
    h,
    start: int,
    goal: int,
    table: ConstraintTable,
    w: float,
    reservations: ReservationTable,
    stats: SearchStats | None = None,
    max_expansions: int | None = None,
    dist_to=None,
):
    """Returns ``(path, f_min, conflicts)`` or None. ``dist_to(v)``: hop distances to vertex v
    (needed when ``table`` has landmarks, the positive constraints of disjoint splitting)."""
    if stats is not None:
        stats.calls += 1
    if not table.feasible or h[start] >= UNREACHABLE or (start, 0) in table.vertex:
        return None
    last_mark = max(table.landmarks, default=-1)
    f_of = arrival_bound(table, h, goal, dist_to) if last_mark >= 0 else None
    f0 = f_of(start, 0) if f_of is not None else h[start]
    if f0 < 0:
        return None
    vertex, motion = table.vertex, table.motion
    settle = max(table.latest, reservations.horizon)
    n = len(adj)
    sid0 = start
    # state id -> [conflicts, parent id, f, closed]
    info = {sid0: [0, -1, f0, False]}
    open_heap = [(f0, sid0)]
    pending: list[tuple] = []  # states not yet in FOCAL, by f
    focal = [(0, f0, 0, 0, sid0)]
    counter = 1
    f_min = f0
    expansions = 0
    try:
        while focal or pending:
            while open_heap and info[open_heap[0][1]][3]:
                heapq.heappop(open_heap)
            if not open_heap:
                return None
            new_min = open_heap[0][0]
            if new_min > f_min:
                f_min = new_min
                bound = w * f_min
                while pending and pending[0][0] <= bound:
                    f, sid = heapq.heappop(pending)
                    st = info[sid]
                    if not st[3]:
                        heapq.heappush(focal, (st[0], f, -(sid // n), counter, sid))
                        counter += 1
            if not focal:
                continue
            c, f, _, _, sid = heapq.heappop(focal)
            st = info[sid]
            if st[3] or c != st[0]:
                continue  # expanded already, or a stale entry
            st[3] = True
            expansions += 1
            t, u = divmod(sid, n)
            if t >= settle:
                rest, extra = _settled_tail(adj, h, u, t, reservations)
                return trace(sid, n, lambda k: info[k][1]) + rest, f_min, c + extra
            if u == goal and table.may_finish_at(t):
                return trace(sid, n, lambda k: info[k][1]), f_min, c + reservations.rest_conflicts(u, t)
            if max_expansions is not None and expansions > max_expansions:
                return None
            nt = t + 1
            succ = [
                v for v in adj[u] + [u] if h[v] < UNREACHABLE and (v, nt) not in vertex and (u, v, nt) not in motion
            ]
            if not succ:
                continue
            counts = reservations.move_conflicts(u, succ, nt)
            fs = [f_of(v, nt) for v in succ] if nt <= last_mark else [nt + h[v] for v in succ]  # type: ignore[misc]
            counter = _relax(info, open_heap, focal, pending, sid, c, nt, n, succ, counts, fs, w * f_min, counter)
        return None
    finally:
        if stats is not None:
            stats.expansions += expansions
