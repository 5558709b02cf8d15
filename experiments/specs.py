"""The planners a sweep names, and one run of one: ``NAME[:MODEL][@W]`` specs, the checkpoints
they refer to, and the record a run on a sweep's test instance writes (library functions that
``experiments.sweep`` and ``benchmarks.sweep_cost`` share)."""

from __future__ import annotations

import math
import os

from search.errors import InputError
from search.heuristics import HEURISTICS

BASE = ("cbs", "ecbs", "eecbs", "pp", "orca", "gt", "gt-phi")


def parse_spec(spec: str, checkpoints: dict) -> dict:
    """``NAME[:MODEL][@W]`` -> {"spec", "name", "model", "w", "changes"}; InputError for a bad
    spec. For cbs, MODEL is ``PRESET[,OPTION=VALUE...]`` (``cbs:strongest,conflict_ranker=FILE``:
    the preset with those options changed, for this spec alone); for ecbs and eecbs a
    ``--checkpoint`` name, whose model orders their high-level FOCAL list."""
    body, _, w_txt = spec.partition("@")
    name, _, model = body.partition(":")
    if name not in BASE and name not in HEURISTICS:
        raise InputError(
            "--planners", f"unknown planner {name!r} in {spec!r}; choose from {sorted(set(BASE) | set(HEURISTICS))}"
        )
    w = None
    if w_txt:
        try:
            w = math.inf if w_txt.lower() in ("inf", "infinity") else float(w_txt)
        except ValueError:
            raise InputError("--planners", f"bad bound in {spec!r}") from None
        if not w >= 1:
            raise InputError("--planners", f"bound must be >= 1 in {spec!r}")
        if name in ("cbs", "pp", "orca"):
            raise InputError("--planners", f"{name} takes no bound ({spec!r})")
    learned = name in ("gt", "gt-phi") or (name in ("ecbs", "eecbs") and bool(model))
    option_changes: dict = {}
    if learned:
        if not checkpoints:
            raise InputError("--checkpoint", f"{spec!r} needs --checkpoint [NAME=]DIR")
        if not model:
            if len(checkpoints) > 1:
                raise InputError("--planners", f"{spec!r}: say which model (gt:NAME), several are given")
            model = next(iter(checkpoints))
        if model not in checkpoints:
            raise InputError("--planners", f"{spec!r}: no --checkpoint named {model!r}")
    elif name == "cbs" and model:
        from search.options import PRESETS, option_from_text, resolve

        model, *items = model.split(",")
        if model not in PRESETS:
            raise InputError("--planners", f"{spec!r}: no preset {model!r}; choose from {', '.join(PRESETS)}")
        for item in items:
            key, eq, text = item.partition("=")
            if not eq:
                raise InputError("--planners", f"{spec!r}: OPTION=VALUE expected, got {item!r}")
            try:
                option_changes[key] = option_from_text(key, text)
            except InputError as exc:
                raise InputError("--planners", f"{spec!r}: {exc.field}: {exc.message}") from None
        try:
            ranker = resolve("cbs", model, **option_changes).conflict_ranker
            if ranker:  # a missing or broken ranker fails now, in one line
                from search.selection import load_ranker

                load_ranker(ranker)
        except InputError as exc:
            raise InputError("--planners", f"{spec!r}: {exc.field}: {exc.message}") from None
    elif model:
        raise InputError("--planners", f"{spec!r}: only gt, gt-phi, ecbs and eecbs take a model, cbs a preset")
    return {"spec": spec, "name": name, "model": model or None, "w": w, "changes": option_changes}


def run_one(task: dict) -> dict:
    """Solve one instance with one planner; returns the record written for it."""
    from search.instance import random_instance
    from search.planners import plan
    from search.validate import validate

    p = task["planner"]
    inst = random_instance(task["env"], task["agents"], task["instance_seed"], task["vertices"])
    w = p["w"]
    kw = dict(time_limit=task["time_limit"], seed=task["instance_seed"] % 2**31)
    # a task may name the search core (benchmarks.sweep_cost); pp and orca have none
    core = {"core": task["core"]} if task.get("core") and p["name"] not in ("pp", "orca") else {}
    if p["name"] in ("gt", "gt-phi"):
        from jgt.heuristic import cached_heuristic

        h = cached_heuristic(task["checkpoints"][p["model"]], "depth-phi" if p["name"] == "gt" else "phi")
        h.warm_steps = task["warm_steps"]
        res = plan(inst, "focal", w=w, heuristic=h, **kw, **core)
    elif p["name"] in HEURISTICS:
        res = plan(inst, "focal", w=w, heuristic=p["name"], **kw, **core)
    elif p["name"] == "cbs":
        changes = {**task.get("cbs_changes", {}), **p.get("changes", {}), **core}
        res = plan(inst, "cbs", options=p["model"], **kw, **changes)
    elif p["name"] in ("ecbs", "eecbs") and p["model"]:
        from jgt.heuristic import cached_heuristic

        h = cached_heuristic(task["checkpoints"][p["model"]], "phi")
        h.warm_steps = task["warm_steps"]
        res = plan(inst, p["name"], w=w, heuristic=h, **kw, **core)
    else:
        res = plan(inst, p["name"], w=w, **kw, **core)
    rec = {
        "spec": p["spec"],
        "agents": task["agents"],
        "k": task["k"],
        "instance_seed": task["instance_seed"],
        "status": res.status,
        "time_s": res.stats.time_s,
        "flowtime": res.flowtime,
        "makespan": res.makespan,
        # the bound the search proved (CBS, focal CBS, ECBS, EECBS; for a timeout, its gap's floor)
        "lower_bound": res.lower_bound,
        "w": None if res.w is None else ("inf" if res.w == math.inf else res.w),
        "stats": res.stats.to_json(),
        "options": res.options,
        "code": task.get("code"),
        # what rebuilds the instance (``search.instance.random_instance``) and the solution:
        # ``python -m experiments.recheck`` re-validates every solved run from the files alone
        "instance": {
            "env": task["env"],
            "agents": task["agents"],
            "seed": task["instance_seed"],
            "vertices": task["vertices"],
        },
    }
    if res.paths is not None:
        rec["paths"] = [[int(v) for v in p] for p in res.paths]
        rep = validate(inst, res.paths)
        if not rep.ok or rep.flowtime != res.flowtime:
            rec["status"] = "invalid"
            rec["error"] = rep.errors[:1]
    return rec


def checkpoints_from(args: list[str]) -> dict:
    out = {}
    for item in args:
        name, sep, directory = item.partition("=")
        if not sep:
            name, directory = "model", item
        from jgt.pretrained import resolve

        directory = resolve(directory)
        if not os.path.isdir(directory):
            raise InputError("--checkpoint", f"{directory}: no such checkpoint directory")
        out[name] = os.path.abspath(directory)
    return out
