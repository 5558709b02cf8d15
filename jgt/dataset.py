"""Training data from CBS search trees: labels, sharded storage, statistics and a loader.

Labels (the paper's "Data Generation"): positives are the solution node and its ancestors;
negatives are the children of a positive that are not positive themselves. Every sample keeps its
depth, cost, lower bound, the agent its node replanned and its full solution (paths padded at the
goal).

FOCAL labels (``focal_samples_from_tree``, for a learned FOCAL order of ECBS and EECBS): one group
per selection from FOCAL at which FOCAL held a node of the chain to the solution: that node
(positive, whether or not it was the one selected) and, as negatives, the other nodes FOCAL held
at that moment (at most K, drawn at random, the selected node always kept). A node in FOCAL at
several such moments is a sample of each group; the loss pairs a positive only with the
negatives of its own group (``group``).

Storage: one compressed ``.npz`` shard per solved instance (roadmap once, then the samples'
paths as int16/int32 arrays), a ``.skip.json`` marker per unsolved instance, and ``manifest.json``
with the configuration, seeds, counts and code version. Every file is written to a temporary
name and renamed, so an interrupted run leaves only whole shards behind.
"""

from __future__ import annotations

import dataclasses
import glob
import io
import json
import math
import os
import subprocess
import zipfile

import numpy as np

from search.conflicts import bucket as _bucket
from search.conflicts import quarter_bucket, round_up
from search.errors import InputError
from search.instance import write_bytes_atomic

SHARD_GLOB = "inst-*.npz"
SKIP_GLOB = "inst-*.skip.json"
MANIFEST = "manifest.json"
FORMAT = "jgt-dataset/1"


def label_tree(parents: list[int | None], solution_id: int) -> tuple[list[int], list[int]]:
    """Positive and negative node ids of a search tree given as ``parents[node_id]``."""
    pos = []
    n: int | None = solution_id
    while n is not None:
        pos.append(n)
        n = parents[n]
    pos_set = set(pos)
    neg = [k for k, p in enumerate(parents) if p is not None and p in pos_set and k not in pos_set]
    return sorted(pos), sorted(neg)


def pad_solution(paths, length: int) -> np.ndarray:
    """`[M, length]` vertex ids, each path padded with its goal."""
    out = np.empty((len(paths), length), dtype=np.int64)
    for i, p in enumerate(paths):
        out[i, : len(p)] = p
        out[i, len(p) :] = p[-1]
    return out


def arrival_steps(paths: np.ndarray) -> np.ndarray:
    """`[..., M]` for goal-padded `[..., M, T]` paths: the first step from which each agent stays
    at its goal (its path length minus one; stored paths end when the agent arrives for good)."""
    at_goal = paths == paths[..., -1:]
    trailing = np.cumprod(at_goal[..., ::-1], axis=-1).sum(axis=-1)
    return paths.shape[-1] - trailing


def unpad_solution(paths: np.ndarray) -> list[list[int]]:
    """The inverse of ``pad_solution``: per-agent vertex lists ending at arrival."""
    return [[int(v) for v in p[: a + 1]] for p, a in zip(paths, arrival_steps(paths))]


def samples_from_tree(tree) -> dict:
    """Arrays for every labelled node of a recorded ``search.cbs.SearchTree`` with a solution."""
    recs = tree.records()
    parents = [r["parent"] for r in recs]
    pos, neg = label_tree(parents, tree.solution_id)
    return _samples(tree, recs, pos + neg, [True] * len(pos) + [False] * len(neg))


