"""Multi-valued decision diagrams (Sharon et al.): for one agent under its constraints, the
vertices it can occupy at each time on *some* path of a given (optimal) arrival time.

ICBS (Boyarski et al. 2015) classifies a conflict from them: the constraint it would add raises
the agent's optimal cost exactly when the MDD has the constrained vertex (or move) as its only
choice at that time (or the conflict happens after the agent's arrival, at its goal).
"""

from __future__ import annotations

from search.constraints import ConstraintTable, MotionConstraint, VertexConstraint
from search.roadmap import UNREACHABLE


def mdd_levels(adj, h, start: int, goal: int, table: ConstraintTable, cost: int, dist_to=None) -> list[set[int]]:
    """`[cost + 1]` sets: level t holds the vertices at time t of the paths that obey ``table``
    and arrive at ``goal`` (for good) at time ``cost``. Empty lists mean no such path."""
    marks = table.landmarks
    vertex, motion = table.vertex, table.motion
    if (
        not table.feasible
        or (start, 0) in vertex
        or (0 in marks and marks[0] != start)
        or not table.may_finish_at(cost)
    ):
        return []
    ldist = {t: dist_to(v) for t, v in marks.items()} if marks else {}
    clear = table.has_clear
    mtimes = sorted(marks)

    def ok(v, t):
        if t + h[v] > cost:
            return False
        if t in marks:
            return marks[t] == v
        for tl in mtimes:  # the next landmark must stay within reach
            if tl > t:
                return ldist[tl][v] <= tl - t
        return True

    fwd = [{start}]
    for t in range(1, cost + 1):
        nxt = set()
        for u in fwd[-1]:
            for v in adj[u] + [u]:
                if (
                    v not in nxt
                    and h[v] < UNREACHABLE
                    and (v, t) not in vertex
                    and (u, v, t) not in motion
                    and not (clear and table.blocked(u, v, t))
                    and ok(v, t)
                ):
                    nxt.add(v)
        if not nxt:
            return []
        fwd.append(nxt)
    if goal not in fwd[cost]:
        return []

    def allowed(u, v, t):
        return (u, v, t) not in motion and not (clear and table.blocked(u, v, t))

    levels: list[set[int]] = [set() for _ in range(cost + 1)]
    levels[cost] = {goal}
    for t in range(cost, 0, -1):
        below = levels[t]
        levels[t - 1] = {
            u
            for u in fwd[t - 1]
            if any(
                v in below and (u, v, t) not in motion and not (clear and table.blocked(u, v, t)) for v in adj[u] + [u]
            )
        }
    return levels


def singletons(levels: list[set[int]]) -> tuple[int, ...]:
    """Per level, its only vertex, or -1 when it has several: all that ``is_cardinal`` needs,
    in 8 bytes a level (searches cache these, not the levels)."""
    return tuple(next(iter(lv)) if len(lv) == 1 else -1 for lv in levels)


def is_cardinal(single: tuple[int, ...], constraint) -> bool:
    """Does adding negative ``constraint`` raise the agent's optimal cost (``len(single) - 1``)?
    ``single``: ``singletons`` of the agent's MDD."""
    cost = len(single) - 1
    t = constraint.t
    if t > cost:  # after arrival the agent sits at its goal: any constraint there delays arrival
        return True
    if isinstance(constraint, VertexConstraint):
        return single[t] == constraint.v
    assert isinstance(constraint, MotionConstraint)
    return single[t - 1] == constraint.u and single[t] == constraint.v


__all__ = ["is_cardinal", "mdd_levels", "singletons"]
