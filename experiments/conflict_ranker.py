"""Learned conflict selection for optimal CBS: label CBS's nodes with the oracle, then fit a
linear ranker that imitates it (``search.selection``).

    python -m experiments.conflict_ranker label --env maze --agents 8 10 12 --instances 60
        --out DIR [--nodes 40] [--node-limit 400] [--oracle f] [--ranker NAME] [--seed 0]
        [--workers 2] [--resume]
    python -m experiments.conflict_ranker train --data DIR [DIR ...] --out RANKER.json
        [--l2 0.001] [--validation 0.2]
    python -m experiments.conflict_ranker picks --data DIR [DIR ...] --ranker FILE [FILE ...]
        [--held-out 0.2] [--json OUT]

``label`` runs CBS (the ``strongest`` preset) on training instances of the data distribution
(seeds apart from the sweeps' test instances), and at each of its first ``--nodes`` splits with
two or more conflicts records every conflict's features and the oracle's score (each conflict's
children built, scored by how much they raise the lower bound f that best-first search orders
them by, or with ``--oracle cost`` their cost: ``search.choice.ConflictChoice.oracle_keys``). The search
itself follows ICBS's rule, or with ``--ranker`` a ranker's choices (a DAgger round: the learned
search's own nodes, labelled by the oracle). One record per instance is appended to
``DIR/labels.jsonl.gz`` as it finishes; ``--resume`` does the instances not there yet.

``train`` fits the ranker on the nodes of the first instances and reports, on the held-out
last ``--validation`` share of instances, how often its pick is among the oracle's best, beside
ICBS's rule. It uses the features every folder has (folders labelled before a feature was added
lack it). The ranker is written atomically.

``picks`` says what each selector splits on at the labelled nodes (ICBS's rule, each ranker,
the oracle): how often its pick is among the oracle's best, the pick's class (cardinal for both
agents, one, none), how often the node had a conflict of a higher class, the pick's step, and
how often both of the pick's children raise the lower bound. ``--held-out`` keeps only the last
share of instances (those ``train`` held out with the same share).
"""

from __future__ import annotations

import json
import os
import sys

import numpy as np

from experiments.cli import (
    AGENTS,
    INSTANCES,
    NODE_LIMIT,
    STEPS,
    WORKERS,
    Parser,
    lock_output,
    main_guard,
    seed_int,
    settings_differ,
)
from search.environments import ENV_NAMES
from search.errors import InputError

LABELS = "labels.jsonl.gz"
LABEL_KEYS = frozenset({"env", "agents", "k", "seed", "nodes"})
CONFIG = "labels.json"


def label_one(task: dict) -> dict:
    """CBS on one training instance, labelling its first splits (module level: it pickles)."""
    from search.cbs import ConflictBasedSearch
    from search.choice import ConflictLabels
    from search.instance import random_instance

    inst = random_instance(task["env"], task["agents"], task["seed"], task["vertices"])
    labels = ConflictLabels(task["nodes"], task.get("oracle", "cost"))
    r = ConflictBasedSearch(
        inst,
        options="strongest",
        conflict_ranker=task["ranker"] or "",
        node_limit=task["node_limit"],
        time_limit=task["time_limit"],
        labels=labels,
    ).solve()
    return {
        "env": task["env"],
        "agents": task["agents"],
        "k": task["k"],
        "seed": task["seed"],
        "status": r.status,
        "nodes_expanded": r.stats.nodes_expanded,
        "time_s": r.stats.time_s,
        "time_oracle_s": r.stats.time_oracle_s,
        "nodes": [
            {
                "depth": rec["depth"],
                "features": rec["features"].round(6).tolist(),
                "oracle": [[_finite(v) for v in k] for k in rec["oracle"].tolist()],
            }
            for rec in labels.records
        ],
    }


def _finite(v: float):
    """JSON has no infinity: a child that cannot exist is written as null."""
    return None if v == float("inf") else v


