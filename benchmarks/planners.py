"""Planner benchmark: the CBS improvements one by one, every planner side by side, MovingAI grids.

    python -m benchmarks.planners [--json OUT.json] [--sections parts planners movingai maze12
        lowlevel ecbs splits hybrid timeouts long memory] [--seeds 3] [--time-limit 20] [--maps 20]
        [--maze12-variants V ...] [--sweep DIR --sweep-agents 12] [--long-seeds 5 8 --long-limit 600]
        [--workers 2]

Sections (seeded instances; every returned solution is validated; each run on one core):

- ``parts``: CBS on Maze 8/12/16 and Box 4/6 with the improvements switched on in turn
  (none = the paper's CBS, + CAT, + prioritisation, + bypass, + disjoint splitting = all), then
  focal CBS (w = 1.1) without and with them, and ECBS (w = 1.1) without and with disjoint
  splitting: success, CT nodes expanded, time, and the share of
  time spent computing conflict rows and tables.
- ``planners``: every planner on the same settings (CBS, focal w = inf and 1.1, ECBS, EECBS, PP,
  ORCA): success, flowtime, time, nodes and low-level expansions per second.
- ``movingai``: random 32 x 32 grids with 20% blocked cells written in MovingAI format by a
  seeded generator (``search.generators``), graph conflicts, 60 s: CBS at 10/20/30 agents,
  EECBS (w = 1.1) at 30/50 agents.
- ``maze12``: CBS on Maze 12 seeds 0-9 with a 60 s limit, without and with the WDG heuristic,
  target reasoning, and biclique or hybrid splitting (``MAZE12_VARIANTS``; ``--maze12-variants``
  picks some), and per seed the root's bound, the bound each CBS proved and the flowtime focal
  CBS (w = inf) found.
- ``timeouts``: the CBS runs of a sweep (``--sweep DIR``, at ``--sweep-agents``) that timed out
  (or all of them, ``--sweep-runs all``), rerun from their run files' instance recipes with the
  WDG heuristic, alone and with target reasoning (``--variants``; ``default`` reruns the sweep's
  CBS beside them, ``wdg-noreuse`` and ``wdg+paircat`` switch off what makes WDG's two-agent
  searches cheap), at the sweep's limit: the bound each proves beside the sweep's own.
- ``long``: CBS with WDG and target reasoning on the Maze 12 seeds ``--long-seeds`` (the ones
  ``maze12`` leaves unsolved) with a longer limit, ``--long-limit`` (600 s): would a faster CBS
  of the same kind solve them, and where does the bound stand then.
- ``lowlevel``: CBS (all improvements) on Maze 12/16 and Box 6, seeds 0-9: the exact
  lexicographic space-time A* low level (``astar``, the earlier default) against SIPP with the
  bounded fewest-conflicts search (``sipp``, the default), and SIPP with the WDG heuristic or
  with target reasoning.
- ``ecbs``: ECBS and EECBS (w = 1.1) on Maze 16/22 and Box 4/6/8, seeds 0-4, with the standard
  split and with disjoint splitting (the default).
- ``splits``: CBS on Maze 12/16 and Box 5/6, seeds 0-7, with disjoint splitting (the default),
  with biclique splitting, each with and without target reasoning, and the hybrid (disjoint,
  biclique for a pair split on often).
- ``hybrid``: CBS on the first 40 instances of the Box training-data distribution (1-5 agents,
  ``generate_data --seed 0``): disjoint splitting, the hybrid with a pair's splits counted in the
  whole search or on the node's branch, and biclique splitting.

Memory per constraint-tree node is measured with tracemalloc on CBS trees.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import tracemalloc

import numpy as np

from benchmarks.common import IMPROVEMENTS, legacy_options, machine, shortest_lengths, table, write_json
from experiments.cli import Parser, main_guard
from search.cbs import ConflictBasedSearch

SETTINGS = [("maze", 8), ("maze", 12), ("maze", 16), ("box", 4), ("box", 6)]
# improvements switched on in turn: none (the paper's CBS), then one more at a time
CUMULATIVE = [("none", {})] + [("+" + k, {x: True for x in IMPROVEMENTS[: i + 1]}) for i, k in enumerate(IMPROVEMENTS)]
PLANNERS = [
    ("cbs", None),
    ("focal", math.inf),
    ("focal", 1.1),
    ("ecbs", 1.1),
    ("eecbs", 1.1),
    ("pp", None),
    ("orca", None),
]


def _options(on: dict) -> dict:
    return {k: on.get(k, False) for k in IMPROVEMENTS}


def run_task(task: dict) -> dict:
    """One planner run (module-level, so that it pickles to a worker)."""
    from search.formats import load_movingai
    from search.generators import write_random_grid
    from search.instance import random_instance
    from search.planners import plan
    from search.validate import validate

    _warm()
    if task["kind"] == "movingai":
        with tempfile.TemporaryDirectory() as d:
            mp, sc = write_random_grid(d, 32, 32, 0.2, task["agents"], task["seed"])
            inst = load_movingai(mp, sc, task["agents"])
    elif task["kind"] == "sweep":  # a sweep run's instance, rebuilt from its recipe
        inst = random_instance(task["env"], task["agents"], task["instance_seed"], task["vertices"])
    elif task["kind"] == "data":  # instance ``seed`` of the training-data distribution
        from experiments.runs import task_seed

        s = task_seed(0, task["seed"])
        inst = random_instance(task["env"], int(np.random.default_rng(s).integers(1, task["agents"] + 1)), s)
    else:
        inst = random_instance(task["env"], task["agents"], task["seed"])
    opts = legacy_options(task["planner"], task["options"])
    if task.get("low_level"):
        opts = opts.replace(low_level=task["low_level"])
    r = plan(inst, task["planner"], w=task["w"], time_limit=task["time_limit"], seed=task["seed"], options=opts)
    if r.paths is not None:
        rep = validate(inst, r.paths)
        assert rep.ok and rep.flowtime == r.flowtime, (task, rep.errors[:1])
    return {
        **{k: v for k, v in task.items() if k != "options"},
        "options": task["options"],
        "w": None if task["w"] is None else ("inf" if task["w"] == math.inf else task["w"]),
        "status": r.status,
        "flowtime": r.flowtime,
        "lower_bound": r.lower_bound,
        # the bound of the root (each agent's shortest path alone): the gap CBS had to close
        "root_lower_bound": sum(shortest_lengths(inst)),
        "stats": r.stats.to_json(),
    }


_WARM = False


def _warm():
    """Compile the conflict kernels once per process, before any timed run."""
    global _WARM
    if not _WARM:
        from search.instance import random_instance
        from search.planners import plan

        for env in ("maze", "box"):
            for m in (3, 12, 20):
                plan(random_instance(env, m, 0), "cbs", time_limit=2, node_limit=3, options="icbs")
        _WARM = True


def _task(section: str, label: str, env: str, m: int, seed: int, options: dict, planner: str = "cbs", w=None) -> dict:
    """One run of a section (optimal CBS unless ``planner`` says otherwise)."""
    return {
        "section": section,
        "label": label,
        "env": env,
        "agents": m,
        "seed": seed,
        "planner": planner,
        "w": w,
        "options": options,
    }


def tasks_for(
    sections,
    seeds,
    time_limit,
    maps,
    sweep=None,
    sweep_agents=12,
    sweep_runs="timeouts",
    variants=None,
    long_seeds=(5, 8),
    long_limit=600.0,
    maze12_variants=None,
) -> list[dict]:
    out = []
    base = {"kind": "roadmap", "time_limit": time_limit}
    if "parts" in sections:
        for env, m in SETTINGS:
            runs = [(label, "cbs", None, on) for label, on in CUMULATIVE]
            runs += [
                (label, "focal", 1.1, on) for label, on in (("none", {}), ("all", dict.fromkeys(IMPROVEMENTS, True)))
            ]
            # ECBS takes disjoint splitting only (its focal low level stands in for the CAT)
            runs += [(label, "ecbs", 1.1, {"disjoint": dj}) for label, dj in (("none", False), ("+disjoint", True))]
            for label, planner, w, on in runs:
                opts = on if planner == "ecbs" else _options(on)
                for s in range(seeds):
                    out.append({**base, **_task("parts", label, env, m, s, opts, planner, w)})
    if "planners" in sections:
        for env, m in SETTINGS:
            for planner, w in PLANNERS:
                for s in range(seeds):
                    out.append({**base, **_task("planners", planner, env, m, s, {}, planner, w)})
    if "movingai" in sections:
        for planner, w, counts in (("cbs", None, (10, 20, 30)), ("eecbs", 1.1, (30, 50))):
            for m in counts:
                for s in range(maps):
                    task = _task("movingai", planner, "random-32-32-20", m, s, {}, planner, w)
                    out.append({"kind": "movingai", "time_limit": 60.0, **task})
    if "maze12" in sections:
        for s in range(max(seeds, 10)):
            for label in maze12_variants or MAZE12_VARIANTS:
                planner, w, opts = MAZE12_VARIANTS[label]
                out.append(
                    {"kind": "roadmap", "time_limit": 60.0, **_task("maze12", label, "maze", 12, s, opts, planner, w)}
                )
    if "timeouts" in sections:
        out += timeout_tasks(sweep, sweep_agents, sweep_runs, variants)
    if "long" in sections:
        for s in long_seeds:
            task = _task("long", "cbs+wdg+target", "maze", 12, s, MAZE12_VARIANTS["cbs+wdg+target"][2])
            out.append({"kind": "roadmap", "time_limit": long_limit, **task})
    if "lowlevel" in sections:
        for env, m in (("maze", 12), ("maze", 16), ("box", 6)):
            for label, low, opts in LOW_LEVEL_VARIANTS:
                for s in range(max(seeds, 10)):
                    out.append({**base, **_task("lowlevel", label, env, m, s, opts), "low_level": low})
    if "ecbs" in sections:
        for env, m in ECBS_SETTINGS:
            for planner in ("ecbs", "eecbs"):
                for label, dj in (("standard", False), ("disjoint", True)):
                    for s in range(max(seeds, 5)):
                        task = _task("ecbs", label, env, m, s, {"disjoint": dj}, planner, 1.1)
                        out.append({**base, **task})
    if "splits" in sections:
        for env, m in SPLIT_SETTINGS:
            for label, opts in SPLIT_VARIANTS:
                for s in range(max(seeds, 8)):
                    out.append({**base, **_task("splits", label, env, m, s, opts)})
    if "hybrid" in sections:
        for label, opts in HYBRID_VARIANTS:
            for s in range(max(seeds, 40)):
                task = _task("hybrid", label, "box", 5, s, opts)
                out.append({**base, **task, "kind": "data"})
    for k, t in enumerate(out):
        t["index"] = k
    return out


STRONGEST = {"wdg": True, "target": True, "adaptive": True, "deeper": True, "core": "compiled"}

# the maze12 section's runs: (planner, w, options); focal CBS gives an upper bound beside CBS's
# proven lower bound, the gap a timeout leaves open
MAZE12_VARIANTS = {
    "cbs": ("cbs", None, {}),
    "cbs+wdg": ("cbs", None, {"wdg": True}),
    "cbs+wdg+target": ("cbs", None, {"wdg": True, "target": True}),
    "cbs+wdg+target+biclique": ("cbs", None, {"wdg": True, "target": True, "biclique": True}),
    "cbs+wdg+target+hybrid": ("cbs", None, {"wdg": True, "target": True, "hybrid": True}),
    # the same searches without the cache of SIPP's answers (what it saves; same trees)
    "cbs+wdg+target-nocache": ("cbs", None, {"wdg": True, "target": True, "sipp_cache": False}),
    "cbs+wdg+target+biclique-nocache": (
        "cbs",
        None,
        {"wdg": True, "target": True, "biclique": True, "sipp_cache": False},
    ),
    "cbs+wdg+target+adaptive": ("cbs", None, {"wdg": True, "target": True, "adaptive": True}),
    "cbs+wdg+target+deeper": ("cbs", None, {"wdg": True, "target": True, "deeper": True}),
    "cbs+wdg+target+adaptive+deeper": (
        "cbs",
        None,
        {"wdg": True, "target": True, "adaptive": True, "deeper": True},
    ),
    "(-depth, conflicts)": ("focal", math.inf, {}),
    # the strongest preset on the compiled core, and with meta-agents merged after 1 or 3 splits
    **{
        f"strongest{tag}": ("cbs", None, {**STRONGEST, **extra})
        for tag, extra in (("", {}), ("+merge1", {"merge": 1}), ("+merge3", {"merge": 3}))
    },
}

# the "CBS parts" column of the summary for the maze12 section's CBS variants: every default
# improvement, then what each adds
PARTS_SHOWN = {
    label: " + ".join(
        ["all"]
        + [k.upper() if k == "wdg" else k for k, on in opts.items() if on is True]
        + ([f"merge {opts['merge']}"] if opts.get("merge") else [])
    )
    + ("" if opts.get("sipp_cache", True) else ", no SIPP cache")
    + (", compiled core" if opts.get("core") == "compiled" else "")
    for label, (planner, _, opts) in MAZE12_VARIANTS.items()
    if planner == "cbs" and opts
}

# the timeouts section's variants: the default, every CBS variant of the maze12 section (the
# same options, named without "cbs+"), and two that only this section runs
TIMEOUT_VARIANTS = {
    "default": {},
    **{
        label.removeprefix("cbs+"): opts
        for label, (planner, _, opts) in MAZE12_VARIANTS.items()
        if planner == "cbs" and opts
    },
    # WDG answering no pair from an ancestor's optimal pair of paths (what that reuse saves), and
    # WDG whose two-agent searches break ties by conflicts (what leaving it out saves)
    "wdg-noreuse": {"wdg": True, "wdg_reuse": False},
    "wdg+paircat": {"wdg": True, "wdg_pair_cat": True},
    # the strongest preset on the compiled core, with meta-agents merged after B splits
    **{f"strongest+merge{b}": {**STRONGEST, "merge": b} for b in (5, 10)},
    # and with a conflict ranker (search.selection) in place of ICBS's rule, as trained by
    # python -m experiments.conflict_ranker train --out experiments/results/conflict-ranker/ENV.json
    **{
        f"strongest+ranker-{env}": {**STRONGEST, "conflict_ranker": f"experiments/results/conflict-ranker/{env}.json"}
        for env in ("maze", "maze-dagger", "maze-f", "box-f", "both-f")
    },
    # and the oracles the rankers imitate, as the selector itself (each conflict's children built;
    # scored by their cost, or by their lower bound f with WDG's h)
    "strongest+oracle": {**STRONGEST, "conflict_ranker": "oracle"},
    "strongest+oracle-f": {**STRONGEST, "conflict_ranker": "oracle-f"},
}


def timeout_tasks(sweep: str | None, agents: int, runs_kind: str = "timeouts", variants=None) -> list[dict]:
    """The ``timeouts`` section: CBS variants on a sweep's CBS timeouts at ``agents`` (or, with
    ``runs_kind="all"``, on every instance its CBS ran there)."""
    from experiments.runs import instance_recipe, load_runs, optimal_spec
    from search.errors import InputError

    if not sweep:
        raise InputError("--sweep", "the timeouts section needs a sweep folder")
    cfg, runs = load_runs(sweep)
    # the sweep's CBS runs (``cbs:icbs`` in the sweeps run before the strongest preset)
    spec = next((s for s in cfg["planners"] if optimal_spec(s)), None)
    if spec is None:
        raise InputError("--sweep", f"{sweep}: no CBS runs there")
    out = []
    for run in sorted(runs, key=lambda r: r["k"]):
        if run["spec"] != spec or run["agents"] != agents or (runs_kind == "timeouts" and run["status"] != "timeout"):
            continue
        env, m, seed, vertices = instance_recipe(run, cfg)
        for label in variants or ("wdg", "wdg+target"):
            task = _task("timeouts", label, env, m, int(run["k"]), dict(TIMEOUT_VARIANTS[label]))
            task.update(
                kind="sweep",
                time_limit=float(cfg["time_limit"]),
                instance_seed=seed,
                vertices=vertices,
                sweep_status=run["status"],
                # older run files hold neither
                sweep_lower_bound=run.get("lower_bound"),
                sweep_nodes=(run.get("stats") or {}).get("nodes_expanded"),
            )
            out.append(task)
    if not out:
        raise InputError("--sweep-agents", f"no CBS timeouts at {agents} agents in {sweep}")
    return out


# the Box training-data distribution (1-5 agents; instance k of ``generate_data --seed 0``)
HYBRID_VARIANTS = [
    ("disjoint", {}),
    ("hybrid (pair split 8 times on the branch)", {"hybrid": True}),
    ("biclique", {"biclique": True}),
]


SPLIT_SETTINGS = [("maze", 12), ("maze", 16), ("box", 5), ("box", 6)]
SPLIT_VARIANTS = [
    ("disjoint", {}),
    ("disjoint+target", {"target": True}),
    ("biclique", {"biclique": True}),
    ("biclique+target", {"biclique": True, "target": True}),
    ("hybrid", {"hybrid": True}),
]


ECBS_SETTINGS = [("maze", 16), ("maze", 22), ("box", 4), ("box", 6), ("box", 8)]

LOW_LEVEL_VARIANTS = [
    ("astar", "astar", {}),
    ("sipp", "sipp", {}),
    ("sipp+wdg", "sipp", {"wdg": True}),
    ("sipp+target", "sipp", {"target": True}),
]


def summarise(runs: list[dict]) -> dict:
    st = [r["stats"] for r in runs]
    ok = [r for r in runs if r["status"] == "solved"]
    total = sum(s["time_s"] for s in st)
    t_ll = sum(s["time_low_level_s"] for s in st)
    return {
        "runs": len(runs),
        "success": len(ok) / len(runs),
        "flowtime_mean": float(np.mean([r["flowtime"] for r in ok])) if ok else None,
        "nodes_mean": float(np.mean([s["nodes_expanded"] for s in st])),
        "nodes_median": float(np.median([s["nodes_expanded"] for s in st])),
        "time_s_mean": float(np.mean([s["time_s"] for s in st])),
        "time_s_median": float(np.median([s["time_s"] for s in st])),
        "conflict_share": sum(s["time_conflicts_s"] for s in st) / total if total > 0 else None,
        "low_level_share": t_ll / total if total > 0 else None,
        "hl_nodes_per_s": sum(s["nodes_expanded"] for s in st) / max(total, 1e-9),
        "ll_expansions_per_s": sum(s["low_level_expansions"] for s in st) / t_ll if t_ll > 0 else None,
    }


def grouped(results, section):
    keys = []
    for r in results:
        if r["section"] == section:
            k = (r["env"], r["agents"], r["planner"], r["w"], r["label"])
            if k not in keys:
                keys.append(k)
    return [
        (
            k,
            summarise(
                [
                    r
                    for r in results
                    if r["section"] == section and (r["env"], r["agents"], r["planner"], r["w"], r["label"]) == k
                ]
            ),
        )
        for k in keys
    ]


def fmt(x, spec=".2f"):
    return "-" if x is None else format(x, spec)


def _brief(r: dict) -> str:
    """status, CT nodes, proven bound of one run."""
    return f"{r['status']}, {r['stats']['nodes_expanded']}, {fmt(r['lower_bound'], '.0f')}"


def node_memory(env: str, m: int, seed: int, node_limit: int, options: dict):
    """Memory held after a search (tree, caches), per constraint-tree node, on a tree grown to
    ``node_limit`` nodes: the per-search caches (distance tables, MDDs, move-pair results) are
    bounded by the instance, so only large trees show the cost per node."""
    from search.instance import random_instance

    inst = random_instance(env, m, seed)
    opts = legacy_options("cbs", options)
    s = ConflictBasedSearch(inst, record_tree=True, time_limit=300, node_limit=node_limit, options=opts)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    r = s.solve()
    held = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    nodes = s.nodes
    steps = np.mean([len(n.path) for n in nodes if n.path is not None]) if len(nodes) > 1 else 0.0
    return {
        "env": env,
        "agents": m,
        "seed": seed,
        "options": options,
        "nodes": len(nodes),
        "bytes_per_node": held / max(len(nodes), 1),
        "mean_replanned_path_steps": float(steps),
        "status": r.status,
    }


@main_guard
def main(argv=None) -> int:
    from experiments.runner import map_tasks

    ap = Parser(prog="python -m benchmarks.planners")
    ap.add_argument("--json")
    ap.add_argument(
        "--sections",
        nargs="+",
        default=["parts", "planners", "movingai", "maze12"],
        choices=[
            "parts",
            "planners",
            "movingai",
            "maze12",
            "lowlevel",
            "ecbs",
            "splits",
            "hybrid",
            "timeouts",
            "long",
            "memory",
        ],
    )
    ap.add_argument("--sweep", help="the sweep folder of the timeouts section")
    ap.add_argument("--sweep-agents", type=int, default=12)
    ap.add_argument("--sweep-runs", choices=["timeouts", "all"], default="timeouts")
    ap.add_argument("--variants", nargs="+", choices=sorted(TIMEOUT_VARIANTS), help="of the timeouts section")
    ap.add_argument(
        "--maze12-variants", nargs="+", choices=list(MAZE12_VARIANTS), help="of the maze12 section (default: all)"
    )
    ap.add_argument("--long-seeds", type=int, nargs="+", default=[5, 8], help="of the long section")
    ap.add_argument("--long-limit", type=float, default=600.0, help="of the long section, s")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=20.0)
    ap.add_argument("--maps", type=int, default=20)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    a = ap.parse_args(argv)
    tasks = tasks_for(
        a.sections,
        a.seeds,
        a.time_limit,
        a.maps,
        a.sweep,
        a.sweep_agents,
        a.sweep_runs,
        a.variants,
        a.long_seeds,
        a.long_limit,
        a.maze12_variants,
    )
    results = sorted(
        map_tasks(run_task, tasks, workers=a.workers, progress=True, desc="planner runs"), key=lambda r: r["index"]
    )
    out = {
        "machine": machine(),
        "seeds": a.seeds,
        "time_limit_s": a.time_limit,
        "workers": a.workers,
        "results": results,
        "summary": {},
    }
    hdr = [
        "setting",
        "planner",
        "CBS parts",
        "success",
        "nodes (mean)",
        "nodes (median)",
        "time s (mean)",
        "conflict share",
        "flowtime",
    ]
    for section in ("parts", "maze12", "lowlevel", "ecbs", "splits", "hybrid", "planners", "movingai"):
        rows = []
        for (env, m, planner, w, label), s in grouped(results, section):
            out["summary"].setdefault(section, []).append(
                {"env": env, "agents": m, "planner": planner, "w": w, "label": label, **s}
            )
            name = planner + ("" if w is None else f" w={w}")
            rows.append(
                [
                    f"{env} {m}",
                    name,
                    label
                    if section in ("parts", "lowlevel", "ecbs", "splits", "hybrid")
                    else PARTS_SHOWN.get(label, "all" if planner in ("cbs", "focal") else "-"),
                    fmt(s["success"]),
                    fmt(s["nodes_mean"], ".0f"),
                    fmt(s["nodes_median"], ".0f"),
                    fmt(s["time_s_mean"]),
                    fmt(s["conflict_share"], ".0%"),
                    fmt(s["flowtime_mean"], ".1f"),
                ]
            )
        if rows:
            print(f"\n{section}\n" + table(rows, hdr))
    if "maze12" in a.sections:
        print("\nmaze12 by seed: CBS's bounds and the best solution focal CBS found")
        runs = [r for r in results if r["section"] == "maze12"]
        labels = [k for k in MAZE12_VARIANTS if any(r["label"] == k for r in runs)]
        rows = []
        for seed in sorted({r["seed"] for r in runs}):
            by = {r["label"]: r for r in runs if r["seed"] == seed}
            root = next((r["root_lower_bound"] for r in by.values() if r.get("root_lower_bound") is not None), None)
            cells = []
            for k in labels:
                r = by.get(k)
                if r is None:
                    cells.append("-")
                elif r["planner"] == "focal":
                    cells.append(fmt(r["flowtime"], ".0f"))
                else:
                    cells.append(_brief(r))
            rows.append([seed, "-" if root is None else root, *cells])
        hdr = [
            f"{k}: status, nodes, bound" if MAZE12_VARIANTS[k][0] == "cbs" else f"{k} w=inf flowtime" for k in labels
        ]
        print(table(rows, ["seed", "root bound", *hdr]))
    if "long" in a.sections:
        print(f"\nlong: CBS with WDG and target reasoning on Maze 12, {a.long_limit:g} s")
        rows = [
            [r["seed"], r["status"], r["stats"]["nodes_expanded"], r["root_lower_bound"], fmt(r["lower_bound"], ".0f")]
            + [fmt(r["flowtime"], ".0f"), fmt(r["stats"]["time_s"], ".0f")]
            for r in results
            if r["section"] == "long"
        ]
        print(table(rows, ["seed", "status", "CT nodes", "root bound", "proven bound", "flowtime", "time s"]))
    if "timeouts" in a.sections:
        print(f"\ntimeouts: the sweep's CBS runs at {a.sweep_agents} agents ({a.sweep_runs}), rerun")
        rows = [
            [
                r["seed"],
                r["sweep_status"],
                "-" if r["sweep_nodes"] is None else r["sweep_nodes"],
                fmt(r["sweep_lower_bound"], ".0f"),
                r["label"],
                r["status"],
                r["stats"]["nodes_expanded"],
                fmt(r["lower_bound"], ".0f"),
            ]
            for r in results
            if r["section"] == "timeouts"
        ]
        print(
            table(
                rows, ["k", "sweep", "sweep CT nodes", "sweep bound", "variant", "status", "CT nodes", "proven bound"]
            )
        )
    if "memory" in a.sections:
        _warm()
        PAPER_CBS = dict.fromkeys(IMPROVEMENTS, False)  # the paper preset, as the tables' switches

        mem = [
            node_memory("maze", 12, 0, 3000, PAPER_CBS),
            node_memory("maze", 12, 5, 400, {}),
            node_memory("maze", 12, 5, 400, {"wdg": True, "target": True, "adaptive": True, "deeper": True}),
            node_memory("maze", 20, 1, 3000, PAPER_CBS),
        ]
        out["node_memory"] = mem
        print(
            table(
                [
                    [
                        f"{x['env']} {x['agents']} seed {x['seed']}",
                        "none"
                        if x["options"] == PAPER_CBS
                        else " + ".join(["all", *(k.upper() if k == "wdg" else k for k in x["options"])]),
                        x["nodes"],
                        f"{x['bytes_per_node']:.0f}",
                        f"{x['mean_replanned_path_steps']:.1f}",
                    ]
                    for x in mem
                ],
                ["CBS tree", "CBS parts", "nodes", "bytes per node", "mean replanned path steps"],
            )
        )
    write_json(a.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
