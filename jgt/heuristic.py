"""The learned focal heuristic: psi = (-depth, phi) ("Graph phi") or phi alone.

Graph tokens are computed once per instance (``reset``) and cached; every call scores all newly
generated nodes of an expansion in one jitted call. Solutions are padded to buckets (agents to a
multiple of 4, time steps to a multiple of 16, the batch to a power of two), so a search compiles
a few times at most: the agent count is fixed within a search and path lengths grow slowly.
"""

from __future__ import annotations

import collections

import jax
import numpy as np

from jgt.model import GraphTransformer, make_graph, make_solutions
from search.conflicts import bucket as _bucket, round_up

TRACE_COUNTS: collections.Counter = collections.Counter()


class LearnedHeuristic:
    def __init__(self, model: GraphTransformer, params, psi: str = "depth-phi"):
        if psi not in ("depth-phi", "phi"):
            raise ValueError(f"psi must be 'depth-phi' or 'phi', got {psi!r}")
        self.model = model
        self.params = params
        self.psi = psi
        self.name = "gt" if psi == "depth-phi" else "gt-phi"

        def tok(p, g):
            TRACE_COUNTS["tokenize", g.positions.shape, g.senders.shape] += 1
            return model.apply(p, g, method=GraphTransformer.tokenize)

        def score(p, t, s, pos):
            TRACE_COUNTS["score", s.paths.shape] += 1
            return model.apply(p, t, s, pos, method=GraphTransformer.score)

        self._tokenize = jax.jit(tok)
        self._score = jax.jit(score)
        self.tokens = None

    @classmethod
    def from_checkpoint(cls, directory: str, psi: str = "depth-phi") -> "LearnedHeuristic":
        from jgt.train import load_model
        model, params, _ = load_model(directory)
        return cls(model, params, psi)

    def reset(self, instance, rng=None) -> None:
        self.set_roadmap(instance.roadmap.positions, instance.roadmap.edges, instance.radii)

    def set_roadmap(self, positions, edges, radii) -> None:
        """Tokenise a roadmap (vertex positions, directed edges `[E, 2]`) for agents of ``radii``."""
        g = make_graph(positions, edges, _bucket(len(positions), 256), _bucket(max(len(edges), 1), 1024))
        self.tokens = self._tokenize(self.params, g)
        self.positions = g.positions
        self.radii = np.asarray(radii, np.float32)

    def _padded(self, solutions):
        # Attention costs the square of the token count, so pad tightly: agents to a multiple of 4
        # (fixed within one search), time to a multiple of 16, the batch to a power of two.
        m = round_up(max(len(s) for s in solutions), 4)
        t = round_up(max(len(p) for s in solutions for p in s), 16)
        return make_solutions(solutions, m, t, _bucket(len(solutions), 2), self.radii)

    def phi(self, solutions) -> np.ndarray:
        """`[len(solutions)]` phi of full solutions (each a list of per-agent vertex lists)."""
        s = self._padded(solutions)
        return np.asarray(self._score(self.params, self.tokens, s, self.positions))[: len(solutions)]

    def prepare(self, instance, max_steps: int = 96) -> None:
        """``reset`` for ``instance`` and ``warm`` its agent count: what a caller does before a
        timed search (the search's own ``reset`` then re-tokenises the roadmap on the clock)."""
        self.reset(instance)
        self.warm(instance.num_agents, max_steps)

    def warm(self, num_agents: int, max_steps: int) -> None:
        """Compile the score call for ``num_agents`` and every time bucket up to ``max_steps``
        (after ``reset``), so that a timed search does not pay for compilation."""
        for t in range(16, round_up(max_steps, 16) + 1, 16):
            self.phi([[[0] * t] * num_agents] * 2)

    def flops(self, solutions) -> float:
        """Floating-point operations XLA counts for the call that ``phi(solutions)`` makes."""
        s = self._padded(solutions)
        cost = self._score.lower(self.params, self.tokens, s, self.positions).compile().cost_analysis()
        cost = cost[0] if isinstance(cost, (list, tuple)) else cost
        return float(cost.get("flops", float("nan")))

    def score(self, candidates):
        phi = self.phi([c.paths for c in candidates])
        if self.psi == "phi":
            return [(float(v),) for v in phi]
        return [(-c.depth, float(v)) for c, v in zip(candidates, phi)]