def folder_features(folder: str) -> tuple[str, ...]:
    """The feature names of a label folder's columns (from its labels.json; folders labelled
    before the names were recorded have ``search.selection.FEATURES_V1``)."""
    from search.instance import read_json
    from search.selection import FEATURES, FEATURES_V1

    path = os.path.join(folder, CONFIG)
    cfg = read_json(path) if os.path.exists(path) else {}
    names = cfg.get("features", list(FEATURES_V1)) if isinstance(cfg, dict) else None
    if not isinstance(names, list) or not all(n in FEATURES for n in names):
        raise InputError("--data", f"{path}: its features are not among {list(FEATURES)}")
    return tuple(names)


def common_features(folders: list[str]) -> tuple[str, ...]:
    """The features every label folder has, in ``search.selection.FEATURES`` order."""
    from search.selection import FEATURES

    names = [folder_features(folder) for folder in folders]
    return tuple(f for f in FEATURES if all(f in n for n in names))


def read_groups(
    folders: list[str], features: tuple[str, ...] | None = None
) -> list[tuple[dict, list[tuple[np.ndarray, np.ndarray]]]]:
    """Per labelled instance, in the order written: its record and its nodes as (features
    `[K, F]`, oracle keys `[K, 2]`, infinity where null), over ``features`` (default: those
    every folder has, in ``FEATURES`` order)."""
    from experiments.runs import RunFile

    for folder in folders:
        if not os.path.exists(os.path.join(folder, LABELS)):
            raise InputError("--data", f"{folder}: no {LABELS} (run the label command first)")
    names = {folder: folder_features(folder) for folder in folders}
    if features is None:
        features = common_features(folders)
    out = []
    for folder in folders:
        have = names[folder]
        if any(f not in have for f in features):
            raise InputError("--data", f"{folder}: its labels lack some of {list(features)}")
        cols = [have.index(f) for f in features]
        recs, problems = RunFile(folder, LABELS, LABEL_KEYS).read()
        for line in problems:
            print(f"warning: {line}", file=sys.stderr)
        for rec in recs:
            groups = []
            for n in rec["nodes"]:
                try:
                    x = np.asarray(n["features"], dtype=np.float64)
                    keys = np.array([[np.inf if v is None else v for v in k] for k in n["oracle"]], dtype=np.float64)
                except (KeyError, TypeError, ValueError):
                    raise InputError("--data", f"{folder}: a node of instance {rec['k']} is malformed") from None
                if x.ndim != 2 or x.shape[1] != len(have) or keys.shape != (len(x), 2):
                    raise InputError("--data", f"{folder}: a node of instance {rec['k']} has features of another shape")
                groups.append((x[:, cols], keys))
            out.append((rec, groups))
    return out


def cmd_label(a) -> int:
    from experiments.runner import map_tasks
    from experiments.runs import RunFile, task_seed
    from search.instance import read_json, write_json_atomic
    from search.selection import FEATURES, FEATURES_V1, load_ranker

    if a.instances < 1 or a.nodes < 1 or a.node_limit < 1:
        raise InputError("--instances", "--instances, --nodes and --node-limit must be at least 1")
    if a.ranker:
        load_ranker(a.ranker)  # a missing or broken ranker fails now, in one line
    config = {
        "env": a.env,
        "agents": a.agents,
        "instances": a.instances,
        "nodes": a.nodes,
        "node_limit": a.node_limit,
        "time_limit": a.time_limit,
        "vertices": a.vertices,
        "seed": a.seed,
        "ranker": a.ranker,
        "oracle": a.oracle,
        "features": list(FEATURES),
    }
    cfg_path = os.path.join(a.out, CONFIG)
    if os.path.isdir(a.out) and os.listdir(a.out):
        if not a.resume:
            raise InputError("--out", f"{a.out} is not empty; pass --resume to continue it")
        old = read_json(cfg_path) if os.path.exists(cfg_path) else None
        same = ("env", "nodes", "node_limit", "time_limit", "vertices", "seed", "ranker", "oracle", "features")
        if not isinstance(old, dict):
            raise InputError("--resume", f"{cfg_path} is missing or not a label configuration")
        old = {"oracle": "cost", "features": list(FEATURES_V1), **old}  # folders from before these were recorded
        # as sweep and generate_data refuse them: other settings, fewer agent counts or instances
        differ = settings_differ(old, config, same, may_add=("agents",), may_grow=("instances",))
        if differ:
            raise InputError("--resume", f"{cfg_path} was made with other settings: {'; '.join(differ)}")
    lock_output(a.out)  # one writer per folder (created here)
    write_json_atomic(cfg_path, config)
    store = RunFile(a.out, LABELS, LABEL_KEYS)
    done = {(r["agents"], r["k"]) for r in store.read()[0]}
    tasks = [
        {
            "env": a.env,
            "agents": m,
            "k": k,
            "seed": task_seed(a.seed, 1_000_000 + 1000 * m + k),
            "vertices": a.vertices,
            "nodes": a.nodes,
            "node_limit": a.node_limit,
            "time_limit": a.time_limit,
            "ranker": a.ranker,
            "oracle": a.oracle,
        }
        for k in range(a.instances)
        for m in a.agents
        if (m, k) not in done
    ]
    print(f"{len(tasks)} instances to label ({len(done)} kept)", file=sys.stderr)
    for rec in map_tasks(label_one, tasks, a.workers, progress=not a.quiet, desc="label"):
        store.append([rec])
    recs = store.read()[0]
    print(
        json.dumps(
            {
                "instances": len(recs),
                "nodes": sum(len(r["nodes"]) for r in recs),
                "conflicts": sum(len(n["features"]) for r in recs for n in r["nodes"]),
                "oracle_s": round(sum(r["time_oracle_s"] for r in recs), 1),
            }
        )
    )
    return 0


