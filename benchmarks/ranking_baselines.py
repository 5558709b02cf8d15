"""Ranking accuracy of hand-made scores on a dataset's valid (positive, negative) pairs.

    python -m benchmarks.ranking_baselines DIR [--split validation]

The reference a learned phi has to beat: the share of valid pairs (same instance, positive at
least as deep as the negative; in a dataset of FOCAL labels, same group) that each score orders
strictly correctly (lower for the positive): -depth, conflicting pairs, cost, cost then
conflicting pairs, conflicting pairs then cost (then node id: ECBS's FOCAL order in full), a
seeded random score, and with ``--checkpoint`` a trained phi (a linear one's weights too). Then,
over the same pairs, how often the positive's cost and conflicting pairs are lower than, equal to
or higher than the negative's. With FOCAL labels, also ``top1``: the share of groups whose
positive each score puts strictly first (the node FOCAL would select).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from experiments.cli import main_guard
from jgt.dataset import read_split
from search.conflicts import ConflictDetector


def scored_pairs(shards, score, equal_depth: bool = False):
    """(positive's score, negative's score) of every valid pair (sibling pairs with
    ``equal_depth``; a FOCAL label shard's pairs are those within a group)."""
    for s in shards:
        vals = np.asarray(score(s))
        for p in np.nonzero(s.positive)[0]:
            for n in np.nonzero(~s.positive)[0]:
                if s.group is not None:
                    if s.group[p] == s.group[n]:
                        yield vals[p], vals[n]
                elif s.depth[p] == s.depth[n] if equal_depth else s.depth[p] >= s.depth[n]:
                    yield vals[p], vals[n]


def top1(shards, score) -> tuple[float, int]:
    """The share of FOCAL label groups whose positive has the strictly lowest score."""
    good = total = 0
    for s in shards:
        if s.group is None:
            continue
        vals = np.asarray(score(s))
        for g in np.unique(s.group):
            v, pos = vals[s.group == g], s.positive[s.group == g]
            total += 1
            good += bool(v[pos][0] < v[~pos].min())
    return good / max(total, 1), total


def accuracy(shards, score, equal_depth: bool = False) -> tuple[float, int]:
    good = total = 0
    for vp, vn in scored_pairs(shards, score, equal_depth):
        total += 1
        good += bool(vp < vn)
    return good / max(total, 1), total


def relations(shards, score, equal_depth: bool = False) -> dict:
    """Over the same pairs: the share in which the positive's value is lower than, equal to or
    higher than the negative's (ties are what a strict ordering cannot count as correct)."""
    c = {"lower": 0, "equal": 0, "higher": 0}
    for vp, vn in scored_pairs(shards, score, equal_depth):
        c["lower" if vp < vn else "higher" if vp > vn else "equal"] += 1
    total = max(sum(c.values()), 1)
    return {k: round(v / total, 4) for k, v in c.items()}


_CONFLICTS: dict = {}


def conflicts(s):
    """Conflicting pairs of every sample (computed once per shard: two scores use them)."""
    if s.index not in _CONFLICTS:
        det = ConflictDetector(s.positions, s.radii, s.meta.get("conflict_model", "swept"))
        _CONFLICTS[s.index] = [det.table([list(p) for p in sol]).num_conflicting_pairs for sol in s.paths]
    return _CONFLICTS[s.index]


def learned(checkpoint):
    """phi of a checkpoint of any architecture, each sample scored as the search would score it
    (the candidate with its conflict table, depth and replanned agent)."""
    from jgt.heuristic import load_heuristic

    h = load_heuristic(checkpoint)

    def score(s):
        h.reset(s.instance())
        cands = s.candidates()
        return np.concatenate([h.phi(cands[k : k + 8]) for k in range(0, len(cands), 8)])

    return score


def linear_weights(checkpoint) -> dict | None:
    """A linear checkpoint's weight per feature and its bias (None for other architectures)."""
    from jgt.heuristic import load_heuristic
    from jgt.linear import FEATURES, LinearHeuristic

    h = load_heuristic(checkpoint)
    if not isinstance(h, LinearHeuristic):
        return None
    return {**{f: round(float(v), 4) for f, v in zip(FEATURES, h.w)}, "bias": round(h.b, 4)}


@main_guard
def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.ranking_baselines")
    ap.add_argument("dir")
    ap.add_argument("--split", default="validation")
    ap.add_argument("--equal-depth-pairs", action="store_true", help="sibling pairs only")
    ap.add_argument(
        "--checkpoint",
        action="append",
        default=[],
        metavar="[NAME=]DIR",
        help="also score with trained models (directories or shipped names)",
    )
    a = ap.parse_args(argv)
    shards = [s for s in read_split(a.dir, a.split) if len(s.positive)]  # (a tree may give no FOCAL group)
    rng = np.random.default_rng(0)
    out = {}
    scores = (
        ("-depth", lambda s: -s.depth),
        ("conflicting pairs", conflicts),
        ("cost", lambda s: s.cost),
        ("cost, then conflicting pairs", lambda s: np.asarray(s.cost) * 10**4 + np.asarray(conflicts(s))),
        # the order of focal CBS's (-depth, conflicts) among equally deep nodes (FOCAL breaks its ties by cost)
        ("conflicting pairs, then cost", lambda s: np.asarray(conflicts(s)) * 10**6 + np.asarray(s.cost)),
        # ECBS's and EECBS's FOCAL order in full: its heap breaks the ties of the above by node id
        (
            "conflicting pairs, cost, then node id",
            lambda s: (np.asarray(conflicts(s)) * 10**5 + np.asarray(s.cost)) * 10**7 + np.asarray(s.node_id),
        ),
        ("random", lambda s: rng.random(len(s.cost))),
    )
    for spec in a.checkpoint:
        name, _, ck = spec.rpartition("=")
        scores += ((f"learned phi ({name or ck})", learned(ck)),)
        w = linear_weights(ck)
        if w is not None:
            out.setdefault("weights", {})[name or ck] = w
    grouped = any(s.group is not None for s in shards)
    for name, f in scores:
        acc, n = accuracy(shards, f, a.equal_depth_pairs)
        out[name] = acc
        if grouped:
            out.setdefault("top1", {})[name], out["groups"] = top1(shards, f)
    out["pairs"] = n
    # what the labels (the chain to CBS's optimal solution) prefer: the positive against the negative
    out["positive against negative"] = {
        "cost": relations(shards, lambda s: s.cost, a.equal_depth_pairs),
        "conflicting pairs": relations(shards, conflicts, a.equal_depth_pairs),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    sys.exit(main())
