"""The low level of a meta-agent (MA-CBS): two or three agents planned together, optimally.

A* over joint states with operator decomposition: within a time step the members move one at a
time (member k's move is tested against the moves members 0..k-1 already made in that step), so
a state has at most one member's moves as successors instead of their product. A full state
holds every member's vertex, which members have *finished* (committed to rest at their goal for
good) and the time; an unfinished member pays 1 a step, a member at its goal may finish when its
constraints allow it to stay there from then on (``ConstraintTable.may_finish_at``), at no cost.
The cost of a joint plan is the sum of the members' arrival times, as in CBS.

Each member obeys its own constraints (vertex, motion, clear, landmarks, length), and no two
members' moves in a step conflict under the instance's conflict model (the scalar test of
``search.conflicts``). The heuristic, the sum over unfinished members of a lower bound on each
one's arrival (its hop distance, and the earliest time its constraints let it finish), is
consistent, so the first expansion of a full state is its best. Past the latest constraint time
of every member nothing depends on time, so full states are merged across times beyond it: the
state space is finite and a joint plan that does not exist is reported as None.

With conflict-avoidance tables (one per member: the other agents' paths), ties on cost are
broken by the fewest conflicts with agents outside the group, as the single-agent low level does.
"""

from __future__ import annotations

import bisect
import heapq
from collections.abc import Callable, Sequence

from search.conflicts import _scalar_motion_conflict
from search.constraints import ConstraintTable
from search.roadmap import UNREACHABLE


def time_horizon(tables: Sequence[ConstraintTable]) -> int:
    """From this time on nothing in the members' constraints depends on time."""
    return max(tb.latest for tb in tables) + 1


def stuck_at_start(starts: Sequence[int], tables: Sequence[ConstraintTable], hs) -> bool:
    """Some member can never leave its start: its table contradicts itself, its goal is out of
    reach, or its start is forbidden (or required elsewhere) at time 0."""
    for s, tb, h in zip(starts, tables, hs):
        if not tb.feasible or h[s] >= UNREACHABLE or (s, 0) in tb.vertex:
            return True
        if 0 in tb.landmarks and tb.landmarks[0] != s:
            return True
    return False


def earliest_arrival(tb: ConstraintTable) -> int:
    """The earliest arrival the goal test allows (``ConstraintTable.may_finish_at``)."""
    return max(tb.goal_vertex_latest + 1, tb.goal_wait_latest, tb.last_off_goal_landmark + 1, tb.finish_after + 1)


MAX_NODES = 2_000_000  # nodes a joint search may generate before it gives up (memory stays bounded)


class JointBudget(Exception):
    """The joint search generated ``MAX_NODES`` nodes without finishing: its answer is unknown."""


class JointStats:
    __slots__ = ("calls", "expansions")

    def __init__(self):
        self.calls = 0
        self.expansions = 0


def _allowed(tb: ConstraintTable, h, mk: list, dist_to, u: int, v: int, t: int) -> bool:
    """A member under table ``tb`` (hop distances ``h``, landmark times ``mk``) moving u -> v
    during step t (there at time t)."""
    if h[v] >= UNREACHABLE or (v, t) in tb.vertex or (u, v, t) in tb.motion:
        return False
    if tb.has_clear and tb.blocked(u, v, t):
        return False
    if mk:
        lm = tb.landmarks
        if t in lm:
            return lm[t] == v
        i = bisect.bisect_right(mk, t)
        if i < len(mk):
            tl = mk[i]
            return dist_to(lm[tl])[v] <= tl - t
    return True


def _clash(graph: bool, model: str, pos, rsums, a: int, ua: int, va: int, b: int, ub: int, vb: int) -> bool:
    """Member a's move ua -> va and member b's ub -> vb in one step conflict."""
    if graph:
        return va == vb or (ua == vb and ub == va and ua != va)
    return _scalar_motion_conflict(model, pos[ua], pos[va], pos[ub], pos[vb], rsums[(a, b)])


def _finish(heap, node, f, c, goals, tables, cats, counter: int, max_nodes: int) -> int:
    """A full node's children that finish one member at its goal, at no cost (pushed); returns
    the node counter. Raises ``JointBudget`` past ``max_nodes``."""
    cfg, _, done, t, _, g, conflicts, arr, _ = node
    m = len(cfg)
    for a in range(m):
        if not done >> a & 1 and cfg[a] == goals[a] and tables[a].may_finish_at(t):
            extra = cats[a].rest_conflicts(cfg[a], t) if cats is not None else 0
            na = arr[:a] + (t,) + arr[a + 1 :]
            fin = (cfg, cfg, done | 1 << a, t, 0, g, conflicts + extra, na, node)
            heapq.heappush(heap, (f, c + extra, -t * (m + 1), counter, fin))
            counter += 1
            if counter > max_nodes:
                raise JointBudget
    return counter