def cmd_train(a) -> int:
    from search.selection import agreement, fit_linear_ranker, icbs_ranker

    common = common_features(a.data)
    data = read_groups(a.data, common)
    if not 0 <= a.validation < 1:
        raise InputError("--validation", f"a share in [0, 1), got {a.validation}")
    cut = len(data) - int(round(a.validation * len(data)))
    train = [g for _, gs in data[:cut] for g in gs]
    held = [g for _, gs in data[cut:] for g in gs]
    ranker = fit_linear_ranker(train, l2=a.l2, name=os.path.basename(a.out).removesuffix(".json"), features=common)
    report = {
        "instances": [cut, len(data) - cut],
        "nodes": [len(train), len(held)],
        "agreement_train": agreement(ranker, train),
        "agreement_held_out": agreement(ranker, held) if held else None,
        "icbs_agreement_held_out": agreement(icbs_ranker(common), held) if held else None,
    }
    from search.instance import write_json_atomic

    write_json_atomic(
        a.out, {**ranker.to_json(), "trained_on": {"data": [os.path.normpath(d) for d in a.data], "l2": a.l2, **report}}
    )
    print(json.dumps(report))
    return 0


def selector_picks(name: str, pick, groups, cardinal: int, semi: int, step: int) -> dict:
    """What ``pick`` (a node's features and oracle keys -> the index it splits on) chooses over
    ``groups`` (the columns ``cardinal``, ``semi`` and ``step`` of the features)."""
    n = len(groups)
    hits = below = raise_both = 0
    by_class = [0, 0, 0]  # cardinal for none of the two agents, one, both
    steps = []
    for x, keys in groups:
        k = pick(x, keys)
        order = [tuple(v) for v in keys.tolist()]
        cls = np.where(x[:, cardinal] > 0, 2, np.where(x[:, semi] > 0, 1, 0))
        hits += order[k] == max(order)
        by_class[int(cls[k])] += 1
        below += int(cls[k]) < int(cls.max())
        raise_both += order[k][0] > 0
        steps.append(float(x[k, step]))
    share = (lambda v: v / n) if n else (lambda v: None)
    return {
        "selector": name,
        "nodes": n,
        "agreement": share(hits),
        "cardinal": share(by_class[2]),
        "semi_cardinal": share(by_class[1]),
        "non_cardinal": share(by_class[0]),
        "below_best_class": share(below),
        "median_step": float(np.median(steps)) if steps else None,
        "raises_both_children": share(raise_both),
    }