def _samples(tree, recs: list[dict], ids: list[int], positive: list[bool], group=None) -> dict:
    unique = {k: tree.paths(k) for k in dict.fromkeys(ids)}
    length = max((len(p) for s in unique.values() for p in s), default=1)
    padded = {k: pad_solution(s, length) for k, s in unique.items()}
    paths = np.stack([padded[k] for k in ids]) if ids else np.zeros((0, tree.num_agents, length), np.int64)
    dtype = np.int16 if paths.max(initial=0) < np.iinfo(np.int16).max else np.int32
    out = {
        "node_id": np.array(ids, dtype=np.int32),
        "parent_id": np.array([-1 if recs[k]["parent"] is None else recs[k]["parent"] for k in ids], dtype=np.int32),
        "positive": np.array(positive, dtype=bool),
        "depth": np.array([recs[k]["depth"] for k in ids], dtype=np.int32),
        "cost": np.array([recs[k]["cost"] for k in ids], dtype=np.int32),
        "lower_bound": np.array([recs[k]["lower_bound"] for k in ids], dtype=np.float64),
        "agent": np.array([recs[k]["agent"] for k in ids], dtype=np.int32),
        "paths": paths.astype(dtype),
    }
    if group is not None:
        out["group"] = np.asarray(group, dtype=np.int32)
    return out


def focal_samples_from_tree(tree, negatives: int = 15, groups: int = 64, seed: int = 0) -> dict:
    """FOCAL labels of a recorded focal search's tree with a solution (see the module's
    docstring): for each selection from FOCAL at which FOCAL held a node of the chain to the
    solution (one at most: a chain node is generated when its parent closes) and some other node,
    a group of that chain node and up to ``negatives`` of the others (the node selected among
    them, where it was not the chain node: the decisions the order got wrong); at most ``groups``
    of them, drawn at random (seeded); no samples when no selection had an alternative."""
    if tree.focal is None or tree.solution_id is None:
        raise ValueError("FOCAL labels need a recorded focal search's tree with a solution")
    recs = tree.records()
    chain = set(tree.chain())
    rng = np.random.default_rng(seed)
    found = []
    for step, picked in tree.focal.picks:
        held = tree.focal.members(step).tolist()
        mine = [k for k in held if k in chain]
        if mine and len(held) > 1:
            found.append((mine[0], picked, [k for k in held if k != mine[0]]))
    if len(found) > groups:
        found = [found[i] for i in sorted(rng.choice(len(found), groups, replace=False))]
    ids: list[int] = []
    positive: list[bool] = []
    group: list[int] = []
    for g, (c, picked, others) in enumerate(found):
        if len(others) > negatives:
            rest = [k for k in others if k != picked]
            keep = [picked] if picked != c else []
            others = sorted(keep + rng.choice(rest, negatives - len(keep), replace=False).tolist())
        ids += [c] + others
        positive += [True] + [False] * len(others)
        group += [g] * (1 + len(others))
    return _samples(tree, recs, ids, positive, group)


def shard_name(index: int) -> str:
    return f"inst-{index:06d}"


def write_shard(directory: str, index: int, instance, samples: dict, meta: dict) -> str:
    """Write one solved instance's samples; returns the file path."""
    buf = io.BytesIO()
    rm = instance.roadmap
    np.savez_compressed(
        buf,
        positions=rm.positions.astype(np.float64),
        indptr=rm.indptr.astype(np.int32),
        indices=rm.indices.astype(np.int32),
        starts=instance.starts.astype(np.int32),
        goals=instance.goals.astype(np.int32),
        radii=instance.radii.astype(np.float64),
        meta=np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8),
        **samples,
    )
    path = os.path.join(directory, shard_name(index) + ".npz")
    write_bytes_atomic(path, buf.getvalue())
    return path


def write_skip(directory: str, index: int, meta: dict) -> str:
    path = os.path.join(directory, shard_name(index) + ".skip.json")
    write_bytes_atomic(path, json.dumps(meta, sort_keys=True).encode())
    return path


def done_indices(directory: str) -> set[int]:
    out = set()
    for f in glob.glob(os.path.join(directory, SHARD_GLOB)) + glob.glob(os.path.join(directory, SKIP_GLOB)):
        out.add(int(os.path.basename(f)[5:11]))
    return out


def limit_value(x) -> float:
    """A limit as a number (None: no limit)."""
    return math.inf if x is None else float(x)


# a skip marker's status -> the limit that stopped it (other statuses: no limit changes them)
LIMIT_FIELD = {"timeout": "time_limit", "node_limit": "node_limit"}


