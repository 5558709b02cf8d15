"""CBS constraints and the per-agent lookup a low-level search needs.

A vertex constraint (agent, v, t) forbids being at v at time t; a motion constraint
(agent, u, v, t) forbids the move u -> v during step t (from time t - 1 to t; u == v is a wait).
With ``positive=True`` they *require* it instead (disjoint splitting): a positive vertex
constraint is a landmark (the agent is at v at time t), a positive motion constraint two
landmarks (u at t - 1, v at t).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Hashable, Iterable
from typing import Any

import numpy as np


@dataclasses.dataclass(frozen=True)
class VertexConstraint:
    agent: int
    v: int
    t: int
    positive: bool = False


@dataclasses.dataclass(frozen=True)
class MotionConstraint:
    agent: int
    u: int
    v: int
    t: int
    positive: bool = False


@dataclasses.dataclass(frozen=True, eq=False)
class ImpliedConstraints:
    """Many negative constraints on one agent at once: those a positive constraint on another
    agent implies (disjoint splitting). ``vertex``: (v, t) pairs; ``motion``: (u, v, t) triples;
    ``t``: the latest of their times."""

    agent: int
    vertex: tuple[tuple[int, int], ...]
    motion: tuple[tuple[int, int, int], ...]
    t: int
    positive: bool = False

    # Derived once per object (a split's implied constraints are shared by every node below it
    # and, through the splitter's cache, by every node that splits on the same conflict): the
    # tables built from them then merge whole sets instead of looping over their members.
    @functools.cached_property
    def vertex_set(self) -> frozenset[tuple[int, int]]:
        return frozenset(self.vertex)

    @functools.cached_property
    def motion_set(self) -> frozenset[tuple[int, int, int]]:
        return frozenset(self.motion)

    @functools.cached_property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``vertex`` as `[k, 2]` and ``motion`` as `[k, 3]` int64 (what the compiled core reads)."""
        chain = itertools.chain.from_iterable
        return (
            np.fromiter(chain(self.vertex), np.int64, 2 * len(self.vertex)).reshape(-1, 2),
            np.fromiter(chain(self.motion), np.int64, 3 * len(self.motion)).reshape(-1, 3),
        )

    @functools.cached_property
    def waits(self) -> tuple[tuple[int, int], ...]:
        """(v, t) of each forbidden wait (the motions with u == v): what safe intervals need."""
        return tuple((v, t) for u, v, t in self.motion if u == v)

    @functools.cached_property
    def by_time(self) -> dict[int, tuple[frozenset[int], frozenset[tuple[int, int]]]]:
        """t -> (vertices forbidden at t, moves (u, v) forbidden during step t)."""
        return _by_time(self.vertex, self.motion)

    @functools.cached_property
    def latest_at(self) -> tuple[dict[int, int], dict[int, int]]:
        """(vertex -> latest t of a vertex constraint on it, vertex -> latest t of a wait on it)."""
        vt: dict[int, int] = {}
        wt: dict[int, int] = {}
        for v, t in self.vertex:
            vt[v] = max(vt.get(v, -1), t)
        for u, v, t in self.motion:
            if u == v:
                wt[v] = max(wt.get(v, -1), t)
        return vt, wt

    @functools.cached_property
    def content(self) -> _Key:
        """What the set forbids, without its agent (``content_key``)."""
        return _Key((3, self.vertex, self.motion))


def _by_time(vertex, motion) -> dict[int, tuple[frozenset, frozenset]]:
    vs: dict[int, set] = {}
    ms: dict[int, set] = {}
    for v, t in vertex:
        vs.setdefault(t, set()).add(v)
    for u, v, t in motion:
        ms.setdefault(t, set()).add((u, v))
    return {t: (frozenset(vs.get(t, ())), frozenset(ms.get(t, ()))) for t in vs.keys() | ms.keys()}


@dataclasses.dataclass(frozen=True)
class LengthConstraint:
    """Target reasoning: the agent arrives at its goal (for good) after time ``t``."""

    agent: int
    t: int
    positive: bool = False


@dataclasses.dataclass(frozen=True, eq=False)
class ClearFrom:
    """Target reasoning: the agent may not be at any of ``vertices`` at a time >= ``vertex_from``
    nor make any of ``moves`` (u, v) during a step >= ``move_from``: what conflicts with another
    agent resting at its goal from then on. ``t``: the earlier of the two times."""

    agent: int
    vertices: tuple[int, ...]
    moves: tuple[tuple[int, int], ...]
    vertex_from: int
    move_from: int
    positive: bool = False

    @property
    def t(self) -> int:
        return min(self.vertex_from, self.move_from)

    @functools.cached_property
    def content(self) -> _Key:
        return _Key((4, self.vertices, self.moves, self.vertex_from, self.move_from))


Constraint = VertexConstraint | MotionConstraint | ImpliedConstraints | LengthConstraint | ClearFrom


class _Key:
    """A hashable value whose hash is computed once (a large constraint's content)."""

    __slots__ = ("value", "_hash")

    def __init__(self, value: tuple):
        self.value = value
        self._hash = hash(value)

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other) -> bool:
        return self is other or (isinstance(other, _Key) and self._hash == other._hash and self.value == other.value)