def cmd_picks(a) -> int:
    from search.selection import best, icbs_ranker, load_ranker, oracle_choice

    if not 0 <= a.held_out < 1:
        raise InputError("--held-out", f"a share in [0, 1), got {a.held_out}")
    rankers = [(os.path.basename(r).removesuffix(".json"), load_ranker(r)) for r in a.ranker]
    names = common_features(a.data)
    data = read_groups(a.data, names)
    for rname, r in rankers:
        missing = [f for f in getattr(r, "features", ()) if f not in names]
        if missing or not hasattr(r, "score_own"):
            raise InputError("--ranker", f"{rname}: scores features the labels lack ({missing}) or is no linear ranker")
    cut = len(data) - int(round(a.held_out * len(data))) if a.held_out else 0
    groups = [g for _, gs in data[cut:] for g in gs]
    col = {f: names.index(f) for f in names}

    def linear(r):
        cols = [col[f] for f in r.features]
        return lambda x, keys: best(r.score_own(x[:, cols]))

    def oracle(x, keys):  # its best, ties broken as the search's OracleRanker breaks them
        cls = 2 * x[:, col["cardinal"]] + x[:, col["semi_cardinal"]]  # the classes are exclusive
        return oracle_choice(keys, cls.tolist())

    selectors = [("icbs", linear(icbs_ranker(names)))] + [(n, linear(r)) for n, r in rankers] + [("oracle", oracle)]
    rows = [selector_picks(n, f, groups, col["cardinal"], col["semi_cardinal"], col["step"]) for n, f in selectors]
    out = {
        "data": [os.path.normpath(d) for d in a.data],
        "rankers": [os.path.normpath(r) for r in a.ranker],
        "held_out": a.held_out,
        "instances": len(data) - cut,
        "selectors": rows,
    }
    if a.json:
        from search.instance import write_json_atomic

        write_json_atomic(a.json, out)
    print(json.dumps(out, indent=1))
    return 0


def parse(argv):
    p = Parser(prog="python -m experiments.conflict_ranker", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    lab = sub.add_parser("label", help="label CBS's nodes with the oracle")
    lab.add_argument("--env", choices=ENV_NAMES, required=True)
    lab.add_argument("--agents", type=AGENTS, nargs="+", required=True)
    lab.add_argument(
        "--instances", type=INSTANCES, required=True, help="training instances per agent count (at most 100000)"
    )
    lab.add_argument("--out", required=True, help="folder of labels.json and labels.jsonl.gz")
    lab.add_argument("--nodes", type=STEPS, default=40, help="splits labelled per instance (default 40)")
    lab.add_argument("--node-limit", type=NODE_LIMIT, default=400, help="CBS's node limit per instance (default 400)")
    lab.add_argument("--time-limit", type=float, default=120.0, help="seconds per instance (default 120)")
    lab.add_argument("--vertices", type=int, default=1000, help="roadmap vertices (default 1000)")
    lab.add_argument(
        "--oracle",
        choices=("f", "cost"),
        default="f",
        help="score a conflict by its children's lower bound f (WDG's; the default) or their cost",
    )
    lab.add_argument("--ranker", help="follow this ranker's choices (a DAgger round), not ICBS's rule")
    lab.add_argument("--seed", type=seed_int, default=0)
    lab.add_argument("--workers", type=WORKERS, default=1)
    lab.add_argument("--resume", action="store_true", help="label the instances not in --out yet")
    lab.add_argument("--quiet", action="store_true")
    tr = sub.add_parser("train", help="fit a linear ranker on labelled nodes")
    tr.add_argument("--data", nargs="+", required=True, help="label folders")
    tr.add_argument("--out", required=True, help="the ranker's JSON file")
    tr.add_argument("--l2", type=float, default=1e-3, help="weight of the squared weights")
    tr.add_argument("--validation", type=float, default=0.2, help="share of instances held out")
    pk = sub.add_parser("picks", help="what ICBS's rule, rankers and the oracle split on at labelled nodes")
    pk.add_argument("--data", nargs="+", required=True, help="label folders")
    pk.add_argument("--ranker", nargs="+", required=True, help="rankers' JSON files")
    pk.add_argument("--held-out", type=float, default=0.0, help="only the last share of instances (default: all)")
    pk.add_argument("--json", help="write the result here too")
    return p.parse_args(argv)


@main_guard(resumable=True)
def main(argv=None) -> int:
    a = parse(argv)
    return {"label": cmd_label, "train": cmd_train, "picks": cmd_picks}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
