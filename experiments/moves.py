"""Learned move preferences for LaCAM: expert solutions, training, and the side-by-side study.

    python -m experiments.moves data --env maze --agents 26 50 --instances 40 --time-limit 10
        --out DIR [--seed S] [--resume]
    python -m experiments.moves data ... --dagger CKPT [--states K] --out DIR2
    python -m experiments.moves train --data DIR [DIR ...] --out CKPT [--steps N] [--loss pair|choice]
        (a DIR may be a packed archive, DIR.tar.gz: its solutions, in every folder it holds)
    python -m experiments.moves eval --checkpoint CKPT --env maze --agents 50 --instances 100
        --time-limit 10 --json FILE [--resume] [--first K] [--anytime]
    python -m experiments.moves summary FILE [FILE ...] --checkpoint CKPT --json OUT

``data``: training instance k (``experiments.runs.task_seed(seed, k)``, never a sweep's test
instance) gets the agent count ``agents[k % len(agents)]``; LaCAM* with refinement runs on it
for ``--time-limit`` seconds and its solution is kept as the configurations it passes through,
one ``k.npz`` per instance written atomically (an instance without a solution leaves a
``k.skip`` marker), so ``--resume`` runs only the instances not yet done. The files hold the
instance's recipe and its configurations only; the features are computed from them by
``jgt.moves.features``, the function the search calls, when training.

``data --dagger CKPT`` (DAgger): LaCAM with CKPT's learned preference runs on each training
instance; ``--states`` configurations along its own first solution are each labelled by a
refined LaCAM* solution from there (``k.dJ.npz``), so training sees the states the learned
generator reaches and what an expert does from them. Train on both folders together.

``train``: every step of every kept solution is a sample (``jgt.moves.expert_samples``), a
solution above ``--max-ratio`` (2) times its lower bound left out as no expert's; the last
fifth of the instances is held out. The report: the held-out share of agents whose expert
move the model scores lowest, beside the share where PIBT's own order (the hop distance, ties
by the seeded noise) puts it first. The checkpoint (orbax, ``jgt.checkpoints``) records the
model's width and heads.

``eval``: on the sweeps' test instances (``instance_seed(0, agents, k)``), LaCAM's first
solution under PIBT's own order, the congestion guide and the learned preference, side by side
on each instance; per run: solved, the time to the first solution, its flowtime, the nodes and
the learned part's calls and seconds, the configurations generated and how many were new.
Every run is one LaCAM search (``restarts=False``): the study compares the orders inside one
search, and its committed cells were measured so.
``--resume`` keeps the runs FILE holds (a file of another cell is refused). ``--anytime`` runs
LaCAM* with refinement to the time limit and records the incumbent there as well (``final_flowtime``,
``proven``): the cost at the limit, at the full limit's time per run.

``summary``: the cells in one file (``cell_summary`` per cell, the runs kept; the files of one
cell split with ``eval --first`` are joined), p-values
Bonferroni-corrected over every cell and comparison.
"""

from __future__ import annotations

import glob
import json
import math
import os
import sys
import time

import numpy as np

from experiments.cli import AGENTS, INSTANCES, MAX_INSTANCES, Parser, count, main_guard, seed_int, time_limit
from experiments.runs import instance_seed, task_seed, wilson
from search.environments import ENV_NAMES

GUIDES = ("distance", "congestion", "learned")
NIN = 4  # the model's inputs (``jgt.moves.Features.inputs``), then expert, mask, PIBT's choice


def ratio(text: str) -> float:
    """A ratio of at least 1 (the command line's ``--max-ratio``)."""
    x = float(text)
    if not x >= 1.0:
        raise ValueError(text)
    return x


def solution_configs(paths) -> np.ndarray:
    """`[T + 1, M]` the configurations of a solution (each agent resting at its goal at the end)."""
    horizon = max(len(p) for p in paths)
    return np.array([[p[min(s, len(p) - 1)] for p in paths] for s in range(horizon)], dtype=np.int32)