def skip_limit_key(meta: dict) -> str:
    """How a skip marker's instance stopped, with the limit that stopped it: ``"timeout@20"``,
    ``"node_limit@500"``, or the status alone (``"infeasible"``; a marker that does not record
    its limit: ``"timeout@?"``). An interrupted retry with a larger limit leaves markers of both
    limits, and the manifest counts each."""
    status = str(meta.get("status"))
    field = LIMIT_FIELD.get(status)
    if field is None:
        return status
    v = meta.get(field)
    return f"{status}@{'?' if v is None else format(float(v), 'g')}"


def retry_indices(directory: str, time_limit: float | None, node_limit: int | None, default: dict) -> set[int]:
    """Instances skipped at a limit below the given ones (``default``: the limits of markers
    that do not record theirs): with larger limits, the same deterministic search may finish.
    A marker beside a shard (a retry stopped between the two writes) is removed."""
    out = set()
    for f in glob.glob(os.path.join(directory, SKIP_GLOB)):
        index = int(os.path.basename(f)[5:11])
        if os.path.exists(os.path.join(directory, shard_name(index) + ".npz")):
            os.remove(f)
            continue
        try:
            with open(f) as fh:
                meta = json.load(fh)
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(f, f"unreadable skip marker ({exc})") from None
        field = LIMIT_FIELD.get(meta.get("status"))
        if field is None:
            continue  # infeasible: no limit changes that
        asked = time_limit if field == "time_limit" else node_limit
        if limit_value(asked) > limit_value(meta.get(field, default.get(field))):
            out.add(index)
    return out


@dataclasses.dataclass
class Shard:
    """One instance's samples. ``paths``: `[S, M, T]`; ``positive``, ``depth``, ``cost``: `[S]`."""

    index: int
    positions: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    starts: np.ndarray
    goals: np.ndarray
    radii: np.ndarray
    paths: np.ndarray
    positive: np.ndarray
    depth: np.ndarray
    cost: np.ndarray
    node_id: np.ndarray
    parent_id: np.ndarray
    meta: dict
    # in shards written since they were added (older ones: None; CBS trees have lower bound = cost)
    lower_bound: np.ndarray | None = None
    agent: np.ndarray | None = None  # the agent the node replanned, as the search passes it (-1: root)
    group: np.ndarray | None = None  # FOCAL labels' decision of each sample (see the module docstring)

    @property
    def num_agents(self) -> int:
        return self.paths.shape[1]

    @property
    def conflict_model(self) -> str:
        return self.meta.get("conflict_model", "swept")

    def conflict_tables(self) -> tuple[np.ndarray, np.ndarray]:
        """`[S, M, M]` earliest conflicting step per pair and endpoint flag, as CBS computes them
        (``search.conflicts.ConflictDetector``, NumPy), for every sample; computed once."""
        if getattr(self, "_tables", None) is None:
            from search.conflicts import ConflictDetector

            det = ConflictDetector(self.positions, self.radii, self.conflict_model, backend="numpy")
            tabs = [det.table(unpad_solution(p)) for p in self.paths]
            m = self.num_agents
            self._tables = (
                np.stack([t.earliest for t in tabs]) if tabs else np.zeros((0, m, m), np.int32),
                np.stack([t.endpoint for t in tabs]) if tabs else np.zeros((0, m, m), bool),
            )
        return self._tables

    def instance(self):
        """The instance the samples were planned on (roadmap, agents, radii; no obstacles)."""
        from search.instance import Instance
        from search.roadmap import Roadmap
        from search.workspace import Workspace

        src = np.repeat(np.arange(len(self.positions)), np.diff(self.indptr))
        rm = Roadmap.from_edges(self.positions, np.stack([src, self.indices], 1), len(self.positions))
        lo, hi = self.positions.min(0) - 1, self.positions.max(0) + 1
        return Instance(
            rm,
            Workspace((float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))),
            np.asarray(self.starts),
            np.asarray(self.goals),
            np.asarray(self.radii),
            self.conflict_model,
        )

    def replanned_agents(self) -> list[int]:
        """Per sample, the agent whose path differs from its parent sample's (-1: the root)."""
        by_id = {int(n): k for k, n in enumerate(self.node_id)}
        sols = [unpad_solution(p) for p in self.paths]
        out = []
        for k, sol in enumerate(sols):
            parent = by_id.get(int(self.parent_id[k]))
            diff = [] if parent is None else [i for i in range(len(sol)) if sol[i] != sols[parent][i]]
            out.append(diff[0] if diff else -1)
        return out

    def candidates(self) -> list:
        """Every sample as the ``search.Candidate`` a search would have passed to psi."""
        from search.conflicts import NO_CONFLICT
        from search.heuristics import Candidate

        e, ep = self.conflict_tables()
        agents = self.replanned_agents() if self.agent is None else [int(a) for a in self.agent]
        lbs = self.cost if self.lower_bound is None else self.lower_bound
        out = []
        for k, p in enumerate(self.paths):
            sol = unpad_solution(p)
            pairs = int((np.triu(e[k], 1) < NO_CONFLICT).sum())
            out.append(
                Candidate(
                    int(self.node_id[k]),
                    int(self.depth[k]),
                    int(self.cost[k]),
                    pairs,
                    sol,
                    float(lbs[k]),
                    agents[k],
                    int(self.parent_id[k]),
                    e[k],
                    ep[k],
                )
            )
        return out

    def node_features(self) -> np.ndarray:
        """`[S, F]` ``jgt.linear`` features of every sample (in shards older than the stored agent
        and lower bound: the replanned agent found by comparing with the parent sample, and the
        lower bound taken as the cost, as in CBS trees)."""
        if getattr(self, "_features", None) is None:
            from jgt.linear import candidates_features

            self._features = candidates_features(list(self.candidates()))
        return self._features


