"""Conflict selection for CBS: which of a node's conflicts to split on.

By default CBS follows ICBS's rule (``search.choice.ConflictChoice.choose``): a cardinal
conflict first, then a semi-cardinal one, else the earliest (ties by time, then pair). A
``ConflictRanker`` replaces that rule: it scores every conflict of the node from the features
below and CBS splits on the highest (ties: the first in ICBS's order). Only the order of the
conflicts changes, so optimal CBS stays optimal whatever the ranker says.

Features of a conflict between agents i and j at step t (``FEATURES``; each symmetric in i, j):

- ``cardinal``, ``semi_cardinal``: ICBS's classes, from the two agents' MDDs;
- ``vertex``: an endpoint (vertex) conflict, not a motion one;
- ``step``, ``step_rel``, ``order``: t; t over the later of the two arrivals; the conflict's
  place in time order among the node's conflicts (0 the earliest, 1 the latest);
- ``singletons``: how many of the two MDDs are one vertex wide at t;
- ``degree_min``, ``degree_max``: the two agents' degrees in the node's conflict graph, over
  the agents;
- ``length_sum``, ``length_gap``: the two arrivals summed, and their difference, over the
  agents' mean arrival;
- ``at_goal``: the conflict is at the goal of an agent that has arrived there (target
  reasoning applies);
- ``hard_pair``: the pair's two-agent search ran out of nodes (adaptive splitting splits it on
  bicliques);
- ``pair_splits``, ``agent_splits``: on the node's branch, the splits on this pair, and the
  replans of i or j, over the node's depth (1 at the root);
- ``remaining_min``, ``remaining_max``: the steps left to the two arrivals after t (0 once
  arrived), over the agents' mean arrival;
- ``crowd``: the other agents whose paths visit the conflict's vertex (i's end of the move),
  over the agents.

A ranker names the features it uses (any of these, in any order), so rankers fitted before a
feature was added still load.

``search.choice.ConflictChoice.oracle_keys`` labels a node's conflicts for imitation: each conflict's
children are built (depth 1) and scored by how much they raise the cost (``"cost"``) or, with
WDG, the lower bound f = max(cost, sum of the agents' bounds + h) that best-first search orders
them by (``"f"``): the smaller child's increase, then the larger's; a child that cannot exist
counts as infinite.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from search.conflicts import NO_CONFLICT
from search.errors import InputError

FEATURES: tuple[str, ...] = (
    "cardinal",
    "semi_cardinal",
    "vertex",
    "step",
    "step_rel",
    "order",
    "singletons",
    "degree_min",
    "degree_max",
    "length_sum",
    "length_gap",
    "at_goal",
    "hard_pair",
    "pair_splits",
    "agent_splits",
    "remaining_min",
    "remaining_max",
    "crowd",
)
FEATURES_V1 = FEATURES[:15]  # label files written before the last three were added
ORACLES = ("cost", "f")
RANKER_KIND = "jgt-conflict-ranker"
SHIPPED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "rankers")


class ConflictRanker(Protocol):
    name: str

    def score(self, features: np.ndarray) -> np.ndarray:
        """`[K]` scores of a node's K conflicts from their `[K, len(FEATURES)]` features; the
        highest is split on."""
        ...


class LinearConflictRanker:
    """score = ((x[:, features] - mean) / scale) . weights, over the named ``features`` (all of
    ``FEATURES`` unless given)."""

    def __init__(self, weights, mean=None, scale=None, name: str = "linear", features: Sequence[str] | None = None):
        self.features = tuple(FEATURES if features is None else features)
        unknown = [f for f in self.features if f not in FEATURES]
        if unknown or len(set(self.features)) != len(self.features) or not self.features:
            raise InputError("conflict_ranker", f"features: distinct names from {list(FEATURES)} expected")
        self.columns = np.array([FEATURES.index(f) for f in self.features])
        f = len(self.features)
        self.weights = np.asarray(weights, dtype=np.float64)
        self.mean = np.zeros(f) if mean is None else np.asarray(mean, dtype=np.float64)
        self.scale = np.ones(f) if scale is None else np.asarray(scale, dtype=np.float64)
        for k, v in (("weights", self.weights), ("mean", self.mean), ("scale", self.scale)):
            if v.shape != (f,) or not np.isfinite(v).all():
                raise InputError("conflict_ranker", f"{k}: {f} finite numbers expected, got shape {v.shape}")
        if (self.scale <= 0).any():
            raise InputError("conflict_ranker", "scale: every entry must be positive")
        self.name = name

    def score(self, features: np.ndarray) -> np.ndarray:
        return self.score_own(features[:, self.columns])

    def score_own(self, x: np.ndarray) -> np.ndarray:
        """Scores from `[K, len(self.features)]` features: its own columns only."""
        return ((x - self.mean) / self.scale) @ self.weights

    def to_json(self) -> dict:
        return {
            "kind": RANKER_KIND,
            "features": list(self.features),
            "weights": self.weights.tolist(),
            "mean": self.mean.tolist(),
            "scale": self.scale.tolist(),
        }

    def save(self, path: str) -> None:
        from search.instance import write_json_atomic

        write_json_atomic(path, self.to_json())


def icbs_ranker(features: Sequence[str] = FEATURES) -> LinearConflictRanker:
    """ICBS's rule as a ranker: cardinal over semi-cardinal over the rest (ties: the first in
    time order, as ICBS takes them). It splits on the same conflicts as ``prioritize``.
    ``features``: the columns of the features it will score (both classes among them)."""
    names = tuple(features)
    w = np.zeros(len(names))
    w[names.index("cardinal")], w[names.index("semi_cardinal")] = 2.0, 1.0
    return LinearConflictRanker(w, name="icbs", features=names)


class OracleRanker:
    """The oracle itself as the selector (``conflict_ranker="oracle"``, or ``"oracle-f"`` for the
    lower-bound oracle): each conflict's children are built and the conflict whose children raise
    the cost (the lower bound) most is split on (ties: ICBS's class, then time order). Slow; for
    studies of what imitating it could gain."""

    oracle = True

    def __init__(self, mode: str = "cost"):
        self.mode = mode
        self.name = "oracle" if mode == "cost" else "oracle-" + mode

    def score(self, features: np.ndarray) -> np.ndarray:
        raise TypeError("the oracle scores conflicts by their children (search.choice.ConflictChoice.oracle_keys)")


def load_ranker(spec: str) -> LinearConflictRanker | OracleRanker:
    """A ranker by a shipped name (``search/rankers/NAME.json``), a JSON file's path, or
    ``oracle`` / ``oracle-f`` (``OracleRanker``)."""
    if spec == "oracle":
        return OracleRanker()
    if spec == "oracle-f":
        return OracleRanker("f")
    path = os.path.join(SHIPPED, spec + ".json") if os.sep not in spec and not spec.endswith(".json") else spec
    if not os.path.exists(path):
        shipped = sorted(f[:-5] for f in os.listdir(SHIPPED) if f.endswith(".json")) if os.path.isdir(SHIPPED) else []
        raise InputError("conflict_ranker", f"{spec!r}: no such file or shipped ranker (shipped: {shipped})")
    try:
        with open(path) as fh:
            d = json.load(fh)
    except (OSError, ValueError) as exc:
        raise InputError("conflict_ranker", f"{path}: not readable JSON ({exc})") from None
    if not isinstance(d, dict) or d.get("kind") != RANKER_KIND:
        raise InputError("conflict_ranker", f"{path}: not a conflict ranker (kind {RANKER_KIND!r} expected)")
    names = d.get("features")
    if not isinstance(names, list) or not all(isinstance(f, str) and f in FEATURES for f in names):
        raise InputError("conflict_ranker", f"{path}: its features {names} are not among {list(FEATURES)}")
    try:
        return LinearConflictRanker(d["weights"], d["mean"], d["scale"], os.path.basename(path)[:-5], names)
    except KeyError as exc:
        raise InputError("conflict_ranker", f"{path}: no {exc.args[0]!r}") from None


def conflict_features(
    conflicts: Sequence,
    ranks: Sequence[int],
    singles: Sequence[tuple[tuple[int, ...], tuple[int, ...]]],
    earliest: np.ndarray,
    arrivals: Sequence[int],
    goals: Sequence[int],
    hard: set,
    pair_splits: dict,
    agent_splits: dict,
    depth: int,
    paths: Sequence | None = None,
) -> np.ndarray:
    """`[K, len(FEATURES)]` float64 features of a node's conflicts (``conflicts`` in time order;
    ``ranks``: how many of the two agents each is cardinal for; ``singles``: the two agents'
    MDD singletons; ``earliest``: the node's `[M, M]` first conflicting steps; ``paths``: the
    node's paths, for ``crowd``, which is 0 without them)."""
    k = len(conflicts)
    x = np.zeros((k, len(FEATURES)))
    conflicted = earliest < NO_CONFLICT
    np.fill_diagonal(conflicted, False)
    degree = conflicted.sum(axis=1)
    m = max(len(arrivals), 1)
    mean_len = max(sum(arrivals) / m, 1.0)
    deg_scale = max(m - 1, 1)
    branch = max(depth, 1)
    visits: dict[int, set[int]] = {}
    for a, p in enumerate(paths or ()):
        for v in np.unique(np.asarray(p)).tolist():
            visits.setdefault(v, set()).add(a)
    for n, c in enumerate(conflicts):
        i, j, t = c.i, c.j, c.t
        ai, aj = arrivals[i], arrivals[j]
        si, sj = singles[n]
        # one vertex wide at t (past its arrival an agent waits at its goal); no MDD: not known
        narrow = [bool(s) and (t >= len(s) or s[t] != -1) for s in (si, sj)]
        goal_hit = (c.to_i == goals[i] and t >= ai) or (c.to_j == goals[j] and t >= aj)
        x[n] = (
            ranks[n] == 2,
            ranks[n] == 1,
            c.kind == "vertex",
            t,
            t / max(ai, aj, 1),
            n / max(k - 1, 1),
            sum(narrow),
            min(degree[i], degree[j]) / deg_scale,
            max(degree[i], degree[j]) / deg_scale,
            (ai + aj) / mean_len,
            abs(ai - aj) / mean_len,
            goal_hit,
            (min(i, j), max(i, j)) in hard,
            pair_splits.get((min(i, j), max(i, j)), 0) / branch,
            (agent_splits.get(i, 0) + agent_splits.get(j, 0)) / branch,
            max(min(ai, aj) - t, 0) / mean_len,
            max(max(ai, aj) - t, 0) / mean_len,
            len(visits.get(int(c.to_i), set()) - {i, j}) / m,
        )
    return x


def best(scores: np.ndarray) -> int:
    """The index of the highest score, the first of equals."""
    return int(np.argmax(scores))


def oracle_choice(keys: Sequence[Sequence[float]], classes: Sequence[int]) -> int:
    """The oracle's conflict among a node's (in time order): the highest key (``oracle_key``),
    then the higher ICBS class (2 cardinal, 1 semi-cardinal, 0 neither), then the earlier one."""
    return max(range(len(keys)), key=lambda n: (keys[n][0], keys[n][1], classes[n], -n))


def oracle_key(increases: Sequence[float], tried: int) -> tuple[float, float]:
    """A conflict's oracle score from its children's cost increases (``tried`` children were
    asked for; those missing cannot exist): (the smaller increase, the larger)."""
    inc = sorted(list(increases) + [math.inf] * (tried - len(increases)))
    return (inc[0], inc[-1]) if inc else (math.inf, math.inf)


def ranking_pairs(groups: Sequence[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Training pairs from labelled nodes: ``groups`` of (features `[K, F]`, oracle keys `[K, 2]`).
    Each conflict among a node's best (by the oracle's key) against each strictly worse one:
    (differences `[P, F]` best minus worse, the node each pair came from `[P]`)."""
    diffs, owner = [], []
    for g, (x, keys) in enumerate(groups):
        order = [tuple(k) for k in keys.tolist()]
        top = max(order)
        good = [n for n, k in enumerate(order) if k == top]
        bad = [n for n, k in enumerate(order) if k < top]
        for a in good:
            for b in bad:
                diffs.append(x[a] - x[b])
                owner.append(g)
    f = groups[0][0].shape[1] if groups else len(FEATURES)
    return (np.array(diffs).reshape(-1, f), np.array(owner, dtype=np.int64))


def fit_linear_ranker(
    groups: Sequence[tuple[np.ndarray, np.ndarray]],
    l2: float = 1e-3,
    name: str = "linear",
    features: Sequence[str] = FEATURES,
) -> LinearConflictRanker:
    """A linear ranker that imitates the oracle: features standardised over every labelled
    conflict, then the squared hinge loss of each pair (best minus worse, margin 1), each node
    weighted equally, plus ``l2`` times the squared weights, minimised by L-BFGS. ``groups``'
    columns are ``features``."""
    from scipy.optimize import minimize

    if not groups:
        raise InputError("data", "no labelled nodes to train on")
    allx = np.concatenate([x for x, _ in groups])
    mean = allx.mean(axis=0)
    scale = allx.std(axis=0)
    scale[scale < 1e-9] = 1.0
    d, owner = ranking_pairs(groups)
    if not len(d):
        raise InputError("data", "no node has conflicts the oracle tells apart")
    z = d / scale
    per = np.bincount(owner)
    wt = 1.0 / per[owner]
    wt /= wt.sum()

    def loss(w):
        slack = np.maximum(0.0, 1.0 - z @ w)
        grad = -2.0 * (wt * slack) @ z + 2 * l2 * w
        return float(wt @ slack**2 + l2 * w @ w), grad

    res = minimize(loss, np.zeros(allx.shape[1]), jac=True, method="L-BFGS-B")
    return LinearConflictRanker(res.x, mean, scale, name=name, features=features)


def agreement(ranker: LinearConflictRanker, groups: Sequence[tuple[np.ndarray, np.ndarray]]) -> float:
    """The share of nodes where the ranker's pick is among the oracle's best (``groups``'
    columns: the ranker's own features)."""
    hits = 0
    for x, keys in groups:
        order = [tuple(k) for k in keys.tolist()]
        hits += order[best(ranker.score_own(x))] == max(order)
    return hits / max(len(groups), 1)


__all__ = [
    "FEATURES",
    "ConflictRanker",
    "LinearConflictRanker",
    "OracleRanker",
    "agreement",
    "best",
    "conflict_features",
    "fit_linear_ranker",
    "icbs_ranker",
    "load_ranker",
    "oracle_key",
    "ranking_pairs",
]