def _save(path: str, a, m: int, seed: int, configs, r) -> None:
    import io

    from search.instance import write_bytes_atomic

    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        env=a.env,
        agents=m,
        seed=seed,
        vertices=a.vertices,
        configs=configs,
        flowtime=r.flowtime,
        lower_bound=r.anytime["lower_bound"],
    )
    write_bytes_atomic(path, buf.getvalue())


def cmd_dagger(a) -> int:
    """On-policy labels: along the learned generator's own first solution, ``--states`` of its
    configurations, each labelled by a refined LaCAM* solution from there (``k.dJ.npz``)."""
    import dataclasses

    from search.instance import random_instance, write_bytes_atomic
    from search.lacam.planner import lacam
    from search.lacam.tables import build_tables
    from search.planners import plan
    from search.validate import validate

    pref, _ = load_preference(a.dagger)
    os.makedirs(a.out, exist_ok=True)
    for k in range(a.instances):
        stem = os.path.join(a.out, f"{k}.d")
        if a.resume and glob.glob(stem + "*"):
            continue
        m = a.agents[k % len(a.agents)]
        seed = task_seed(a.seed, k)
        inst = random_instance(a.env, m, seed, a.vertices)
        adj = build_tables(inst, k).adj
        pref.warm(m, 1 + max(len(x) for x in adj), len(adj))
        own = lacam(inst, time_limit=a.time_limit, seed=k, anytime=False, restarts=False, prefer=pref)
        if not own.solved:
            write_bytes_atomic(stem + "skip", b"")
            print(f"{k}: the learned generator found no solution in {a.time_limit:g} s", flush=True)
            continue
        visited = solution_configs(own.paths)
        picks = sorted({int(x) for x in np.linspace(0, len(visited) - 2, a.states)})
        for j, t in enumerate(picks):
            sub = dataclasses.replace(inst, starts=np.asarray(visited[t], dtype=inst.starts.dtype))
            r = plan(sub, "lacam", time_limit=a.time_limit / len(picks), seed=k)
            if r.solved and validate(sub, r.paths).ok:
                _save(f"{stem}{j}.npz", a, m, seed, solution_configs(r.paths), r)
        print(f"{k}: {len(picks)} of the learned run's configurations relabelled", flush=True)
    return 0


def cmd_data(a) -> int:
    from search.instance import random_instance, write_bytes_atomic
    from search.planners import plan
    from search.validate import validate

    if a.dagger:
        return cmd_dagger(a)
    os.makedirs(a.out, exist_ok=True)
    for k in range(a.instances):
        stem = os.path.join(a.out, str(k))
        if a.resume and (os.path.exists(stem + ".npz") or os.path.exists(stem + ".skip")):
            continue
        m = a.agents[k % len(a.agents)]
        seed = task_seed(a.seed, k)
        inst = random_instance(a.env, m, seed, a.vertices)
        r = plan(inst, "lacam", time_limit=a.time_limit, seed=k)
        if not r.solved or not validate(inst, r.paths).ok:
            write_bytes_atomic(stem + ".skip", b"")
            print(f"{k}: {m} agents, no solution in {a.time_limit:g} s", flush=True)
            continue
        _save(stem + ".npz", a, m, seed, solution_configs(r.paths), r)
        print(f"{k}: {m} agents, flowtime {r.flowtime} (LB {r.anytime['lower_bound']})", flush=True)
    return 0


