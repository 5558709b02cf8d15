"""Space-time A* over (vertex, t) with unit-time moves and waits.

The heuristic is the exact hop distance to the goal (breadth-first search from the goal,
computed once per agent by ``search.roadmap.Roadmap.hop_distances_to`` and reused). Ties on
f = t + h are broken by the larger t (closer to the goal), then first in, first out, so runs are
deterministic.

No horizon is needed: once t reaches the agent's latest constraint time, nothing can block it
any more, the heuristic is exact, and the rest of the path is read off the distance table.
States therefore never pass that time and the search always terminates.

With a conflict-avoidance table (``cat``) the search is A* on the lexicographic cost (arrival
time, conflicts with the other agents' current paths): among the cost-optimal paths it returns
one with the fewest (agent, step) conflicts, the tie-break of ICBS. The heuristic (h, 0) stays
consistent in that order, so the first expansion of a state is its best. Landmarks (positive
constraints of disjoint splitting) prune states that cannot reach the next landmark in time and
raise f to the latest landmark's time plus its distance to the goal.
"""

from __future__ import annotations

import bisect
import heapq
import time

from search.constraints import ConstraintTable
from search.roadmap import UNREACHABLE


class SearchStats:
    __slots__ = ("calls", "expansions", "cutoffs")

    def __init__(self):
        self.calls = 0
        self.expansions = 0
        self.cutoffs = 0  # searches stopped by ``max_expansions``


def descend(adj: list[list[int]], h: list[int], v: int, clear_move=None) -> list[int]:
    """Shortest path from ``v`` to the goal of ``h`` (lowest vertex id among equal choices);
    ``clear_move``: moves (u, w) to avoid (``h`` then is the distance without them)."""
    out = []
    while h[v] > 0:
        d = h[v] - 1
        if clear_move:
            v = min(w for w in adj[v] if h[w] == d and (v, w) not in clear_move)
        else:
            v = min(w for w in adj[v] if h[w] == d)
        out.append(v)
    return out


def cost_to_go(table: ConstraintTable, adj, h: list[int], goal: int):
    """``(S, d)``: from time S on the clear constraints all hold and ``d`` (distances without
    their vertices and moves) is the exact cost-to-go; ``(None, h)`` without clear constraints."""
    if not table.has_clear:
        return None, h
    return table.static_from, table.reduced_distances(adj, goal)


def tail(adj, table: ConstraintTable, h: list[int], d: list[int], u: int) -> list[int]:
    """The rest of a path from ``u`` once past every constraint."""
    return descend(adj, d, u, table.clear_move) if table.has_clear else descend(adj, h, u)


def space_time_astar(
    adj: list[list[int]],
    h: list[int],
    start: int,
    goal: int,
    table: ConstraintTable,
    stats: SearchStats | None = None,
    max_expansions: int | None = None,
    cat=None,
    dist_to=None,
    known_cost: int | None = None,
    below: int | None = None,
) -> list[int] | None:
    """Cost-optimal path ``[v_0 = start, ..., v_T = goal]`` obeying ``table``, or None.

    ``cat``: an object with ``move_conflicts(u, vs, t) -> list[int]`` and ``rest_conflicts(v, t)``
    (``search.cat``); among optimal paths, one with the fewest conflicts is returned.
    ``dist_to(v)``: hop distances to vertex ``v`` (needed when ``table`` has landmarks).
    ``known_cost``: the optimal cost, when already known (from SIPP): then only states that can
    still finish by it are kept and the order is (conflicts, later first), so a path without
    conflicts is found by one dive instead of expanding every state of lower f first; None is
    returned when ``max_expansions`` runs out (the caller keeps its path of that cost).
    ``below``: with ``cat``, only paths with fewer conflicts than this count (the caller holds
    one with that many); None when there is none (also when ``max_expansions`` runs out: then
    ``stats.cutoffs`` is counted)."""
    if cat is not None or table.landmarks:
        return _lexicographic_astar(adj, h, start, goal, table, stats, max_expansions, cat, dist_to, known_cost, below)
    if stats is not None:
        stats.calls += 1
    if not table.feasible or h[start] >= UNREACHABLE or (start, 0) in table.vertex:
        return None
    vertex, motion = table.vertex, table.motion
    latest = table.latest
    static, dist = cost_to_go(table, adj, h, goal)
    clear = static is not None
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
                return trace(t * n + u, n, parent.__getitem__) + tail(adj, table, h, dist, u)
            if u == goal and table.may_finish_at(t):
                return trace(t * n + u, n, parent.__getitem__)
            if max_expansions is not None and expansions > max_expansions:
                if stats is not None:
                    stats.cutoffs += 1
                return None
            nt = t + 1
            sid = t * n + u
            base = nt * n
            hh = dist if clear and nt >= static else h  # exact past the clear constraints' start
            for v in adj[u] + [u]:
                nid = base + v
                if nid in parent or (v, nt) in vertex or (u, v, nt) in motion:
                    continue
                if clear and table.blocked(u, v, nt):
                    continue
                hv = hh[v]
                if hv >= UNREACHABLE:
                    continue
                parent[nid] = sid
                heapq.heappush(heap, (nt + hv, -nt, counter, v, nt))
                counter += 1
        return None
    finally:
        if stats is not None:
            stats.expansions += expansions


