"""Large-neighbourhood refinement of an incumbent (Li et al., IJCAI 2021; as lacam3 refines).

Each round takes a few agents (the neighbourhood), forgets their paths and replans them one by
one in a random order, each with space-time A* against every other agent's path, kept or new
(the low level's ``reserved``, compiled or the reference ``search.astar.reserved_astar``: no move
conflicts under the instance's model, and an agent can rest at its goal only once no later move
of another reaches it). The new paths replace the old
ones when their flowtime is not larger; a round that fails to replan an agent changes nothing.

Neighbourhoods alternate between two kinds: an agent that is late (its path is longer than its
distance, picked with probability by its delay) with the agents whose paths come near its own
at the same time, and agents drawn at random. Both draw from the refiner's seeded generator.
"""

from __future__ import annotations

import numpy as np

from search.astar import SearchStats
from search.conflicts import EPS, vertex_reach

NEIGHBOURHOOD = 8


class Refiner:
    def __init__(self, instance, tables, kernels, seed: int, size: int = NEIGHBOURHOOD):
        """``kernels``: the low level (``search.kernels.choose_kernels``)."""
        self.instance = instance
        self.t = tables
        self.kernels = kernels
        self.rng = np.random.default_rng([seed, 7])
        self.size = max(1, min(size, instance.num_agents))
        self.max_edge = vertex_reach(instance.roadmap)
        self.radii = np.asarray(instance.radii, dtype=np.float64)
        self.rounds = 0
        self.accepted = 0
        self.stats = SearchStats()
        self.near = 2.0 * float(self.max_edge.max(initial=0.0)) + 2.0 * float(self.radii.max()) + EPS

    def _late_and_near(self, paths) -> list[int]:
        t = self.t
        delay = np.array([len(p) - 1 - t.dist[a][p[0]] for a, p in enumerate(paths)], dtype=np.float64)
        if delay.sum() <= 0:
            return self._random(len(paths))
        a0 = int(self.rng.choice(len(paths), p=delay / delay.sum()))
        pos = self.instance.roadmap.positions
        horizon = max(len(p) for p in paths)
        mine = pos[[paths[a0][min(s, len(paths[a0]) - 1)] for s in range(horizon)]]
        close = []
        for b, p in enumerate(paths):
            if b == a0:
                continue
            theirs = pos[[p[min(s, len(p) - 1)] for s in range(horizon)]]
            if np.any(np.linalg.norm(mine - theirs, axis=1) < self.near):
                close.append(b)
        chosen = [a0]
        if close:
            k = min(len(close), self.size - 1)
            chosen += [int(x) for x in self.rng.choice(close, size=k, replace=False)]
        if len(chosen) < self.size:
            rest = [b for b in range(len(paths)) if b not in chosen]
            k = min(len(rest), self.size - len(chosen))
            chosen += [int(x) for x in self.rng.choice(rest, size=k, replace=False)]
        return chosen

    def _random(self, m: int) -> list[int]:
        return [int(x) for x in self.rng.choice(m, size=self.size, replace=False)]

    def step(self, paths, deadline: float):
        """One round: the improved (or equal) paths, or None when the round failed."""
        self.rounds += 1
        m = len(paths)
        group = self._late_and_near(paths) if self.rounds % 2 else self._random(m)
        self.rng.shuffle(group)
        old = sum(len(paths[a]) - 1 for a in group)
        trial = list(paths)
        for a in group:
            trial[a] = None
        for a in group:
            try:
                p = self.kernels.reserved(self.t.starts[a], self.t.goals[a], trial, a, self.stats, deadline)
            except TimeoutError:
                return None
            if p is None:
                return None
            trial[a] = p
        new = sum(len(trial[a]) - 1 for a in group)
        if new > old:
            return None
        self.accepted += 1
        return trial