def load_samples(folders: list[str], max_ratio: float = math.inf):
    """Per kept instance (in order): (features of every step, expert indices, masks, PIBT's
    own first choice per agent: nearest to the goal, then a free vertex, then the noise as the
    root node draws it; deeper nodes draw it differently, so this is PIBT's order up to ties).
    A solution whose flowtime is above ``max_ratio`` times its lower bound is not an expert's
    and is left out."""
    from jgt.moves import Context, expert_samples, features
    from search.errors import InputError
    from search.instance import random_instance
    from search.lacam.tables import build_tables

    out = []

    def order(f):  # k.npz, then its relabelled states k.dJ.npz
        k, _, rest = os.path.basename(f)[:-4].partition(".d")
        return (os.path.dirname(f), int(k), -1 if not rest else int(rest))

    from jgt.pretrained import ARCHIVE, unpacked

    roots = [unpacked(d) if d.endswith(ARCHIVE) and os.path.isfile(d) else d for d in folders]
    files = sorted((f for d in roots for f in glob.glob(os.path.join(d, "**", "*.npz"), recursive=True)), key=order)
    if not files:
        raise InputError("--data", f"no solutions (*.npz) in {', '.join(folders)}")
    for path in files:
        try:
            z = np.load(path)
            env, m, seed, n = str(z["env"]), int(z["agents"]), int(z["seed"]), int(z["vertices"])
            configs = z["configs"].tolist()
            ratio = float(z["flowtime"]) / max(1.0, float(z["lower_bound"]))
        except (OSError, ValueError, KeyError) as exc:
            raise InputError("--data", f"{path}: not a solution file ({exc})") from None
        if ratio > max_ratio:
            continue
        inst = random_instance(env, m, seed, n)
        t = build_tables(inst, 0)
        ctx = Context.of(t)
        rows = []
        for c, prev, e, mask in expert_samples(t, configs):
            f = features(ctx, c, prev)
            d = np.where(f.valid, ctx.dist[np.arange(m)[:, None], np.where(f.valid, ctx.cands[c], 0)], np.inf)
            noise = np.asarray(t.noise)
            ties = noise[(np.where(f.valid, ctx.cands[c], 0) + 7 * np.arange(m)[:, None]) % len(noise)]
            occ = f.cand[..., 5] if t.code != 2 else np.zeros_like(d)  # another agent on v
            own = np.lexsort((ties, occ, d), axis=-1)[:, 0]
            rows.append((f, e, mask, own))
        out.append(rows)
    return out


def _stack(rows, m_pad: int, d_pad: int):
    """The model's inputs of ``rows`` stacked (one tuple of arrays, ``MovePolicy``'s order),
    then the expert indices, masks and PIBT's own choices."""
    from jgt.moves import padded

    ins = [padded(f, m_pad, d_pad).inputs() for f, *_ in rows]
    n = len(rows)
    e = np.zeros((n, m_pad), np.int32)
    mask = np.zeros((n, m_pad), bool)
    own = np.zeros((n, m_pad), np.int32)
    for i, (_, ex, mk, ow) in enumerate(rows):
        k = len(ex)
        e[i, :k], mask[i, :k], own[i, :k] = ex, mk, ow
    return (*(np.stack(x) for x in zip(*ins)), e, mask, own)


