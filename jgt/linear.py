"""A learned linear ranking function over hand-made node features (in the manner of ECBS+ML,
Huang, Dilkina and Koenig, AAMAS 2021): the cheapest learned psi, and the baseline the Graph
Transformer has to beat.

phi(node) = w . f(node) + b, trained with the same hinge contrastive loss on the same data.
Features (``FEATURES``), each computed from what the search passes to psi (``search.Candidate``)
and, identically, from a dataset sample: depth; cost per agent; (cost - lower bound) per agent;
conflicting pairs per agent; conflicting agents per agent; the conflicts of the replanned agent;
the earliest conflicting step relative to the horizon (1 when none); endpoint conflicts per
agent; the makespan relative to the horizon.
"""

from __future__ import annotations

import flax.linen as nn
import jax.numpy as jnp
import numpy as np

from jgt.psi import LearnedPsi, as_candidates
from search.conflicts import NO_CONFLICT

FEATURES = (
    "depth",
    "cost",
    "cost_minus_lb",
    "conflicting_pairs",
    "conflicting_agents",
    "replanned_conflicts",
    "earliest_conflict",
    "endpoint_pairs",
    "makespan",
)


def node_features(
    depth: int, cost: float, lower_bound: float, lengths, agent: int, earliest: np.ndarray, endpoint: np.ndarray
) -> np.ndarray:
    """`[F]` float32. ``lengths``: each path's number of vertices; ``agent``: replanned (-1: root);
    ``earliest``/``endpoint``: `[M, M]` the node's conflict table."""
    m = len(lengths)
    horizon = max(lengths)
    iu = np.triu_indices(m, 1)
    e = earliest[iu]
    hit = e < NO_CONFLICT
    pairs = int(hit.sum())
    conflicting = earliest < NO_CONFLICT
    agents = int(conflicting.any(axis=1).sum())
    mine = int(conflicting[agent].sum()) if agent >= 0 else 0
    first = float(e[hit].min()) / horizon if pairs else 1.0
    ends = int((hit & endpoint[iu]).sum())
    return np.array(
        [
            depth,
            cost / m,
            (cost - lower_bound) / m,
            pairs / m,
            agents / m,
            mine,
            first,
            ends / m,
            (horizon - 1) / horizon,
        ],
        np.float32,
    )


def candidate_features(c) -> np.ndarray:
    return node_features(c.depth, c.cost, c.lower_bound, [len(p) for p in c.paths], c.agent, c.earliest, c.endpoint)


class LinearRanker(nn.Module):
    """phi = w . features + b for `[..., F]` features."""

    @nn.compact
    def __call__(self, features):
        return nn.Dense(1, name="w")(features)[..., 0]


def init_linear_params(rng):
    return LinearRanker().init(rng, jnp.zeros((1, len(FEATURES)), jnp.float32))


class LinearHeuristic(LearnedPsi):
    """psi from a trained ``LinearRanker``: NumPy only, no call into JAX on the hot path."""

    warm_steps = 0

    def __init__(self, params, psi: str = "depth-phi"):
        super().__init__(psi, "linear")
        w = params["params"]["w"]
        self.w = np.asarray(w["kernel"])[:, 0]
        self.b = float(np.asarray(w["bias"])[0])

    def warm_up(self, instance, max_steps=None):
        pass

    def reset(self, instance, rng=None):
        from search.conflicts import ConflictDetector

        self._detector = ConflictDetector.for_instance(instance, backend="numpy")

    def phi(self, candidates) -> np.ndarray:
        """`[len(candidates)]` phi of candidates or of bare solutions (see ``as_candidates``)."""
        if any(not hasattr(c, "depth") for c in candidates):
            candidates = as_candidates(candidates, self._detector)
        return np.array([candidate_features(c) @ self.w + self.b for c in candidates])


__all__ = ["FEATURES", "LinearHeuristic", "LinearRanker", "candidate_features", "node_features"]
