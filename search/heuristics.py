"""Focal heuristics psi: which node of FOCAL to expand next.

A focal heuristic scores a *batch* of newly generated constraint-tree nodes at once (so that a
neural network can score both children of an expansion in one call) and returns one sortable key
per node; FOCAL expands the smallest key first (ties: lower cost, then earlier generation).
"""

from __future__ import annotations

import dataclasses
from typing import Protocol, Sequence

import numpy as np


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A new constraint-tree node as a heuristic sees it. ``paths``: the node's full solution
    (one vertex list per agent); ``num_conflicts``: conflicting agent pairs."""

    node_id: int
    depth: int
    cost: int
    num_conflicts: int
    paths: Sequence[Sequence[int]]


class FocalHeuristic(Protocol):
    name: str

    def reset(self, instance, rng: np.random.Generator) -> None:
        """Called once per search, before the root is scored (a model caches graph tokens here)."""

    def score(self, candidates: Sequence[Candidate]) -> list[tuple]:
        ...


class ConflictCount:
    """psi = number of conflicting agent pairs."""

    name = "conflicts"

    def reset(self, instance, rng):
        pass

    def score(self, candidates):
        return [(c.num_conflicts,) for c in candidates]


class DepthConflicts:
    """psi = (-depth, conflicting pairs): deepest first, then fewest conflicts."""

    name = "depth-conflicts"

    def reset(self, instance, rng):
        pass

    def score(self, candidates):
        return [(-c.depth, c.num_conflicts) for c in candidates]


class DepthRandom:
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
