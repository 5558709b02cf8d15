"""Focal heuristics psi: which node of FOCAL to expand next.

A focal heuristic scores a *batch* of newly generated constraint-tree nodes at once (so that a
neural network can score both children of an expansion in one call) and returns one sortable key
per node; FOCAL expands the smallest key first (ties: lower cost, then earlier generation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Protocol

import numpy as np


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A new constraint-tree node as a heuristic sees it: what the search already knows, so that
    no heuristic recomputes it on the hot path.

    ``paths``: the node's full solution (one vertex sequence per agent; unchanged paths are the
    parent's very objects, so ``id(paths[k])`` identifies a path across the tree);
    ``num_conflicts``: conflicting agent pairs; ``lower_bound``: the node's lower bound;
    ``agent``: the replanned agent (-1 at the root); ``parent_id``: -1 at the root;
    ``earliest``: `[M, M]` int32 first conflicting step of each pair (``search.conflicts.NO_CONFLICT``
    when none); ``endpoint``: `[M, M]` bool, that conflict is an endpoint (vertex) conflict."""

    node_id: int
    depth: int
    cost: int
    num_conflicts: int
    paths: Sequence[Sequence[int]]
    lower_bound: float = 0.0
    agent: int = -1
    parent_id: int = -1
    earliest: np.ndarray | None = None
    endpoint: np.ndarray | None = None


class FocalHeuristic(Protocol):
    name: str

    def warm_up(self, instance) -> None:
        """Called by the planner before its clock starts: one-time work such as compiling for
        this instance's shapes (nothing instance-specific may be cached for the search here)."""

    def reset(self, instance, rng: np.random.Generator) -> None:
        """Called once per search, on the clock, before the root is scored (a model tokenises
        the roadmap here)."""

    def score(self, candidates: Sequence[Candidate]) -> list[tuple]: ...


class _HandMade:
    def warm_up(self, instance):
        pass

    def reset(self, instance, rng):
        pass


class ConflictCount(_HandMade):
    """psi = number of conflicting agent pairs."""

    name = "conflicts"

    def score(self, candidates):
        return [(c.num_conflicts,) for c in candidates]


class DepthConflicts(_HandMade):
    """psi = (-depth, conflicting pairs): deepest first, then fewest conflicts."""

    name = "depth-conflicts"

    def score(self, candidates):
        return [(-c.depth, c.num_conflicts) for c in candidates]


class DepthRandom(_HandMade):
    """psi = (-depth, random): deepest first, ties at random (seeded)."""

    name = "depth-random"

    def reset(self, instance, rng):
        self.rng = rng

    def score(self, candidates):
        return [(-c.depth, float(self.rng.random())) for c in candidates]


HEURISTICS = {h.name: h for h in (ConflictCount, DepthConflicts, DepthRandom)}


def make_heuristic(name: str) -> FocalHeuristic:
    from search.errors import InputError

    if name not in HEURISTICS:
        raise InputError("heuristic", f"unknown {name!r}; choose from {sorted(HEURISTICS)}")
    return HEURISTICS[name]()