def _push_moves(heap, node, c, resting: bool, moves, counter: int, max_nodes: int) -> int:
    """The children of ``node`` that make member k's move: ``moves`` as (vertex, f, conflicts
    added); returns the node counter. Raises ``JointBudget`` past ``max_nodes``."""
    cfg, before, done, t, k, g, conflicts, arr, anc = node
    m = len(cfg)
    nt, ng = t + 1, g if resting else g + 1
    depth = -(t * (m + 1) + k + 1)
    for v, nf, extra in moves:
        ncfg = cfg[:k] + (v,) + cfg[k + 1 :]
        if k == m - 1:
            child = (ncfg, ncfg, done, nt, 0, ng, conflicts + extra, arr, anc)
        else:
            child = (ncfg, before, done, t, k + 1, ng, conflicts + extra, arr, anc)
        heapq.heappush(heap, (nf, c + extra, depth, counter, child))
        counter += 1
        if counter > max_nodes:
            raise JointBudget
    return counter


def joint_search(
    adj: list[list[int]],
    positions: Sequence,
    model: str,
    starts: Sequence[int],
    goals: Sequence[int],
    tables: Sequence[ConstraintTable],
    hs: Sequence[Sequence[int]],
    rsums: dict[tuple[int, int], float],
    dist_to: Callable[[int], Sequence[int]],
    cats: Sequence | None = None,
    stats: JointStats | None = None,
    check: Callable[[], None] | None = None,
    max_nodes: int = MAX_NODES,
) -> list[list[int]] | None:
    """Cost-optimal conflict-free paths for the members (``starts[k]`` to ``goals[k]`` under
    ``tables[k]``, hop distances ``hs[k]`` to the goal), each ending at its arrival, or None when
    none exist. ``rsums[(a, b)]`` (a < b): the two members' radius sum. ``cats``: per member an
    object with ``move_conflicts(u, vs, t)`` and ``rest_conflicts(v, t)`` over the agents outside
    the group (None: no tie-break). ``check()`` is called every few hundred expansions (a
    deadline may raise there). Raises ``JointBudget`` past ``max_nodes`` generated nodes."""
    m = len(starts)
    if stats is not None:
        stats.calls += 1
    if stuck_at_start(starts, tables, hs):
        return None
    pos = [tuple(p) for p in positions]
    horizon = time_horizon(tables)
    earliest = [earliest_arrival(tb) for tb in tables]
    marks = [sorted(tb.landmarks) for tb in tables]
    graph = model == "graph"

    def arrival_bound(k: int, v: int, t: int) -> int:
        b = t + hs[k][v]
        return b if b > earliest[k] else earliest[k]

    # a node: (cfg, cfg at time t, done mask, t, k, g, conflicts, arrivals, the last full node);
    # members < k have made their move of step t + 1 (cfg holds their new vertex)
    root: tuple = (tuple(starts), tuple(starts), 0, 0, 0, 0, 0, (0,) * m, None)
    f0 = sum(arrival_bound(k, starts[k], 0) for k in range(m))
    heap: list[tuple] = [(f0, 0, 0, 0, root)]
    counter, expansions, full = 1, 0, (1 << m) - 1
    closed: set = set()
    while heap:
        f, c, _, _, node = heapq.heappop(heap)
        cfg, before, done, t, k, g, conflicts, arr, anc = node
        if k == 0:
            key = (cfg, done, t if t < horizon else horizon)
            if key in closed:
                continue
            closed.add(key)
            if done == full:
                if stats is not None:
                    stats.expansions += expansions
                return _paths(node, m)
            anc = node
            expansions += 1
            if check is not None and expansions % 256 == 0:
                check()
            counter = _finish(heap, node, f, c, goals, tables, cats, counter, max_nodes)
        # member k's move of step t + 1 (a finished member rests at its goal)
        nt = t + 1
        u = cfg[k]
        resting = bool(done >> k & 1)
        moves = []
        for v in (u,) if resting else adj[u] + [u]:
            if not resting and not _allowed(tables[k], hs[k], marks[k], dist_to, u, v, nt):
                continue
            if any(_clash(graph, model, pos, rsums, b, before[b], cfg[b], k, u, v) for b in range(k)):
                continue
            nf = f if resting else f - arrival_bound(k, u, t) + arrival_bound(k, v, nt)
            extra = cats[k].move_conflicts(u, [v], nt)[0] if cats is not None and not resting else 0
            moves.append((v, nf, extra))
        counter = _push_moves(
            heap, (cfg, before, done, t, k, g, conflicts, arr, anc), c, resting, moves, counter, max_nodes
        )
    if stats is not None:
        stats.expansions += expansions
    return None


def _paths(node, m: int) -> list[list[int]]:
    """Each member's path from time 0 to its arrival, read back along the full nodes."""
    at: dict[int, tuple] = {}
    arr = node[7]
    while node is not None:
        at.setdefault(node[3], node[0])
        node = node[8]
    return [[at[t][a] for t in range(arr[a] + 1)] for a in range(m)]


__all__ = [
    "MAX_NODES",
    "JointBudget",
    "JointStats",
    "earliest_arrival",
    "joint_search",
    "stuck_at_start",
    "time_horizon",
]
