"""Prioritized planning: agents plan one after another (index order), each with space-time A*
that treats the paths of all earlier agents as moving obstacles (``search.astar.reserved_astar``,
or its compiled twin, through ``search.kernels``). Cheap and incomplete: it returns
``failed`` when some agent finds no path under the earlier agents' reservations.

After the last reserved time step the earlier agents rest at their goals, the world is static,
and states collapse to (vertex, "after") so the search stays finite.
"""

from __future__ import annotations

import time

from search.astar import SearchStats
from search.kernels import choose_kernels, resolve_core
from search.result import FAILED, INFEASIBLE, SOLVED, TIMEOUT, PlanResult, Stats


def prioritized_planning(instance, time_limit: float = 60.0, order=None, core: str = "auto", **_) -> PlanResult:
    """``core``: the low level's implementation (``search.kernels``): ``compiled``, ``python`` (the
    reference, ``search.astar.reserved_astar``) or ``auto`` (compiled when built); the same paths."""
    instance.check()  # bad input raises InputError here, before the clock
    kernels = choose_kernels(instance, resolve_core(core))
    t0 = time.perf_counter()
    stats, ll = Stats(), SearchStats()
    m = instance.num_agents
    order = list(range(m)) if order is None else list(order)
    paths: list = [None] * m
    status = SOLVED
    if instance.unreachable_agents():
        status = INFEASIBLE
    else:
        try:
            for a in order:
                p = kernels.reserved(int(instance.starts[a]), int(instance.goals[a]), paths, a, ll, t0 + time_limit)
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
