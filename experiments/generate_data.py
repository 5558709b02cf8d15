"""Generate training data from CBS search trees.

    python -m experiments.generate_data --env maze --instances 2700 --agents 2 10 --seed 0
        --time-limit 60 --out DIR [--node-limit N] [--workers K | --scheduler ADDR] [--resume] [--preset P]

Instance i uses the seed derived from (seed, i) and an agent count drawn uniformly from
[MIN, MAX]. CBS (the ``icbs`` preset unless ``--preset`` or an option flag says otherwise: the
trees, hence the data, differ; the manifest records the options in full) runs with the time
limit (and node limit, which unlike the time limit does not depend on the machine's speed: use
it when the dataset must be reproducible bit for bit). An instance CBS does not solve gives no
samples and a ``.skip.json`` marker (with the limits it
ran under). ``--resume`` with a larger ``--time-limit`` (or ``--node-limit``) runs the instances
stopped by the smaller one again: the search is deterministic, so an instance solved within
the smaller limit has the same tree within the larger one, and the dataset is the one the
larger limit gives; the manifest records it. A smaller limit is refused.

``--focal PSI [--focal-runs K]``: the trees of focal CBS at w = inf guided by a hand-made psi
instead (of K seeded searches, a solved one with the fewest expansions), so that the positives are
the chain a depth-first search should have followed rather than the one optimal CBS follows (on
the Box data, CBS's positive sibling is the cheaper one in 87% of sibling pairs, which at w = inf,
where cost is free, is not what reaches a solution soonest). ``--focal-checkpoint CKPT`` adds one
more search per instance, guided by the learned psi = (-depth, phi) of CKPT: labels on the
learned heuristic's own trees where it is the fastest (one round of imitation on its own
visits, as in DAgger), the hand-made searches' elsewhere.

``--bounded ecbs|eecbs --w W``: the trees of ECBS or EECBS at bound W instead (their own FOCAL
order, the ``ecbs`` preset unless a flag says otherwise): labels for a learned order of their
FOCAL list. ``--labels focal`` (the default): one group per selection from FOCAL at which FOCAL
held the chain to the solution's node, that node against up to ``--focal-negatives`` of the others
FOCAL held then (``jgt.dataset.focal_samples_from_tree``; at most ``--focal-groups`` groups an
instance); ``--labels chain``: the chain against the children left beside it, as for CBS trees.
``--bounded-checkpoint CKPT`` adds one more search guided by CKPT's phi as that order, and the one
with fewer expansions labels (DAgger); on ties ECBS's own order labels, or with ``--bounded-ties
learned`` the learned one (the learned search's own states wherever it does as well).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from experiments.cli import (
    AGENTS,
    INSTANCES,
    NODE_LIMIT,
    VERTICES,
    WORKERS,
    Parser,
    check_output_dir,
    lock_output,
    main_guard,
    seed_int,
    time_limit,
)
from experiments.runner import map_tasks
from experiments.runs import task_seed
from jgt.dataset import (
    done_indices,
    focal_samples_from_tree,
    limit_value,
    retry_indices,
    samples_from_tree,
    shard_name,
    write_manifest,
    write_shard,
    write_skip,
)
from search.environments import ENV_NAMES
from search.errors import InputError
from search.instance import read_json


def make_tasks(cfg: dict, skip: set[int]) -> list[dict]:
    out = []
    for i in range(cfg["instances"]):
        if i in skip:
            continue
        s = task_seed(cfg["seed"], i)
        m = int(np.random.default_rng(s).integers(cfg["agents"][0], cfg["agents"][1] + 1))
        out.append({**cfg, "index": i, "instance_seed": s, "num_agents": m})
    return out


def generate_one(task: dict) -> dict:
    """Worker: one instance, one CBS run, one shard (or skip marker). Module-level: it pickles."""
    from search.cbs import ConflictBasedSearch
    from search.instance import random_instance

    t0 = time.perf_counter()
    inst = random_instance(task["env"], task["num_agents"], task["instance_seed"], task["vertices"])
    from search.options import CBSOptions

    options = CBSOptions.from_json(task["cbs_options"])
    kw = dict(record_tree=True, time_limit=task["time_limit"], node_limit=task["node_limit"], options=options)
    if task.get("bounded"):
        r, labelled_by = bounded_tree(
            inst, task["bounded"], task["w"], kw, task.get("bounded_checkpoint_path"), task.get("bounded_ties", "own")
        )
    elif task.get("focal"):
        r = focal_tree(inst, task["focal"], task.get("focal_runs", 1), kw, task.get("focal_checkpoint_path"))
    else:
        r = ConflictBasedSearch(inst, **kw).solve()
    meta = {
        "index": task["index"],
        "env": task["env"],
        "agents": task["num_agents"],
        "seed": task["instance_seed"],
        "conflict_model": inst.conflict_model,
        "lower_bound": r.lower_bound,
        "status": r.status,
        "nodes_generated": r.stats.nodes_generated,
        "flowtime": r.flowtime,
        "nodes_expanded": r.stats.nodes_expanded,
    }
    if task.get("bounded"):
        meta["labelled_by"] = labelled_by
    if r.status != "solved":  # the marker records the limits that stopped it (for a retry)
        meta = {**meta, "time_limit": task["time_limit"], "node_limit": task["node_limit"]}
        write_skip(task["out"], task["index"], meta)
        return {**meta, "samples": 0, "time_s": time.perf_counter() - t0}
    if task.get("bounded") and task.get("labels", "chain") == "focal":
        samples = focal_samples_from_tree(
            r.tree, task["focal_negatives"], task["focal_groups"], seed=task["instance_seed"]
        )
    else:
        samples = samples_from_tree(r.tree)
    write_shard(task["out"], task["index"], inst, samples, meta)
    stale = os.path.join(task["out"], shard_name(task["index"]) + ".skip.json")
    if os.path.exists(stale):  # solved on a retry with a larger limit
        os.remove(stale)
    return {**meta, "samples": int(len(samples["positive"])), "time_s": time.perf_counter() - t0}


def focal_tree(inst, psi: str, runs: int, kw: dict, checkpoint: str | None = None):
    """The recorded tree of focal CBS (w = inf) with hand-made ``psi``: of ``runs`` searches
    (seeds 0, 1, ...: they differ where psi breaks ties at random), and with ``checkpoint`` one
    more guided by its learned (-depth, phi), a solved one that expanded the fewest nodes (the
    first such), else the last. Its chain to the solution labels the siblings that search should
    have preferred, rather than those optimal CBS prefers."""
    import math

    from search.cbs import ConflictBasedSearch
    from search.heuristics import make_heuristic

    guides = [(make_heuristic(psi), seed) for seed in range(runs)]
    if checkpoint is not None:
        from jgt.heuristic import cached_heuristic

        guides.append((cached_heuristic(checkpoint), 0))
    best = r = None
    for h, seed in guides:
        r = ConflictBasedSearch(inst, w=math.inf, psi=h, seed=seed, **kw).solve()
        if r.status == "solved" and (best is None or r.stats.nodes_expanded < best.stats.nodes_expanded):
            best = r
    return best or r


def bounded_tree(inst, planner: str, w: float, kw: dict, checkpoint: str | None = None, ties: str = "own"):
    """``(result, guide)``: the recorded tree of ECBS or EECBS at bound ``w``; with ``checkpoint``
    also the tree of the same search with the learned phi of CKPT ordering FOCAL, and of the two
    a solved one with fewer expansions (on ties the one ``ties`` names), else the last. ``guide``
    names the order whose tree it is (``"own"`` or ``"learned"``; shards record it as
    ``labelled_by``)."""
    from search.ecbs import ECBS, EECBS

    cls = ECBS if planner == "ecbs" else EECBS
    guides: list = [("own", None)]
    if checkpoint is not None:
        from jgt.heuristic import cached_heuristic

        guides.append(("learned", cached_heuristic(checkpoint, "phi")))
    best = r = None
    name = by = "own"
    for name, h in guides:
        r = cls(inst, w=w, psi=h, **kw).solve()
        if r.status != "solved":
            continue
        n = r.stats.nodes_expanded
        if best is None or n < best.stats.nodes_expanded or (n == best.stats.nodes_expanded and name == ties):
            best, by = r, name
    return (best, by) if best is not None else (r, name)


def parse(argv):
    p = Parser(prog="python -m experiments.generate_data", description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=ENV_NAMES, required=True, help="environment")
    p.add_argument(
        "--instances", type=INSTANCES, required=True, help="instances to generate (indices 0..N-1; at most 100000)"
    )
    p.add_argument(
        "--agents",
        type=AGENTS,
        nargs=2,
        metavar=("MIN", "MAX"),
        required=True,
        help="agent count drawn uniformly from [MIN, MAX] per instance",
    )
    p.add_argument("--seed", type=seed_int, default=0, help="seed of the instances")
    p.add_argument("--time-limit", type=time_limit, default=60.0, help="seconds of CBS per instance")
    p.add_argument(
        "--node-limit",
        type=NODE_LIMIT,
        help="CT nodes per instance at most (default: no limit; reproducible bit for bit)",
    )
    p.add_argument("--vertices", type=VERTICES, default=1000, help="roadmap vertices")
    p.add_argument("--out", required=True, help="dataset folder")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=WORKERS, default=1, help="local worker processes")
    g.add_argument("--scheduler", help="a Dask scheduler address (tcp://HOST:PORT) instead of local workers")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the dataset in --out (the same settings; larger limits retry the unsolved)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    from search.options import add_flags

    add_flags(p, ("cbs", "focal"))  # the trees' CBS; default preset: DATA_PRESET
    g = p.add_argument_group("trees of focal CBS instead of optimal CBS")
    g.add_argument(
        "--focal",
        choices=("depth-conflicts", "depth-random", "conflicts"),
        help="label with the tree of focal CBS (w = inf) guided by this hand-made psi",
    )
    g.add_argument(
        "--focal-runs", type=int, default=1, help="focal searches per instance (seeds 0..K-1); the fewest expansions"
    )
    g.add_argument(
        "--focal-checkpoint",
        metavar="CKPT",
        help="one more focal search per instance, guided by this learned model's (-depth, phi)",
    )
    g = p.add_argument_group("trees of ECBS or EECBS instead of optimal CBS")
    g.add_argument("--bounded", choices=("ecbs", "eecbs"), help="label with the tree of this bounded search")
    g.add_argument("--w", type=float, help="its suboptimality bound (a number >= 1)")
    g.add_argument(
        "--bounded-checkpoint",
        metavar="CKPT",
        help="one more search per instance, its FOCAL list ordered by this learned model's phi",
    )
    g.add_argument(
        "--bounded-ties",
        choices=("own", "learned"),
        help="with --bounded-checkpoint: whose tree labels when both expand as many nodes (default own)",
    )
    g.add_argument(
        "--labels",
        choices=("focal", "chain"),
        help="focal (default): the chain's node against the rest of FOCAL at each selection; chain: its siblings",
    )
    g.add_argument("--focal-negatives", type=int, default=15, help="--labels focal: negatives per group at most")
    g.add_argument("--focal-groups", type=int, default=64, help="--labels focal: groups per instance at most")
    a = p.parse_args(argv)
    if a.labels is not None and a.bounded is None:
        p.error("--labels needs --bounded")
    a.labels = a.labels or "focal"
    if a.focal_negatives < 1 or a.focal_groups < 1:
        p.error("--focal-negatives and --focal-groups must be at least 1")
    if a.bounded is not None:
        if a.focal is not None:
            p.error("--bounded and --focal are two kinds of tree: give one")
        if a.w is None or not 1 <= a.w < float("inf"):
            p.error("--bounded needs --w, a finite bound >= 1")
    elif a.w is not None or a.bounded_checkpoint is not None:
        p.error("--w and --bounded-checkpoint need --bounded")
    if a.bounded_ties is not None and a.bounded_checkpoint is None:
        p.error("--bounded-ties needs --bounded-checkpoint")
    if a.instances < 1:
        p.error("--instances must be at least 1")
    if not 1 <= a.agents[0] <= a.agents[1]:
        p.error("--agents needs 1 <= MIN <= MAX")
    if a.time_limit <= 0 or (a.node_limit is not None and a.node_limit < 1):
        p.error("--time-limit and --node-limit must be positive")
    if a.focal_runs < 1 or (a.focal_runs > 1 and a.focal is None):
        p.error("--focal-runs must be at least 1, and more than 1 only with --focal")
    if a.focal_checkpoint is not None and a.focal is None:
        p.error("--focal-checkpoint needs --focal")
    return a


def _checkpoint_ref(ckpt: str, out: str) -> str:
    from jgt.train import checkpoint_ref

    return checkpoint_ref(ckpt, out)


# the CBS of the training data's trees unless --preset or a flag says otherwise: every shipped
# dataset and model was made with it (a manifest records the options in full)
DATA_PRESET = "icbs"


def config_of(a) -> dict:
    from search.options import from_flags

    if a.bounded:
        options = from_flags(a, a.bounded)
    else:
        options = from_flags(a, "focal" if a.focal else "cbs", default=DATA_PRESET)
    return {
        "env": a.env,
        "instances": a.instances,
        "agents": list(a.agents),
        "seed": a.seed,
        "time_limit": a.time_limit,
        "node_limit": a.node_limit,
        "vertices": a.vertices,
        "cbs_options": options.to_json(),
        # recorded only when used, so that manifests written before the option stay comparable
        **({"focal": a.focal, "focal_runs": a.focal_runs} if a.focal else {}),
        **({"focal_checkpoint": _checkpoint_ref(a.focal_checkpoint, a.out)} if a.focal_checkpoint else {}),
        **({"bounded": a.bounded, "w": a.w, "labels": a.labels} if a.bounded else {}),
        **(
            {"focal_negatives": a.focal_negatives, "focal_groups": a.focal_groups}
            if a.bounded and a.labels == "focal"
            else {}
        ),
        **({"bounded_checkpoint": _checkpoint_ref(a.bounded_checkpoint, a.out)} if a.bounded_checkpoint else {}),
        **({"bounded_ties": a.bounded_ties} if a.bounded_ties else {}),
    }


def _comparable(cfg: dict) -> dict:
    """A configuration for the --resume check: every CBS option spelled out (manifests written
    before options were recorded in full hold only those switched off)."""
    from search.options import CBSOptions

    out = {k: v for k, v in cfg.items() if k not in ("instances", "time_limit", "node_limit")}
    if isinstance(out.get("cbs_options"), dict):
        out["cbs_options"] = CBSOptions.from_json(out["cbs_options"]).to_json()
    if "bounded" in out:  # written before --labels: the chain's labels
        out.setdefault("labels", "chain")
    return out


@main_guard(resumable=True)
def main(argv=None) -> int:
    a = parse(argv)
    cfg = config_of(a)
    out = a.out
    check_output_dir(out, "--out")
    existing = os.path.isdir(out) and bool(os.listdir(out))
    if existing and not a.resume:
        raise InputError("--out", f"{out} is not empty; pass --resume to continue it")
    old_limits: dict = {}  # the limits of the run being resumed
    if existing:
        man_path = os.path.join(out, "manifest.json")
        if not os.path.exists(man_path):
            raise InputError("--resume", f"{out} holds no manifest.json: not a dataset folder (give another --out)")
        old = read_json(man_path)
        old = old.get("config", {}) if isinstance(old, dict) else None
        if not isinstance(old, dict):
            raise InputError("--resume", f"{man_path}: not a dataset manifest")
        if old and _comparable(old) != _comparable(cfg):
            was, now = _comparable(old), _comparable(cfg)
            differ = [
                f"{k} {was.get(k)!r} -> {now.get(k)!r}" for k in sorted(set(was) | set(now)) if was.get(k) != now.get(k)
            ]
            raise InputError("--resume", f"{man_path} was made with other settings: {'; '.join(differ)}")
        for k in ("time_limit", "node_limit"):
            if old and limit_value(cfg[k]) < limit_value(old.get(k)):
                raise InputError(
                    "--resume", f"--{k.replace('_', '-')} below the {old.get(k)} of {man_path}; only a larger one"
                )
        old_limits = old
    lock_output(out)  # one writer per folder (created here)
    retry = retry_indices(out, cfg["time_limit"], cfg["node_limit"], old_limits) if existing else set()
    write_manifest(out, cfg)  # the configuration is on disk before any work starts
    extra: dict = {"out": out}
    for flag in ("focal_checkpoint", "bounded_checkpoint"):
        path = getattr(a, flag)
        if path is not None:  # a missing or corrupt checkpoint fails here, before any work
            from jgt.heuristic import load_heuristic

            load_heuristic(path)
            extra[flag + "_path"] = os.path.abspath(path) if os.path.isdir(path) else path
    tasks = make_tasks({**cfg, **extra}, done_indices(out) - retry)
    t0 = time.perf_counter()
    solved = samples = 0
    try:
        for r in map_tasks(
            generate_one,
            tasks,
            workers=a.workers,
            scheduler=a.scheduler,
            progress=not a.quiet,
            desc=f"{a.env} instances",
        ):
            solved += r["status"] == "solved"
            samples += r["samples"]
    finally:  # interrupted too: the manifest counts what is on disk
        man = write_manifest(out, cfg)
    dt = time.perf_counter() - t0
    print(
        f"{len(tasks)} instances in {dt:.1f} s ({solved} solved, {samples} samples); dataset now "
        f"{man['counts']['instances']} instances, {man['counts']['samples']} samples"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
