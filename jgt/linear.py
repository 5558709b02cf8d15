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
from search.kernels import compiled_available, table_counts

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


_TRIU: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _triu(m: int) -> tuple[np.ndarray, np.ndarray]:
    iu = _TRIU.get(m)
    if iu is None:
        iu = _TRIU[m] = np.triu_indices(m, 1)
    return iu


def batch_node_features(depth, cost, lower_bound, lengths, agent, earliest, endpoint) -> np.ndarray:
    """`[B, F]` float32 features of B nodes of one instance. ``depth``, ``cost``,
    ``lower_bound``, ``agent``: `[B]` (agent: replanned, -1 at the root); ``lengths``: `[B, M]`
    each path's number of vertices; ``earliest``/``endpoint``: `[B, M, M]` the conflict tables.
    Arithmetic in float64, then rounded once to float32."""
    earliest = np.asarray(earliest)
    b, m = earliest.shape[0], earliest.shape[1]
    lengths = np.asarray(lengths, np.float64).reshape(b, m)
    horizon = lengths.max(axis=1)
    i, j = _triu(m)
    e = earliest[:, i, j]
    hit = e < NO_CONFLICT
    pairs = hit.sum(axis=1)
    conflicting = earliest < NO_CONFLICT
    agents = conflicting.any(axis=2).sum(axis=1)
    agent = np.asarray(agent, np.int64).reshape(b)
    mine = np.where(agent >= 0, conflicting[np.arange(b), np.maximum(agent, 0)].sum(axis=1), 0)
    lowest = np.where(hit, e, NO_CONFLICT).min(axis=1, initial=NO_CONFLICT).astype(np.float64)
    first = np.where(pairs > 0, lowest / horizon, 1.0)
    ends = (hit & np.asarray(endpoint)[:, i, j]).sum(axis=1)
    cost = np.asarray(cost, np.float64).reshape(b)
    out = np.stack(
        [
            np.asarray(depth, np.float64).reshape(b),
            cost / m,
            (cost - np.asarray(lower_bound, np.float64).reshape(b)) / m,
            pairs / m,
            agents / m,
            mine,
            first,
            ends / m,
            (horizon - 1) / horizon,
        ],
        axis=1,
    )
    return out.astype(np.float32)


def node_features(
    depth: int, cost: float, lower_bound: float, lengths, agent: int, earliest: np.ndarray, endpoint: np.ndarray
) -> np.ndarray:
    """`[F]` float32 features of one node (``batch_node_features`` of a batch of one)."""
    return batch_node_features([depth], [cost], [lower_bound], [lengths], [agent], earliest[None], endpoint[None])[0]


def reference_features(candidates) -> np.ndarray:
    """``candidates_features`` by the NumPy reference: ``batch_node_features`` of the candidates
    (all of one instance)."""
    return batch_node_features(
        [c.depth for c in candidates],
        [c.cost for c in candidates],
        [c.lower_bound for c in candidates],
        [[len(p) for p in c.paths] for c in candidates],
        [c.agent for c in candidates],
        np.stack([c.earliest for c in candidates]),
        np.stack([c.endpoint for c in candidates]),
    )


def candidates_features(candidates) -> np.ndarray:
    """`[B, F]` features of ``search.Candidate`` nodes of one instance: what a learned psi
    computes for the children of an expansion, and the dataset for its samples. With the compiled
    core, one pass over each conflict table (``search.kernels.table_counts``); without it,
    ``batch_node_features``. The two agree exactly (``tests/test_fast.py``)."""
    n = len(candidates)
    if n == 0:
        return np.zeros((0, len(FEATURES)), np.float32)
    if not compiled_available():
        return reference_features(candidates)
    rows = []
    for c in candidates:
        m = len(c.paths)
        horizon = max(len(p) for p in c.paths)
        pairs, agents, mine, lowest, ends = table_counts(c.earliest, c.endpoint, c.agent)
        rows.append(
            (
                c.depth,
                c.cost / m,
                (c.cost - c.lower_bound) / m,
                pairs / m,
                agents / m,
                mine,
                lowest / horizon if pairs else 1.0,
                ends / m,
                (horizon - 1) / horizon,
            )
        )
    return np.array(rows, np.float32)


def candidate_features(c) -> np.ndarray:
    """`[F]` features of one ``search.Candidate``."""
    return candidates_features([c])[0]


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
        # one dot product per row, as for a single node: a node's phi does not depend on its batch
        return np.array([f @ self.w + self.b for f in candidates_features(candidates)], np.float32)


__all__ = [
    "FEATURES",
    "LinearHeuristic",
    "LinearRanker",
    "batch_node_features",
    "candidate_features",
    "candidates_features",
    "node_features",
    "reference_features",
]