def read_shard(path: str) -> Shard:
    try:
        with np.load(path) as z:
            d = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise InputError(path, f"unreadable shard ({exc})") from None
    meta = json.loads(d.pop("meta").tobytes().decode())
    index = int(os.path.basename(path)[5:11])
    return Shard(index=index, meta=meta, **d)


def code_version() -> str:
    try:
        here = os.path.dirname(os.path.abspath(__file__))
        return (
            subprocess.run(
                ["git", "-C", here, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
            ).stdout.strip()
            or "unknown"
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"


COUNTS = ("instances", "solved", "unsolved", "unsolved_by_limit", "samples", "positives", "negatives")


def write_manifest(directory: str, config: dict) -> dict:
    st = stats(directory)
    man = {
        "format": FORMAT,
        "config": config,
        "code_version": code_version(),
        "counts": {k: st[k] for k in COUNTS},
    }
    write_bytes_atomic(os.path.join(directory, MANIFEST), json.dumps(man, indent=1, sort_keys=True).encode())
    return man


def read_manifest(directory: str) -> dict:
    path = os.path.join(directory, MANIFEST)
    try:
        with open(path) as f:
            man = json.load(f)
    except FileNotFoundError:
        raise InputError(directory, "no manifest.json: not a dataset directory") from None
    except json.JSONDecodeError as exc:
        raise InputError(path, f"malformed manifest ({exc})") from None
    if man.get("format") != FORMAT:
        raise InputError(path, f"expected format {FORMAT!r}")
    return man


def stats(directory: str) -> dict:
    if not os.path.isdir(directory):
        raise InputError(directory, "no such directory")
    shards = sorted(glob.glob(os.path.join(directory, SHARD_GLOB)))
    skips = glob.glob(os.path.join(directory, SKIP_GLOB))
    depth_hist: dict[int, int] = {}
    agent_hist: dict[int, int] = {}
    samples = positives = 0
    for f in shards:
        s = read_shard(f)
        samples += len(s.positive)
        positives += int(s.positive.sum())
        for d, c in zip(*np.unique(s.depth, return_counts=True)):
            depth_hist[int(d)] = depth_hist.get(int(d), 0) + int(c)
        agent_hist[s.num_agents] = agent_hist.get(s.num_agents, 0) + 1
    by_limit: dict[str, int] = {}
    for f in skips:
        with open(f) as fh:
            meta = json.load(fh)
        m = meta.get("agents")
        if m is not None:
            agent_hist[int(m)] = agent_hist.get(int(m), 0) + 1
        key = skip_limit_key(meta)
        by_limit[key] = by_limit.get(key, 0) + 1
    size = sum(
        os.path.getsize(os.path.join(directory, f))
        for f in os.listdir(directory)
        if os.path.isfile(os.path.join(directory, f))
    )
    return {
        "instances": len(shards) + len(skips),
        "solved": len(shards),
        "unsolved": len(skips),
        "unsolved_by_limit": {k: by_limit[k] for k in sorted(by_limit)},
        "samples": samples,
        "positives": positives,
        "negatives": samples - positives,
        "depth_histogram": {str(k): depth_hist[k] for k in sorted(depth_hist)},
        "agent_histogram": {str(k): agent_hist[k] for k in sorted(agent_hist)},
        "bytes_on_disk": size,
        "bytes_per_sample": size / samples if samples else None,
    }


def split_indices(indices, rng_seed: int = 0, fractions=(0.7, 0.15, 0.15)) -> dict[str, list[int]]:
    """Split instance indices (never samples) into train / validation / test."""
    idx = np.array(sorted(indices))
    perm = np.random.default_rng(rng_seed).permutation(len(idx))
    n_tr = int(round(fractions[0] * len(idx)))
    n_va = int(round(fractions[1] * len(idx)))
    return {
        "train": sorted(idx[perm[:n_tr]].tolist()),
        "validation": sorted(idx[perm[n_tr : n_tr + n_va]].tolist()),
        "test": sorted(idx[perm[n_tr + n_va :]].tolist()),
    }


def read_split(directory: str, split: str, seed: int = 0) -> list[Shard]:
    """The shards of one split (train / validation / test), split by instance with ``seed``."""
    man = read_manifest(directory)
    files = {int(os.path.basename(f)[5:11]): f for f in glob.glob(os.path.join(directory, SHARD_GLOB))}
    # Split all instance indices, solved or not, so that a split never depends on CBS's luck.
    parts = split_indices(range(int(man["config"]["instances"])), seed)
    if split not in parts:
        raise InputError("split", f"unknown {split!r}; choose from {sorted(parts)}")
    return [read_shard(files[i]) for i in parts[split] if i in files]


def _draw(shard: Shard, rng: np.random.Generator, max_samples: int) -> np.ndarray:
    """At most ``max_samples`` sample indices of a shard: at random, or whole groups at random
    (at least one) where the shard has FOCAL groups."""
    if shard.group is None:
        return np.sort(rng.choice(len(shard.positive), max_samples, replace=False))
    sizes = np.bincount(shard.group)
    keep: list[int] = []
    total = 0
    for g in rng.permutation(len(sizes)):
        if keep and total + sizes[g] > max_samples:
            continue
        keep.append(g)
        total += sizes[g]
    return np.flatnonzero(np.isin(shard.group, keep))


def batches(
    shards: list[Shard],
    rng: np.random.Generator,
    instances_per_batch: int = 4,
    max_samples: int = 32,
    min_buckets=(256, 1024, 4, 4, 16),
    tables: bool = False,
    features: bool = False,
):
    """Yield padded numpy batches, each holding whole instances (so that every positive has its
    negatives beside it), in a seeded random order. Shapes are rounded up to buckets: vertices
    and samples to powers of two, edges to a quarter octave (``quarter_bucket``: message passing
    costs the padded edge count, and the Box roadmaps' 26-36 thousand edges would pad to 65536 in
    most batches of four), agents to a multiple of 4 and time steps to a multiple of
    16 (attention costs the square of agents x steps, so those two are padded tightly).

    Keys and shapes (K instances, N vertices, E edges, S samples, M agents, T time steps):
    ``positions`` `[K, N, 2]`, ``vertex_mask`` `[K, N]`, ``senders``/``receivers`` `[K, E]`,
    ``edge_mask`` `[K, E]`, ``paths`` `[K, S, M, T]` (goal-padded), ``agent_mask``/``radii`` `[K, M]`,
    ``time_mask`` `[K, S, T]`, ``positive``/``sample_mask`` `[K, S]`, ``depth`` `[K, S]`,
    ``group`` `[K, S]` (FOCAL labels' groups, -1 for other shards; a shard with groups gives
    whole groups, drawn at random, up to ``max_samples`` and at least one); with
    ``tables``, ``earliest`` `[K, S, M, M]` int32 and ``endpoint`` `[K, S, M, M]` bool (each
    sample's conflict table, as the search passes it to psi); with ``features``, ``features``
    `[K, S, F]` (``jgt.linear``)."""
    order = rng.permutation(len(shards))
    for b0 in range(0, len(order), instances_per_batch):
        group = [shards[k] for k in order[b0 : b0 + instances_per_batch]]
        picks = []
        for s in group:
            idx = np.arange(len(s.positive))
            if len(idx) > max_samples:
                idx = _draw(s, rng, max_samples)
            picks.append(idx)
        k = instances_per_batch
        n = _bucket(max(len(s.positions) for s in group), min_buckets[0])
        e = quarter_bucket(max(len(s.indices) for s in group), min_buckets[1])
        sm = _bucket(max(len(p) for p in picks), min_buckets[2])
        m = round_up(max(s.num_agents for s in group), min_buckets[3])
        t = round_up(max(s.paths.shape[2] for s in group), min_buckets[4])
        out = {
            "positions": np.zeros((k, n, 2), np.float32),
            "vertex_mask": np.zeros((k, n), bool),
            "senders": np.zeros((k, e), np.int32),
            "receivers": np.zeros((k, e), np.int32),
            "edge_mask": np.zeros((k, e), bool),
            "paths": np.zeros((k, sm, m, t), np.int32),
            "agent_mask": np.zeros((k, m), bool),
            "radii": np.zeros((k, m), np.float32),
            "time_mask": np.zeros((k, sm, t), bool),
            "positive": np.zeros((k, sm), bool),
            "sample_mask": np.zeros((k, sm), bool),
            "depth": np.zeros((k, sm), np.int32),
            "group": np.full((k, sm), -1, np.int32),
        }
        if features:
            from jgt.linear import FEATURES

            out["features"] = np.zeros((k, sm, len(FEATURES)), np.float32)
        if tables:
            from search.conflicts import NO_CONFLICT

            out["earliest"] = np.full((k, sm, m, m), NO_CONFLICT, np.int32)
            out["endpoint"] = np.zeros((k, sm, m, m), bool)
        for g, (s, idx) in enumerate(zip(group, picks)):
            nv = len(s.positions)
            out["positions"][g, :nv] = s.positions
            out["vertex_mask"][g, :nv] = True
            src = np.repeat(np.arange(nv, dtype=np.int32), np.diff(s.indptr))
            out["senders"][g, : len(src)] = src
            out["receivers"][g, : len(src)] = s.indices
            out["edge_mask"][g, : len(src)] = True
            p = s.paths[idx].astype(np.int32)  # [S', M', T']
            tt = p.shape[2]
            out["paths"][g, : len(idx), : s.num_agents, :tt] = p
            out["paths"][g, : len(idx), : s.num_agents, tt:] = p[:, :, -1:]
            out["agent_mask"][g, : s.num_agents] = True
            out["radii"][g, : s.num_agents] = s.radii
            # each sample's own horizon (as in a search), not the shard's longest
            horizon = arrival_steps(p).max(axis=1) + 1
            out["time_mask"][g, : len(idx)] = np.arange(t)[None, :] < horizon[:, None]
            out["positive"][g, : len(idx)] = s.positive[idx]
            out["sample_mask"][g, : len(idx)] = True
            out["depth"][g, : len(idx)] = s.depth[idx]
            if s.group is not None:
                out["group"][g, : len(idx)] = s.group[idx]
            if features:
                out["features"][g, : len(idx)] = s.node_features()[idx]
            if tables:
                e, ep = s.conflict_tables()
                out["earliest"][g, : len(idx), : s.num_agents, : s.num_agents] = e[idx]
                out["endpoint"][g, : len(idx), : s.num_agents, : s.num_agents] = ep[idx]
        yield out
