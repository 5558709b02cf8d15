"""Prioritized planning: agents plan one after another (index order), each with space-time A*
that treats the paths of all earlier agents as moving obstacles (every candidate move is tested
against all of them at once with ``ReservationTable``). Cheap and incomplete: it returns
``failed`` when some agent finds no path under the earlier agents' reservations.

After the last reserved time step the earlier agents rest at their goals, the world is static,
and states collapse to (vertex, "after") so the search stays finite.
"""

from __future__ import annotations

import heapq
import time

import numpy as np

from search.astar import SearchStats, trace
from search.conflicts import ReservationTable, vertex_reach
from search.result import FAILED, INFEASIBLE, SOLVED, TIMEOUT, PlanResult, Stats
from search.roadmap import UNREACHABLE


def reserved_astar(adj, h, start, goal, res: ReservationTable, stats: SearchStats, deadline: float):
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


def prioritized_planning(instance, time_limit: float = 60.0, order=None, **_) -> PlanResult:
    instance.check()  # bad input raises InputError here, before the clock
    t0 = time.perf_counter()
    stats, ll = Stats(), SearchStats()
    m = instance.num_agents
    rm = instance.roadmap
    max_edge = vertex_reach(rm)
    lists = (rm.positions.tolist(), max_edge.tolist())
    radii = np.asarray(instance.radii, dtype=np.float64)
    order = list(range(m)) if order is None else list(order)
    paths: list = [None] * m
    status = SOLVED
    if instance.unreachable_agents():
        status = INFEASIBLE
    else:
        try:
            for a in order:
                res = ReservationTable(rm.positions, radii, instance.conflict_model, paths, a, max_edge, lists)
                h = rm.hop_distances_to(int(instance.goals[a])).tolist()
                p = reserved_astar(
                    rm.adjacency, h, int(instance.starts[a]), int(instance.goals[a]), res, ll, t0 + time_limit
                )
                if p is None:
                    status = FAILED
                    break
                paths[a] = p
        except TimeoutError:
            status = TIMEOUT
    stats.time_s = stats.time_low_level_s = time.perf_counter() - t0
    stats.low_level_calls, stats.low_level_expansions = ll.calls, ll.expansions
    if status != SOLVED:
        return PlanResult(status, "pp", None, stats)
    flow = [len(p) - 1 for p in paths]
    return PlanResult(SOLVED, "pp", paths, stats, None, sum(flow), max(flow))
