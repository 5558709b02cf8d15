"""CBS constraints and the per-agent lookup a low-level search needs.

A vertex constraint (agent, v, t) forbids being at v at time t; a motion constraint
(agent, u, v, t) forbids the move u -> v during step t (from time t - 1 to t; u == v is a wait).
"""

from __future__ import annotations

import dataclasses
from typing import Iterable


@dataclasses.dataclass(frozen=True)
class VertexConstraint:
    agent: int
    v: int
    t: int


@dataclasses.dataclass(frozen=True)
class MotionConstraint:
    agent: int
    u: int
    v: int
    t: int


Constraint = VertexConstraint | MotionConstraint


class ConstraintTable:
    """One agent's constraints: hashed sets for the hot loop, and the times the goal test needs."""

    __slots__ = ("vertex", "motion", "latest", "goal_vertex_latest", "goal_wait_latest")

    def __init__(self, constraints: Iterable[Constraint], goal: int):
        self.vertex: set[tuple[int, int]] = set()
        self.motion: set[tuple[int, int, int]] = set()
        self.latest = 0  # latest constrained time step
        self.goal_vertex_latest = -1  # latest t with a vertex constraint on the goal
        self.goal_wait_latest = -1  # latest t with a constraint on waiting at the goal
        for c in constraints:
            if isinstance(c, VertexConstraint):
                self.vertex.add((c.v, c.t))
                if c.v == goal:
                    self.goal_vertex_latest = max(self.goal_vertex_latest, c.t)
            else:
                self.motion.add((c.u, c.v, c.t))
                if c.u == goal and c.v == goal:
                    self.goal_wait_latest = max(self.goal_wait_latest, c.t)
            self.latest = max(self.latest, c.t)

    def may_finish_at(self, t: int) -> bool:
        """Arriving at the goal at time t and staying there violates no constraint: no vertex
        constraint on the goal at any time >= t and no wait constraint on it after t."""
        return t > self.goal_vertex_latest and t >= self.goal_wait_latest

    def __len__(self):
        return len(self.vertex) + len(self.motion)
