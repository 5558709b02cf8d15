"""Run planners over test instances and agent counts: the data behind the paper's figures.

    python -m experiments.sweep --env maze --agents 2 4 6 8 10 --instances 100 \\
        --planners cbs ecbs@1.1 gt@1.1 gt@inf orca --checkpoint maze=DIR \\
        --time-limit 300 --out OUT [--workers 2 | --scheduler tcp://HOST:8786] [--resume]

A planner spec is ``NAME[:MODEL][@W]``: NAME is one of cbs, ecbs, eecbs, lacam, pp, orca, gt (focal CBS with
psi = (-depth, phi)), gt-phi (psi = phi, ablation (a)), or a hand-made focal heuristic
(depth-conflicts, depth-random, conflicts); MODEL names a ``--checkpoint NAME=DIR`` (needed when
several are given, ablation (b)), or for cbs a preset of ``search.options`` (``cbs:icbs``,
``cbs:paper``; plain ``cbs`` runs the default, ``strongest``); W is the suboptimality bound (a
number or inf). Every run records the CBS options it ran with.

Runs are appended to ``OUT/runs.jsonl.gz`` (``experiments.runs``) as they finish, so an
interrupted sweep continues with ``--resume``; each record keeps the solution and what rebuilds its instance, so that
``python -m experiments.recheck OUT`` re-validates it from the files alone. Test instances come
from seeds derived from ``--seed``, the agent count and the index k, apart from the training
data's seeds. Every solution is checked by the independent validator. ``python -m
experiments.figures`` turns OUT into the figures.

With ``--first-pass N0`` (the sequential design), instances past the first N0 are run for a
planner at an agent count only where its first N0 runs are mixed (``sweep.json`` lists the others
under ``settled``). With ``--second-pass N1`` as well, instances past the first N1 are run at an
agent count only for its two best planners (the highest success rate in what the first two
stages gave them, then the lower median time), and only where their Wilson 95% intervals
overlap and one of them is mixed: the comparison still open there (``sweep.json``,
``leaders``). The sweep runs in
stages (instances below N0, then below N1, then the rest), each planned from the runs the
stages before it left on disk, so one invocation carries out the whole design; leaders are
chosen once every planner's runs below N1 at that count are on disk (after an interrupted
stage, a later ``--resume`` runs the rest), and a leader settled in the first pass gets its
runs from N0 on too. A planner that solved 0 of the n
instances at two consecutive agent counts (runs on disk when the sweep starts) is not run at
larger counts; ``sweep.json`` and the summary list those points under ``not_run``. The
summary counts solutions costing more than w times CBS's optimum (``bound_violations``); any
makes the sweep exit 1.

Learned heuristics are compiled for the run's padded shapes before the clock starts (a model
serving many searches compiles once); tokenising the roadmap is timed.

Each invocation first times a fixed, node-limited CBS search (``speed_probe``; off with
``--no-speed-probe``) and appends it to ``sweep.json``: on a shared machine the same runs took a
median 1.3x as long one day as the day before, and runs from invocations whose probes
differ are not comparable in time (nor in success within a time limit). ``experiments.compare``
and the summary table say so.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from experiments.cli import (
    AGENTS,
    INSTANCES,
    STEPS,
    VERTICES,
    WORKERS,
    Parser,
    check_output_dir,
    lock_output,
    main_guard,
    seed_int,
    time_limit,
)
from experiments.runs import RunFile, code_version, instance_seed
from experiments.specs import checkpoints_from, parse_spec, run_one
from search.environments import ENV_NAMES
from search.errors import InputError
from search.instance import read_json

# what --resume must find unchanged (the planners, counts and instances may grow)
RESUME_SAME = ("env", "time_limit", "vertices", "seed", "cbs_options")


def parse(argv):
    p = Parser(prog="python -m experiments.sweep", description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=ENV_NAMES, required=True, help="environment")
    p.add_argument("--agents", type=AGENTS, nargs="+", required=True, help="agent counts")
    p.add_argument("--instances", type=INSTANCES, required=True, help="test instances per agent count (at most 100000)")
    p.add_argument(
        "--planners",
        nargs="+",
        required=True,
        metavar="SPEC",
        help="NAME[:MODEL][@W]: NAME one of cbs, ecbs, eecbs, lacam, pp, orca, gt (focal CBS with "
        "psi = (-depth, phi)), gt-phi (psi = phi) or a hand-made psi (depth-conflicts, depth-random, "
        "conflicts); MODEL a --checkpoint "
        "NAME for gt and gt-phi, and for ecbs and eecbs (a learned order of their FOCAL list), a preset for cbs "
        "(cbs:icbs; plain cbs is the default, strongest), with options changed for that spec alone as "
        "cbs:PRESET,OPTION=VALUE,... (cbs:strongest,conflict_ranker=FILE); W the bound (a number >= 1, or inf), "
        "for the focal searches, ecbs and eecbs",
    )
    p.add_argument(
        "--checkpoint",
        action="append",
        default=[],
        metavar="[NAME=]DIR",
        help="a trained model for gt specs (NAME=DIR for several; a shipped model's name works)",
    )
    p.add_argument("--time-limit", type=time_limit, default=300.0, help="seconds per run")
    p.add_argument("--vertices", type=VERTICES, default=1000, help="roadmap vertices")
    p.add_argument("--seed", type=seed_int, default=0, help="seed of the test instances")
    p.add_argument("--out", required=True, help="sweep folder (sweep.json, runs.jsonl.gz, summaries, figures)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep in --out (the same settings; planners, counts and instances may grow)",
    )
    p.add_argument(
        "--first-pass",
        type=INSTANCES,
        metavar="N0",
        help="sequential design: past the first N0 instances, run a planner at an agent count only where "
        "its first N0 runs (on disk) neither all succeeded nor all failed",
    )
    p.add_argument(
        "--second-pass",
        type=INSTANCES,
        metavar="N1",
        help="with --first-pass: past the first N1 instances, run only the two best planners at an agent "
        "count, where their Wilson intervals overlap and one of them is mixed",
    )
    p.add_argument(
        "--order",
        choices=("instance", "count"),
        default="instance",
        help="instance: instance by instance across the counts (a partial sweep covers every count "
        "evenly; the default); count: count by count, smallest first (a partial sweep finishes points)",
    )
    p.add_argument("--warm-steps", type=STEPS, default=96, help="compile learned heuristics up to this many steps")
    from search.options import add_flags

    add_flags(p, ("cbs",), preset=False)  # changes to the preset of every cbs spec
    p.add_argument(
        "--speed-probe",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="time a fixed CBS workload before the runs and record it in sweep.json (on by default): "
        "times from invocations whose probes differ are not comparable",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=WORKERS, default=1, help="local worker processes (one run per core)")
    g.add_argument("--scheduler", help="a Dask scheduler address (tcp://HOST:PORT) instead of local workers")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    if a.instances < 1:  # --agents, --vertices, --workers and --time-limit: by their argparse types
        p.error("--instances must be positive")
    if a.second_pass is not None and not (a.first_pass and a.first_pass < a.second_pass < a.instances):
        p.error("--second-pass N1 needs --first-pass N0 with N0 < N1 < --instances")
    return a


def repository_root(path: str) -> str | None:
    """The nearest folder at or above ``path`` that is a git checkout (a clone or a worktree)."""
    d = os.path.abspath(path)
    while True:
        if os.path.exists(os.path.join(d, ".git")):
            return d
        up = os.path.dirname(d)
        if up == d:
            return None
        d = up


def portable(directory: str) -> str:
    """How a record names a checkpoint: a shipped model by its name, else its path relative to
    the root of the repository that holds it (the same in every clone and worktree), else only
    its folder's name, with a warning: committed results never hold a machine's paths."""
    from jgt import pretrained

    directory = os.path.abspath(directory)
    if os.path.dirname(directory) == os.path.abspath(pretrained.HERE):
        return os.path.basename(directory)
    root = repository_root(directory)
    if root is not None:
        return os.path.relpath(directory, root)
    print(
        f"warning: {directory} lies outside any repository; the results name it by its folder only",
        file=sys.stderr,
    )
    return os.path.basename(directory)


@main_guard(resumable=True)
def main(argv=None) -> int:
    from experiments.runner import map_tasks
    from search.instance import write_json_atomic

    a = parse(argv)
    ckpts = checkpoints_from(a.checkpoint)
    check_output_dir(a.out, "--out", {"--checkpoint": list(ckpts.values())})
    planners = [parse_spec(s, ckpts) for s in a.planners]
    if len({p["spec"] for p in planners}) != len(planners):
        raise InputError("--planners", "a spec is repeated")
    for p in planners:  # load each model once here: a missing or corrupt checkpoint fails now
        if p["model"] and p["name"] != "cbs":
            from jgt.heuristic import cached_heuristic  # JAX loads only for a learned planner

            cached_heuristic(ckpts[p["model"]], "depth-phi")
    config = {
        "env": a.env,
        "agents": a.agents,
        "instances": a.instances,
        "planners": a.planners,
        "checkpoints": {k: portable(v) for k, v in ckpts.items()},
        "time_limit": a.time_limit,
        "vertices": a.vertices,
        "seed": a.seed,
    }
    from search.options import changes, resolve

    cbs_changes = changes(a)
    if cbs_changes and not any(p["name"] == "cbs" for p in planners):
        flag = "--" + next(iter(cbs_changes)).replace("_", "-")
        raise InputError(flag, "CBS options apply to the sweep's cbs specs, and it has none")
    for p in planners:  # an option that does not fit a spec's preset fails now, in one line
        if p["name"] == "cbs":
            try:
                ranker = resolve("cbs", p["model"], **{**cbs_changes, **p["changes"]}).conflict_ranker
                if ranker:
                    from search.selection import load_ranker

                    load_ranker(ranker)
            except InputError as exc:
                raise InputError(f"--{exc.field.replace('_', '-')}", f"{exc.message} (spec {p['spec']})") from None
    if cbs_changes:  # recorded only when given, so that sweeps from before stay comparable
        config["cbs_options"] = cbs_changes
    cfg_path = os.path.join(a.out, "sweep.json")
    old: dict = {}
    if os.path.isdir(a.out) and os.listdir(a.out):
        if not a.resume:
            raise InputError("--out", f"{a.out} is not empty; pass --resume to continue it")
        if not os.path.exists(cfg_path):
            raise InputError("--resume", f"{a.out} holds no sweep.json")
        old = read_json(cfg_path)
        if not isinstance(old, dict):
            raise InputError("--resume", f"{cfg_path}: not a sweep configuration")
        unset = {"cbs_options": {}}  # what a configuration without the key ran with
        was, now = ({k: c.get(k, unset.get(k)) for k in RESUME_SAME} for c in (old, config))
        differ = [f"{k} {was[k]!r} -> {now[k]!r}" for k in RESUME_SAME if was[k] != now[k]]
        lost = [f"{k} {x!r}" for k in ("planners", "agents") for x in old.get(k, []) if x not in config[k]]
        if lost:
            differ.append("missing " + ", ".join(lost) + " (a resumed sweep may add, not drop)")
        if a.instances < old.get("instances", 0):
            differ.append(f"instances {old['instances']} -> {a.instances} (may grow, not shrink)")
        for name, path in old.get("checkpoints", {}).items():
            if name in config["checkpoints"] and config["checkpoints"][name] != path:
                differ.append(f"checkpoint {name} {path!r} -> {config['checkpoints'][name]!r}")
        if differ:
            raise InputError("--resume", f"{cfg_path} was run with other settings: {'; '.join(differ)}")
    lock_output(a.out)  # one writer per folder (created here)
    if os.path.isdir(os.path.join(a.out, "runs")):
        raise InputError(
            "--resume", f"{a.out}: per-run files of an older sweep; first: python -m experiments.pack_runs {a.out}"
        )
    store = RunFile(a.out)
    _, problems = store.read()
    for line in problems:
        print(f"warning: {line}", file=sys.stderr)
    if problems:  # a damaged member's intact neighbours are kept, never cut away
        store.repair()
    code = code_version()
    probes = list(old.get("speed_probes", []))  # one per invocation of the sweep, kept on --resume
    if a.speed_probe:
        probes.append({"date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "code": code, **speed_probe()})
    if probes:
        config["speed_probes"] = probes
    # the sequential design in stages: the first N0 instances, then (their runs on disk) up to N1,
    # then the rest; each stage is planned from the runs the stages before it left
    bad = 0
    for limit in [n for n in (a.first_pass, a.second_pass) if n] + [a.instances]:
        tasks = plan(a, planners, config, limit, ckpts, code, cbs_changes)
        write_json_atomic(cfg_path, config)
        if tasks and not a.quiet:
            hours = estimate_hours(a.out, tasks, a.time_limit)
            print(
                f"{len(tasks)} runs to do below instance {limit}, about {hours:.2f} CPU hours (each at the "
                f"mean time of its planner's runs on disk at that count, else the limit); "
                f"{hours / a.workers:.2f} h with {a.workers} worker(s)",
                file=sys.stderr,
            )
        for rec in map_tasks(run_one, tasks, a.workers, a.scheduler, progress=not a.quiet, desc="sweep"):
            store.append([rec])  # synced before the next: an interruption loses only runs in flight
            bad += rec["status"] == "invalid"
    from experiments.summary import summarize

    summary = summarize(a.out)
    write_json_atomic(os.path.join(a.out, "summary.json"), summary)
    print(json.dumps(summary["table"], indent=1))
    if bad:
        print(f"error: {bad} runs returned solutions the validator rejects", file=sys.stderr)
        return 1
    if summary["bound_violations"]:
        print(
            f"error: {summary['bound_violations']} solutions cost more than w times CBS's optimum (summary.json)",
            file=sys.stderr,
        )
        return 1
    return 0


def plan(a, planners: list[dict], config: dict, limit: int, ckpts, code, cbs_changes) -> list[dict]:
    """The runs still to do below instance ``limit``, with the sequential design's choices
    (settled points, leaders) made from the runs on disk and recorded in ``config``."""
    done_keys = set(_index(a.out))
    not_run = hopeless(a.out, planners, a.agents, a.instances, a.first_pass or 0)
    config["not_run"] = {s: ms for s, ms in not_run.items() if ms}
    done = settled(a.out, planners, a.agents, a.first_pass) if a.first_pass else {}
    lead: dict[int, list[str]] = {}
    if a.second_pass:
        lead, pending = leaders(a.out, planners, a.agents, a.first_pass, a.second_pass, not_run)
        config["second_pass"] = a.second_pass
        config["leaders"] = {str(m): specs for m, specs in sorted(lead.items())}
        if pending and limit == a.instances:  # an earlier stage's plan expects them missing
            print(
                f"note: leaders not chosen yet at {', '.join(map(str, pending))} agents (runs below "
                f"{a.second_pass} still missing); a later --resume runs their last instances",
                file=sys.stderr,
            )
    if a.first_pass:
        config["first_pass"] = a.first_pass
        kept = {s: [m for m in ms if s not in lead.get(m, [])] for s, ms in done.items()}
        config["settled"] = {s: ms for s, ms in kept.items() if ms}
    tasks = []
    for k in range(limit):  # instance-major: partial sweeps cover every agent count evenly
        for m in a.agents:
            for p in planners:
                if (p["spec"], m, k) in done_keys or m in not_run[p["spec"]]:
                    continue
                leader = p["spec"] in lead.get(m, [])
                if a.second_pass and k >= a.second_pass and not leader:
                    continue
                if a.first_pass and k >= a.first_pass and m in done[p["spec"]] and not leader:
                    continue
                tasks.append(
                    {
                        "planner": p,
                        "env": a.env,
                        "agents": m,
                        "k": k,
                        "instance_seed": instance_seed(a.seed, m, k),
                        "vertices": a.vertices,
                        "time_limit": a.time_limit,
                        "checkpoints": ckpts,
                        "warm_steps": a.warm_steps,
                        "code": code,
                        "cbs_changes": cbs_changes,
                    }
                )
    if a.order == "count":
        tasks.sort(key=lambda t: (t["agents"], t["k"]))  # stable: planners keep their order
    return tasks


PROBE = {"env": "maze", "agents": 10, "seed": 2024, "vertices": 300, "node_limit": 20, "repeats": 3}


def speed_probe() -> dict:
    """The machine's speed now, in the sweep's own terms: the best of ``repeats`` timings of one
    fixed, node-limited CBS search (deterministic work: the same nodes on every machine). Runs
    from two invocations whose probes differ by much ran on a differently fast machine (or a
    differently loaded one), and their times and successes within a limit are not comparable."""
    from search.cbs import ConflictBasedSearch
    from search.instance import random_instance

    inst = random_instance(PROBE["env"], PROBE["agents"], PROBE["seed"], PROBE["vertices"])
    best, nodes = math.inf, 0
    for _ in range(PROBE["repeats"]):
        t = time.perf_counter()
        # the icbs preset on the Python core: the workload of every probe recorded since probes
        # began (the compiled core, since the default, would time the code, not the machine)
        r = ConflictBasedSearch(
            inst, node_limit=PROBE["node_limit"], time_limit=600.0, options="icbs", core="python"
        ).solve()
        best = min(best, time.perf_counter() - t)
        nodes = r.stats.nodes_expanded
    from experiments.summary import PROBE_WORKLOAD

    return {"seconds": best, "nodes": nodes, "workload": PROBE_WORKLOAD}


_INDEX: dict[str, tuple[tuple, dict]] = {}


def _index(out: str) -> dict:
    """``(spec, agents, k) -> record`` of the sweep's readable runs (re-read when the run file
    changes; a torn or malformed line counts as not done)."""
    path = RunFile(out).path
    try:
        st = os.stat(path)
        stamp: tuple = (st.st_size, st.st_mtime_ns)
    except OSError:
        stamp = ()
    hit = _INDEX.get(out)
    if hit is None or hit[0] != stamp:
        runs, _ = RunFile(out).read()
        hit = (stamp, {(r["spec"], r["agents"], r["k"]): r for r in runs})
        _INDEX[out] = hit
    return hit[1]


def _read_runs(out: str, spec: str, m: int, n: int) -> list:
    """The first ``n`` run records of ``spec`` at ``m`` agents: None where the run is missing."""
    idx = _index(out)
    return [idx.get((spec, m, k)) for k in range(n)]


def _statuses(out: str, spec: str, m: int, n: int) -> list:
    """The status of each of the first ``n`` runs (None where missing)."""
    return [r.get("status") if isinstance(r, dict) else r for r in _read_runs(out, spec, m, n)]


def _records(out: str, spec: str, m: int, n: int) -> list:
    """The first ``n`` run records that have a status; None for the others."""
    return [r if isinstance(r, dict) and "status" in r else None for r in _read_runs(out, spec, m, n)]


def settled(out: str, planners: list[dict], agents: list[int], n0: int) -> dict[str, list[int]]:
    """Per spec, the agent counts whose first ``n0`` runs are all on disk and all solved or all
    unsolved: the sequential design runs no more instances there."""
    out_: dict[str, list[int]] = {}
    for p in planners:
        out_[p["spec"]] = []
        for m in sorted(set(agents)):
            st = _statuses(out, p["spec"], m, n0)
            if None not in st and len({x == "solved" for x in st}) == 1:
                out_[p["spec"]].append(m)
    return out_


def estimate_hours(out: str, tasks: list[dict], limit: float) -> float:
    """CPU hours the tasks will take if each costs the mean search time of its planner's runs
    already on disk at its agent count (the time limit where there are none)."""
    mean: dict[tuple[str, int], float] = {}
    total = 0.0
    for t in tasks:
        key = (t["planner"]["spec"], t["agents"])
        if key not in mean:
            times = [r["time_s"] for r in _records(out, key[0], key[1], t["k"]) if r and "time_s" in r]
            mean[key] = float(np.mean(times)) if times else limit
        total += mean[key]
    return total / 3600


def leaders(
    out: str, planners: list[dict], agents: list[int], n0: int, n1: int, not_run: dict[str, list[int]]
) -> tuple[dict[int, list[str]], list[int]]:
    """The third stage of the sequential design: per agent count, the two best planners (the
    highest success rate over their runs below ``n1``, or below ``n0`` where settled; then the
    lower median time, then the spec),
    where their Wilson 95% intervals overlap and not both are settled; and the counts at which
    some planner's runs below ``n1`` (below ``n0`` where settled) are not all on disk yet."""
    from experiments.runs import wilson

    chosen: dict[int, list[str]] = {}
    pending = []
    for m in sorted(set(agents)):
        ranked = []
        for p in planners:
            if m in not_run.get(p["spec"], []):
                continue
            # what the first two stages give it: n0 runs where settled, n1 where mixed
            recs = _records(out, p["spec"], m, n1)
            if None in recs[:n0] or not _mixed(recs[:n0]):
                recs = recs[:n0]
            if None in recs:
                ranked = None
                break
            ok = sum(r["status"] == "solved" for r in recs)
            t = float(np.median([r.get("time_s", math.inf) for r in recs]))
            ranked.append((-ok / len(recs), t, p["spec"], ok, len(recs), _mixed(recs)))
        if ranked is None:
            pending.append(m)
            continue
        if len(ranked) < 2:
            continue
        ranked.sort()
        (_, _, a, ka, na, mixed_a), (_, _, b, kb, nb, mixed_b) = ranked[:2]
        (la, ha), (lb, hb) = wilson(ka, na), wilson(kb, nb)
        if (mixed_a or mixed_b) and la <= hb and lb <= ha:
            chosen[m] = [a, b]
    return chosen, pending


def _mixed(recs: list[dict]) -> bool:
    return len({r["status"] == "solved" for r in recs}) == 2


def hopeless(out: str, planners: list[dict], agents: list[int], n: int, n0: int = 0) -> dict[str, list[int]]:
    """Per spec, the agent counts not to run: those above two consecutive counts (in ``agents``'
    order, sorted) at which it solved 0 of n runs on disk (or, with a first pass of ``n0``, 0 of
    its first n0 runs), and above any count already dropped."""
    order = sorted(set(agents))
    skip: dict[str, list[int]] = {}
    for p in planners:
        spec = p["spec"]
        zero = []  # per count: all n runs on disk failed
        for m in order:
            recs = _statuses(out, spec, m, n)
            first = recs[:n0] if 0 < n0 < n else recs
            zero.append(None not in first and "solved" not in recs)
        skip[spec] = []
        for idx, m in enumerate(order):
            if idx >= 2 and ((zero[idx - 1] and zero[idx - 2]) or order[idx - 1] in skip[spec]):
                skip[spec].append(m)
    return skip


if __name__ == "__main__":
    sys.exit(main())