class _NoConflicts:
    horizon = 0

    @staticmethod
    def move_conflicts(u, vs, t):
        return [0] * len(vs)

    @staticmethod
    def rest_conflicts(v, t):
        return 0


def _successors(adj, h, table, by_time, u: int, nt: int, clear: bool, exact: bool, f_row):
    """The moves out of u in step nt that the table allows (waiting included), and each one's
    arrival bound f (``f_row`` where landmarks or clear constraints reach, else t + h)."""
    blocked = by_time.get(nt)
    if blocked is None:
        succ = adj[u] + [u]
    else:
        bv, bm = blocked
        succ = [v for v in adj[u] + [u] if v not in bv and (u, v) not in bm]
    if clear:
        succ = [v for v in succ if not table.blocked(u, v, nt)]
    return succ, (f_row(succ, nt) if exact else [nt + h[v] for v in succ])


def _lexicographic_astar(adj, h, start, goal, table, stats, max_expansions, cat, dist_to, known_cost=None, below=None):
    if stats is not None:
        stats.calls += 1
    if not table.feasible or h[start] >= UNREACHABLE or (start, 0) in table.vertex:
        return None
    cat = cat if cat is not None else _NoConflicts
    by_time = table.by_time()
    last_mark = max(table.landmarks, default=-1)
    static, dist = cost_to_go(table, adj, h, goal)
    clear = static is not None
    f_of, f_row = arrival_bounds(table, h, goal, dist_to, static, dist)

    f0 = f_of(start, 0)
    if f0 < 0:
        return None
    # with the optimal cost known: drop states of larger f, order by conflicts (f's slot is 0)
    cap = known_cost if known_cost is not None else 1 << 60
    if f0 > cap:
        return None
    keyed = known_cost is None
    c_cap = (1 << 60) if below is None else below  # conflicts must stay below this
    if c_cap <= 0:
        return None
    n = len(adj)
    info = {start: [0, -1, False]}  # state id t * n + v -> [conflicts, parent id, closed]
    heap = [(f0 if keyed else 0, 0, 0, 0, start)]  # (f, conflicts, -t, counter, state id); id -1 - s: finished at s
    counter = 1
    expansions = 0
    try:
        while heap:
            f, c, _, _, sid = heapq.heappop(heap)
            if sid < 0:  # a finished path: the best in lexicographic order
                return trace(-1 - sid, n, lambda k: info[k][1])
            st = info[sid]
            if st[2] or c != st[0]:
                continue
            st[2] = True
            expansions += 1
            t, u = divmod(sid, n)
            if u == goal and table.may_finish_at(t):
                cf = c + cat.rest_conflicts(u, t)
                if cf < c_cap:
                    heapq.heappush(heap, (t if keyed else 0, cf, -t, counter, -1 - sid))
                    counter += 1
            if max_expansions is not None and expansions > max_expansions:
                if stats is not None:
                    stats.cutoffs += 1
                return None
            nt = t + 1
            succ, fs = _successors(adj, h, table, by_time, u, nt, clear, nt <= last_mark or clear, f_row)
            # only the moves that keep f within the cap are counted (the table is the hot spot)
            keep = [(v, fv) for v, fv in zip(succ, fs) if 0 <= fv <= cap]
            if not keep:
                continue
            counts = cat.move_conflicts(u, [v for v, _ in keep], nt)
            base = nt * n
            negt = -nt
            for (v, fv), k in zip(keep, counts):
                nc = c + k
                if nc >= c_cap:
                    continue
                nid = base + v
                old = info.get(nid)
                if old is None:
                    info[nid] = [nc, sid, False]
                elif not old[2] and nc < old[0]:
                    old[0], old[1] = nc, sid
                else:
                    continue
                heapq.heappush(heap, (fv if keyed else 0, nc, negt, counter, nid))
                counter += 1
        return None
    finally:
        if stats is not None:
            stats.expansions += expansions


def arrival_bound(table: ConstraintTable, h: list[int], goal: int, dist_to, static=None, dist=None):
    """See ``arrival_bounds``: its ``f_of``."""
    return arrival_bounds(table, h, goal, dist_to, static, dist)[0]