def content_key(c: Constraint) -> Hashable:
    """What ``c`` requires or forbids, without its agent: equal for constraints that say the same
    (as the copy of a constraint made for another agent index does), so a set of them keys
    what a low-level search returns under them."""
    d = c.__dict__
    k = d.get("_content")  # computed once per constraint: every low-level call keys its table
    if k is None:
        if isinstance(c, VertexConstraint):
            k = (0, c.v, c.t, c.positive)
        elif isinstance(c, MotionConstraint):
            k = (1, c.u, c.v, c.t, c.positive)
        elif isinstance(c, LengthConstraint):
            k = (2, c.t)
        else:
            k = c.content
        d["_content"] = k  # not a field: equality and hashing ignore it
    return k


class ConstraintTable:
    """One agent's constraints: hashed sets for the hot loop, landmarks (time -> required vertex),
    and the times the goal test needs. ``feasible`` is False when two landmarks contradict."""

    __slots__ = (
        "goal",
        "_vertex",
        "_motion",
        "landmarks",
        "feasible",
        "latest",
        "goal_vertex_latest",
        "goal_wait_latest",
        "last_off_goal_landmark",
        "finish_after",
        "clear_vertex",
        "clear_move",
        "static_from",
        "_waits",
        "_implied",
        "_single_vertex",
        "_single_motion",
        "_by_time",
        "_reduced",
        "_reduced_np",
        "_compiled",
        "source",
    )

    def __init__(self, constraints: Iterable[Constraint], goal: int):
        self.goal = goal
        self.source: tuple[Constraint, ...] = tuple(constraints)  # what the table was built from
        # the forbidden places, moves and waits as sets, built on first use (``vertex``,
        # ``motion``, ``waits``): the compiled core reads the constraints themselves
        self._vertex: set[tuple[int, int]] | None = None
        self._motion: set[tuple[int, int, int]] | None = None
        self._waits: list[tuple[int, int]] | None = None
        self.landmarks: dict[int, int] = {}
        self.feasible = True
        self.latest = 0  # latest constrained time step
        self.goal_vertex_latest = -1  # latest t with a vertex constraint on the goal
        self.goal_wait_latest = -1  # latest t with a constraint on waiting at the goal
        self.last_off_goal_landmark = -1  # latest t at which a landmark is not the goal
        self._by_time: dict[int, tuple[frozenset, frozenset]] | None = None
        self.finish_after = -1  # the arrival must come after this time (length constraints)
        self.clear_vertex: dict[int, int] = {}  # v -> the time from which v is forbidden for good
        self.clear_move: dict[tuple[int, int], int] = {}  # (u, v) -> the step from which it is forbidden
        self.static_from = 0  # from this time on nothing changes but the goal test
        self._reduced: list[int] | None = None
        self._reduced_np: Any = None  # the compiled core's copy of it (search.native)
        self._compiled: Any = None  # the compiled core's form of this table (search.native)
        self._implied: list[ImpliedConstraints] = []
        self._single_vertex: list[tuple[int, int]] = []
        self._single_motion: list[tuple[int, int, int]] = []
        for c in self.source:
            if isinstance(c, LengthConstraint):
                self.finish_after = max(self.finish_after, c.t)
                continue
            if isinstance(c, ClearFrom):
                for v in c.vertices:
                    self.clear_vertex[v] = min(self.clear_vertex.get(v, c.vertex_from), c.vertex_from)
                for m in c.moves:
                    self.clear_move[m] = min(self.clear_move.get(m, c.move_from), c.move_from)
                self.static_from = max(self.static_from, c.vertex_from, c.move_from)
                continue
            if isinstance(c, ImpliedConstraints):
                self._implied.append(c)
                vt, wt = c.latest_at
                self.goal_vertex_latest = max(self.goal_vertex_latest, vt.get(goal, -1))
                self.goal_wait_latest = max(self.goal_wait_latest, wt.get(goal, -1))
            elif c.positive:
                marks = [(c.t, c.v)] if isinstance(c, VertexConstraint) else [(c.t - 1, c.u), (c.t, c.v)]
                for t, v in marks:
                    if self.landmarks.setdefault(t, v) != v:
                        self.feasible = False
                    if v != goal:
                        self.last_off_goal_landmark = max(self.last_off_goal_landmark, t)
            elif isinstance(c, VertexConstraint):
                self._single_vertex.append((c.v, c.t))
                if c.v == goal:
                    self.goal_vertex_latest = max(self.goal_vertex_latest, c.t)
            else:
                self._single_motion.append((c.u, c.v, c.t))
                if c.u == c.v and c.v == goal:
                    self.goal_wait_latest = max(self.goal_wait_latest, c.t)
            self.latest = max(self.latest, c.t)
        for t, v in self.landmarks.items():  # a landmark that is also forbidden
            if self.clear_vertex.get(v, t + 1) <= t or self._forbids_vertex(v, t):
                self.feasible = False
                break
        if goal in self.clear_vertex:  # the agent could never rest at its goal
            self.feasible = False
        # past ``latest`` a path is read off a distance table: the goal test and the clear
        # constraints must be settled by then
        self.latest = max(self.latest, self.finish_after + 1, self.static_from)

    def _forbids_vertex(self, v: int, t: int) -> bool:
        if self._vertex is not None:
            return (v, t) in self._vertex
        return (v, t) in self._single_vertex or any((v, t) in c.vertex_set for c in self._implied)

    @property
    def vertex(self) -> set[tuple[int, int]]:
        """Every forbidden (v, t)."""
        if self._vertex is None:
            out = set(self._single_vertex)
            for c in self._implied:
                out |= c.vertex_set
            self._vertex = out
        return self._vertex

    @property
    def motion(self) -> set[tuple[int, int, int]]:
        """Every forbidden move (u, v, t) (waits are moves v -> v)."""
        if self._motion is None:
            out = set(self._single_motion)
            for c in self._implied:
                out |= c.motion_set
            self._motion = out
        return self._motion

    @property
    def waits(self) -> list[tuple[int, int]]:
        """(v, t) of each forbidden wait."""
        if self._waits is None:
            out = [(v, t) for u, v, t in self._single_motion if u == v]
            for c in self._implied:
                out += c.waits
            self._waits = out
        return self._waits

    def blocked(self, u: int, v: int, t: int) -> bool:
        """The time-unbounded part (clear constraints): is being at v at t, arriving by u -> v
        during step t, forbidden?"""
        cv = self.clear_vertex.get(v)
        if cv is not None and t >= cv:
            return True
        cm = self.clear_move.get((u, v))
        return cm is not None and t >= cm

    def admits(self, path: list[int]) -> bool:
        """Does ``path`` (ending at this table's goal, where the agent then stays) satisfy every
        constraint? Sound, not complete: a case it does not model (a forbidden wait at the goal
        from some time on) answers False."""
        if not self.feasible or not path or path[-1] != self.goal:
            return False
        T = len(path) - 1
        if not self.may_finish_at(T) or (self.goal, self.goal) in self.clear_move:
            return False
        vertex, motion, cv = self.vertex, self.motion, self.clear_vertex
        u = -1
        for t, v in enumerate(path):
            if (v, t) in vertex or cv.get(v, t + 1) <= t:
                return False
            if t and ((u, v, t) in motion or self.blocked(u, v, t)):
                return False
            u = v
        return all((path[t] if t <= T else self.goal) == v for t, v in self.landmarks.items())

    @property
    def has_clear(self) -> bool:
        return bool(self.clear_vertex or self.clear_move)

    def reduced_distances(self, adj, goal: int) -> list[int]:
        """Hop distances to the goal with the clear constraints' vertices and moves removed (the
        exact cost-to-go once they all hold); ``UNREACHABLE`` where cut off."""
        if self._reduced is None:
            from search.roadmap import UNREACHABLE

            n = len(adj)
            d = [UNREACHABLE] * n
            d[goal] = 0
            frontier = [goal]
            cv, cm = self.clear_vertex, self.clear_move
            while frontier:
                nxt = []
                for v in frontier:
                    for u in adj[v]:  # edges are symmetric: u -> v is a move into v
                        if d[u] == UNREACHABLE and u not in cv and (u, v) not in cm:
                            d[u] = d[v] + 1
                            nxt.append(u)
                frontier = nxt
            self._reduced = d
        return self._reduced

    def by_time(self) -> dict[int, tuple[frozenset, frozenset]]:
        """t -> (vertices forbidden at t, moves (u, v) forbidden during step t); only the times
        that have a constraint (the low level's inner loop skips the tests everywhere else)."""
        if self._by_time is None:
            parts = [c.by_time for c in self._implied]
            if self._single_vertex or self._single_motion:
                parts.append(_by_time(self._single_vertex, self._single_motion))
            if len(parts) == 1:
                self._by_time = parts[0]
            else:
                vs: dict[int, set] = {}
                ms: dict[int, set] = {}
                for part in parts:
                    for t, (pv, pm) in part.items():
                        if pv:
                            vs.setdefault(t, set()).update(pv)
                        if pm:
                            ms.setdefault(t, set()).update(pm)
                self._by_time = {t: (frozenset(vs.get(t, ())), frozenset(ms.get(t, ()))) for t in vs.keys() | ms.keys()}
        return self._by_time

    def may_finish_at(self, t: int) -> bool:
        """Arriving at the goal at time t and staying there violates no constraint: no vertex
        constraint on the goal at any time >= t, no wait constraint on it after t, and no landmark
        elsewhere at or after t."""
        return (
            t > self.goal_vertex_latest
            and t >= self.goal_wait_latest
            and t > self.last_off_goal_landmark
            and t > self.finish_after
        )

    def content(self) -> frozenset:
        """The constraints' content without their agent (``content_key``): equal for tables that
        forbid and require the same, whichever agent index they were built for."""
        return frozenset(map(content_key, self.source))

    def __len__(self):
        return len(self.vertex) + len(self.motion) + len(self.landmarks) + len(self.clear_vertex) + len(self.clear_move)