def cmd_train(a) -> int:
    import jax
    import optax

    from jgt.checkpoints import save_checkpoint
    from jgt.moves import MovePolicy, choice_loss, pad_to, pair_loss

    per = load_samples(a.data, a.max_ratio)
    if not per:
        from search.errors import InputError

        raise InputError("--max-ratio", f"every solution in {', '.join(a.data)} is above {a.max_ratio:g} x its bound")
    cut = max(1, int(round(0.8 * len(per)))) if len(per) > 1 else len(per)
    train_rows = [r for rows in per[:cut] for r in rows]
    test_rows = [r for rows in per[cut:] for r in rows] or train_rows
    m_pad = pad_to(max(len(r[1]) for r in train_rows + test_rows))
    d_pad = pad_to(max(r[0].valid.shape[1] for r in train_rows + test_rows))
    tr, te = _stack(train_rows, m_pad, d_pad), _stack(test_rows, m_pad, d_pad)
    model = MovePolicy(a.width, a.heads)
    params = model.init(jax.random.PRNGKey(a.seed), *(x[0] for x in tr[:NIN]))
    opt = optax.adam(a.lr)
    state = opt.init(params)

    def loss(p, b):
        s = model.apply(p, *b[:NIN])
        e, mask = b[NIN], b[NIN + 1]
        return pair_loss(s, b[1], e, mask) if a.loss == "pair" else choice_loss(s, b[1], e, mask)

    @jax.jit
    def step(p, st, b):
        (value, acc), g = jax.value_and_grad(loss, has_aux=True)(p, b)
        u, st = opt.update(g, st, p)
        return optax.apply_updates(p, u), st, value, acc

    evaluate = jax.jit(loss)
    rng = np.random.default_rng(a.seed)
    t0 = time.perf_counter()
    for it in range(a.steps):
        pick = rng.integers(0, len(tr[0]), min(a.batch, len(tr[0])))
        params, state, value, acc = step(params, state, tuple(x[pick] for x in tr))
        if it % max(1, a.steps // 10) == 0 or it == a.steps - 1:
            print(f"step {it}: loss {float(value):.4f}, top-1 {float(acc):.3f}", flush=True)
    _, held = evaluate(params, te)
    own = float((te[NIN + 2] == te[NIN])[te[NIN + 1]].mean())
    config = {
        "kind": "move-preference",
        "width": a.width,
        "heads": a.heads,
        "loss": a.loss,
        "steps": a.steps,
        "data": a.data,
        "max_ratio": a.max_ratio,
        "instances": {"train": cut, "held_out": len(per) - cut},
        "samples": {"train": len(train_rows), "held_out": len(test_rows)},
        "held_out_top1": {"learned": float(held), "pibt_order": own},
        "train_seconds": time.perf_counter() - t0,
    }
    save_checkpoint(a.out, a.steps, params, state, config)
    print(json.dumps(config["held_out_top1"]))
    return 0


def load_preference(path: str):
    import jax
    import optax

    from jgt.checkpoints import checkpoint_config, restore_checkpoint
    from jgt.moves import F_AGENT, F_CAND, Features, LearnedPreference, MovePolicy
    from jgt.pretrained import resolve
    from search.errors import InputError

    path = resolve(path)
    config = checkpoint_config(path)
    if config.get("kind") != "move-preference":
        raise InputError("--checkpoint", f"{path}: not a move-preference model")
    model = MovePolicy(config["width"], config["heads"])
    z, yes = np.zeros, np.ones((8, 8), bool)  # the parameters' shapes do not depend on these sizes
    blank = Features(z((8, 8, F_CAND), np.float32), yes, z((8, F_AGENT), np.float32), yes)
    like = model.init(jax.random.PRNGKey(0), *blank.inputs())
    params, _, _, _ = restore_checkpoint(path, like, optax.adam(1e-3).init(like))
    return LearnedPreference(params, config["width"], config["heads"]), config


def cmd_eval(a) -> int:
    from search.errors import InputError
    from search.instance import random_instance, write_json_atomic
    from search.lacam.planner import lacam
    from search.lacam.tables import build_tables
    from search.validate import validate

    pref, _ = load_preference(a.checkpoint)
    header = {"env": a.env, "agents": a.agents, "time_limit": a.time_limit, "anytime": a.anytime}
    runs: list[dict] = []
    unplaced: list[int] = []  # instances the generator cannot place this many agents on
    done: set = set()
    if a.resume and os.path.exists(a.json):
        try:
            with open(a.json) as f:
                old = json.load(f)
            runs, unplaced = list(old["runs"]), [int(k) for k in old.get("unplaced", [])]
            done = {(r["k"], r["guide"]) for r in runs}  # inside: a damaged run is refused here
            was = {key: old.get(key, False if key == "anytime" else None) for key in header}
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise InputError("--json", f"{a.json}: not an eval result to resume ({type(exc).__name__})") from None
        if was != header:
            differ = ", ".join(f"{key} {was[key]} (asked {header[key]})" for key in header if was[key] != header[key])
            raise InputError("--json", f"{a.json}: holds another cell's runs: {differ}")
    for k in range(a.first, a.instances):
        if k in unplaced:
            continue
        try:
            inst = random_instance(a.env, a.agents, instance_seed(0, a.agents, k))
        except InputError as exc:  # the generator cannot place this many agents on instance k
            unplaced.append(k)
            write_json_atomic(a.json, {**header, "unplaced": unplaced, "runs": runs})
            print(f"{k}: not placed ({exc})", flush=True)
            continue
        adj = build_tables(inst, k).adj
        pref.warm(a.agents, 1 + max(len(x) for x in adj), len(adj))  # off the clock: this instance's shapes
        for guide in GUIDES:
            if (k, guide) in done:
                continue
            pref.calls, pref.seconds = 0, 0.0
            kw = {"prefer": pref} if guide == "learned" else {"guide": guide}
            r = lacam(inst, time_limit=a.time_limit, seed=k, anytime=a.anytime, restarts=False, **kw)
            ok = r.solved and validate(inst, r.paths).ok
            run = {
                "k": k,
                "guide": guide,
                "solved": bool(ok),
                "first_time_s": r.anytime["first_time_s"] if ok else None,
                "flowtime": r.anytime["first_flowtime"] if ok else None,
                "lower_bound": r.anytime["lower_bound"],
                "nodes": r.anytime["nodes"],
                "generated": r.anytime["generated"],
                "new_configs": r.anytime["new_configs"],
                "time_s": r.stats.time_s,
                "learned_calls": pref.calls if guide == "learned" else 0,
                "learned_s": pref.seconds if guide == "learned" else 0.0,
            }
            if a.anytime:  # the incumbent at the time limit (or once proven optimal)
                run |= {"final_flowtime": r.flowtime if ok else None, "proven": bool(ok and r.anytime["proven"])}
            runs.append(run)
            write_json_atomic(a.json, {**header, "unplaced": unplaced, "runs": runs})
        line = " ".join(f"{r['guide']}:{'ok' if r['solved'] else '-'}" for r in runs if r["k"] == k)
        print(f"{k}: {line}", flush=True)
    for guide in GUIDES:
        got = [r for r in runs if r["guide"] == guide]
        s = sum(r["solved"] for r in got)
        lo, hi = wilson(s, len(got)) if got else (0.0, 0.0)
        print(f"{guide}: {s}/{len(got)} [{lo:.2f}, {hi:.2f}]")
    return 0


PAIRS = (("learned", "distance"), ("learned", "congestion"), ("congestion", "distance"))


def paired_flowtimes(fb: np.ndarray, fa: np.ndarray) -> dict:
    """B's flowtimes against A's on the instances both solved: how many lower and higher, the
    median ratio, and the Wilcoxon signed-rank p (1 when they never differ)."""
    from scipy.stats import wilcoxon

    diff = fb - fa
    return {
        "both_solved": len(fa),
        "b_lower": int((diff < 0).sum()),
        "b_higher": int((diff > 0).sum()),
        "median_ratio": float(np.median(fb / fa)) if len(fa) else None,
        "wilcoxon_p": float(wilcoxon(fb, fa).pvalue) if np.any(diff != 0) else 1.0,
    }


def cell_summary(runs: list[dict], time_limit: float) -> dict:
    """One cell's runs (``eval``): per guide, success at 1 s and at the time limit, the first
    solution's flowtime over the lower bound, configurations a second, the share that met a
    known configuration again, the learned part's share of the search's time; per pair of
    guides (``PAIRS``, B against A), the discordant instances at each limit with their exact
    McNemar p, and the paired first-solution flowtimes (Wilcoxon signed-rank) and the
    configurations each generated to get there. Runs of ``eval --anytime`` add the incumbent at
    the time limit: its flowtime over the lower bound per guide, and paired per pair of guides
    (``final``); their generator counters cover the whole run, so the configurations to the first
    solution are not compared."""
    from experiments.runs import mcnemar_exact

    by = {g: {r["k"]: r for r in runs if r["guide"] == g} for g in GUIDES}
    ks = sorted(set.intersection(*(set(v) for v in by.values())))
    anytime = bool(runs) and all("final_flowtime" in r for r in runs)

    def solved(r, limit):
        return r["solved"] and r["first_time_s"] <= limit

    out: dict = {"n": len(ks), "anytime": anytime, "guides": {}, "pairs": {}}
    for g in GUIDES:
        rs = [by[g][k] for k in ks]
        s1, s10 = sum(solved(r, 1.0) for r in rs), sum(solved(r, time_limit) for r in rs)
        ratio = [r["flowtime"] / max(1, r["lower_bound"]) for r in rs if r["solved"]]
        secs = sum(r["time_s"] for r in rs)
        gen = sum(r["generated"] for r in rs)
        out["guides"][g] = {
            "solved_1s": s1,
            "solved": s10,
            "wilson95": list(wilson(s10, len(rs))) if rs else [0.0, 0.0],
            "wilson95_1s": list(wilson(s1, len(rs))) if rs else [0.0, 0.0],
            "median_first_ratio": float(np.median(ratio)) if ratio else None,
            "configs_per_s": gen / secs if secs > 0 else None,
            # each search's root is held but not generated: at 0 when nearly nothing repeated
            "repeated_share": max(0.0, 1.0 - sum(r["new_configs"] for r in rs) / gen) if gen else None,
            "learned_share": sum(r["learned_s"] for r in rs) / secs if secs > 0 else 0.0,
        }
        if anytime:
            final = [r["final_flowtime"] / max(1, r["lower_bound"]) for r in rs if r["solved"]]
            out["guides"][g]["median_final_ratio"] = float(np.median(final)) if final else None
            out["guides"][g]["proven"] = sum(r["proven"] for r in rs)
    for b, a in PAIRS:
        cell = {}
        for name, limit in (("1s", 1.0), ("limit", time_limit)):
            only_a = sum(solved(by[a][k], limit) and not solved(by[b][k], limit) for k in ks)
            only_b = sum(solved(by[b][k], limit) and not solved(by[a][k], limit) for k in ks)
            cell[name] = {"only": [only_a, only_b], "mcnemar_p": mcnemar_exact(only_a, only_b)}
        both = [k for k in ks if by[a][k]["solved"] and by[b][k]["solved"]]

        def flow(g, field, both=both):
            return np.array([by[g][k][field] for k in both], dtype=float)

        cell["flowtime"] = paired_flowtimes(flow(b, "flowtime"), flow(a, "flowtime"))
        # the configurations each generated to its first solution: B's over A's
        ratios = [] if anytime else [by[b][k]["generated"] / max(1, by[a][k]["generated"]) for k in both]
        cell["flowtime"]["median_configs_ratio"] = float(np.median(ratios)) if ratios else None
        if anytime:
            cell["final"] = paired_flowtimes(flow(b, "final_flowtime"), flow(a, "final_flowtime"))
        out["pairs"][f"{b}/{a}"] = cell
    return out


def cmd_summary(a) -> int:
    """The study's cells (``eval`` result files) in one file, with each cell's summary and the
    Bonferroni-corrected p-values over every cell and comparison."""
    from search.errors import InputError
    from search.instance import read_json, write_json_atomic

    parts: dict = {}  # (env, agents, time limit, anytime) -> runs: the files of one cell (``--first``) joined
    unplaced: dict = {}  # the same -> the instances the generator could not place
    for path in a.files:
        try:
            d = read_json(path)
            env, agents, limit, runs = d["env"], int(d["agents"]), float(d["time_limit"]), list(d["runs"])
            key = (env, agents, limit, bool(d.get("anytime", False)))
        except (OSError, ValueError, KeyError, TypeError, AttributeError, InputError) as exc:
            raise InputError("summary", f"{path}: not an eval result ({type(exc).__name__})") from None
        got = parts.setdefault(key, {})
        for r in runs:
            got.setdefault((r["k"], r["guide"]), r)
        unplaced.setdefault(key, set()).update(d.get("unplaced", []))
    cells = []
    for key, got in parts.items():
        env, agents, limit, _ = key
        runs = sorted(got.values(), key=lambda r: (r["k"], GUIDES.index(r["guide"])))
        cell = {"env": env, "agents": agents, "time_limit": limit, **cell_summary(runs, limit)}
        cells.append({**cell, "unplaced": sorted(unplaced[key]), "runs": runs})
    tests = len(cells) * len(PAIRS) * 2  # success at 1 s and at the limit, per pair and cell
    for c in cells:
        for cell in c["pairs"].values():
            for name in ("1s", "limit"):
                cell[name]["bonferroni_p"] = min(1.0, cell[name]["mcnemar_p"] * tests)
            for name in ("flowtime", "final"):  # the cost comparisons: first solutions, and at the limit
                if name in cell:
                    cell[name]["bonferroni_p"] = min(1.0, cell[name]["wilcoxon_p"] * len(cells) * len(PAIRS))
    from experiments.runs import machine

    out = {"machine": machine(), "checkpoint": a.checkpoint, "tests": tests, "cells": cells}
    if a.checkpoint:
        from jgt.checkpoints import checkpoint_config
        from jgt.pretrained import resolve

        out["model"] = checkpoint_config(resolve(a.checkpoint))
    write_json_atomic(a.json, out)
    for c in cells:
        line = " ".join(f"{g} {v['solved']}/{c['n']}" for g, v in c["guides"].items())
        print(f"{c['env']} {c['agents']}{' anytime' if c['anytime'] else ''}: {line}")
    return 0


@main_guard(resumable=True)
def main(argv=None) -> int:
    p = Parser(prog="python -m experiments.moves", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="what", required=True)
    d = sub.add_parser("data")
    d.add_argument("--env", required=True, choices=ENV_NAMES)
    d.add_argument("--agents", type=AGENTS, nargs="+", required=True)
    d.add_argument("--instances", type=INSTANCES, required=True)
    d.add_argument("--time-limit", type=time_limit, default=10.0)
    d.add_argument("--vertices", type=int, default=1000)
    d.add_argument("--seed", type=seed_int, default=7)
    d.add_argument("--out", required=True)
    d.add_argument("--resume", action="store_true")
    d.add_argument(
        "--dagger", metavar="CKPT", help="on-policy labels: the states a learned preference's own runs reach"
    )
    d.add_argument("--states", type=int, default=4, help="with --dagger: states relabelled per instance")
    t = sub.add_parser("train")
    t.add_argument("--data", nargs="+", required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--steps", type=int, default=2000)
    t.add_argument("--batch", type=int, default=64)
    t.add_argument("--lr", type=float, default=1e-3)
    t.add_argument("--width", type=int, default=64)
    t.add_argument("--heads", type=int, default=4)
    t.add_argument("--loss", choices=["pair", "choice"], default="pair")
    t.add_argument("--seed", type=seed_int, default=0)
    t.add_argument(
        "--max-ratio", type=ratio, default=2.0, help="leave out solutions above this many times their lower bound"
    )
    e = sub.add_parser("eval")
    e.add_argument("--checkpoint", required=True)
    e.add_argument("--env", required=True, choices=ENV_NAMES)
    e.add_argument("--agents", type=AGENTS, required=True)
    e.add_argument("--instances", type=INSTANCES, required=True)
    e.add_argument("--time-limit", type=time_limit, default=10.0)
    e.add_argument("--json", required=True)
    e.add_argument("--resume", action="store_true")
    e.add_argument(
        "--anytime",
        action="store_true",
        help="LaCAM* with refinement to the time limit: the first solution and the incumbent at the limit",
    )
    e.add_argument(
        "--first",
        type=count(0, MAX_INSTANCES, "first"),
        default=0,
        help="start at this instance (one cell split over processes, one file each)",
    )
    m = sub.add_parser("summary")
    m.add_argument("files", nargs="+", help="eval result files, one per cell")
    m.add_argument("--checkpoint", help="the model the cells ran (its training record is kept)")
    m.add_argument("--json", required=True)
    a = p.parse_args(argv)
    return {"data": cmd_data, "train": cmd_train, "eval": cmd_eval, "summary": cmd_summary}[a.what](a)


if __name__ == "__main__":
    sys.exit(main())