def arrival_bounds(table: ConstraintTable, h: list[int], goal: int, dist_to, static=None, dist=None):
    """(``f_of``, ``f_row``). ``f_of(v, t)``: a lower bound on the arrival time of a path through
    (v, t) that meets every landmark of ``table`` (and, from time ``static`` on, uses the exact
    distances ``dist``), or -1 when a landmark is out of reach from there (or the goal, once the
    clear constraints hold); ``f_row(vs, t)``: the same for several vertices at one time.
    ``dist_to(v)``: hop distances to vertex v."""
    marks = sorted(table.landmarks.items())
    times = [t for t, _ in marks]
    ldist = [dist_to(v) for _, v in marks]
    # suffix[k]: lower bound on the arrival time from landmarks k, k + 1, ...; a landmark on the
    # goal bounds nothing (the agent may have arrived earlier and rest there through it)
    suffix = [0] * len(marks)
    best = 0
    for k in range(len(marks) - 1, -1, -1):
        tl, v = marks[k]
        if v != goal:
            best = max(best, tl + h[v])
        suffix[k] = best
    last_mark = times[-1] if times else -1
    clear = static is not None
    if dist is None:
        dist = h

    def f_of(v, t):
        hv = dist[v] if clear and t >= static else h[v]
        if hv >= UNREACHABLE:
            return -1
        if t > last_mark:
            return t + hv
        k = bisect.bisect_left(times, t)
        tl, lv = marks[k]
        if tl == t:
            if v != lv:
                return -1
        elif ldist[k][v] > tl - t:
            return -1
        return max(t + hv, suffix[k])

    def f_row(vs, t):
        """``[f_of(v, t) for v in vs]``, the landmark looked up once."""
        hh = dist if clear and t >= static else h
        if t > last_mark:
            return [t + hh[v] if hh[v] < UNREACHABLE else -1 for v in vs]
        k = bisect.bisect_left(times, t)
        tl, lv = marks[k]
        lo = suffix[k]
        if tl == t:
            return [max(t + hh[v], lo) if v == lv and hh[v] < UNREACHABLE else -1 for v in vs]
        dk, slack = ldist[k], tl - t
        return [max(t + hh[v], lo) if dk[v] <= slack and hh[v] < UNREACHABLE else -1 for v in vs]

    return f_of, f_row


def trace(sid: int, n: int, parent_of) -> list[int]:
    """Vertices from the root state to state ``sid`` (state id = t * n + v; root's parent -1)."""
    out = []
    while sid != -1:
        out.append(sid % n)
        sid = parent_of(sid)
    out.reverse()
    return out


def reserved_astar(adj, h, start, goal, res, stats: SearchStats, deadline: float):
    """Prioritized planning's space-time A*: a shortest path whose moves conflict with none of
    the paths in ``res`` (a ``search.conflicts.ReservationTable``). After the last reserved step
    the others rest at their goals, the world is static, and states fold to (vertex, "after"),
    so the search is finite; the agent may stop at its goal once resting there meets no later
    move. TimeoutError past ``deadline``, tested every 1024 expansions."""
    stats.calls += 1
    if h[start] >= UNREACHABLE:
        return None
    after = res.horizon + 1
    n = len(adj)
    key0 = start
    parent = {key0: (-1, 0)}
    heap = [(h[start], 0, 0, start, 0)]
    counter = 1
    closed = set()
    static_cache: dict[tuple[int, int], bool] = {}
    while heap:
        _, _, _, u, t = heapq.heappop(heap)
        k = min(t, after) * n + u
        if k in closed:
            continue
        closed.add(k)
        stats.expansions += 1
        if stats.expansions % 1024 == 0 and time.perf_counter() > deadline:
            raise TimeoutError
        if u == goal and res.rest_conflicts(u, t) == 0:
            return trace(min(t, after) * n + u, n, lambda k: parent[k][0])
        nt = t + 1
        succ = [v for v in adj[u] + [u] if h[v] < UNREACHABLE and min(nt, after) * n + v not in closed]
        if not succ:
            continue
        if nt > after:
            ok = []
            for v in succ:
                if (u, v) not in static_cache:
                    static_cache[(u, v)] = res.move_conflicts(u, [v], nt)[0] == 0
                ok.append(static_cache[(u, v)])
        else:
            ok = [c == 0 for c in res.move_conflicts(u, succ, nt)]
        for v, good in zip(succ, ok):
            if not good:
                continue
            nk = min(nt, after) * n + v
            if nk in parent and parent[nk][1] <= nt:
                continue
            parent[nk] = (k, nt)
            heapq.heappush(heap, (nt + h[v], -nt, counter, v, nt))
            counter += 1
    return None
