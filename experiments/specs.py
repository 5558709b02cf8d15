"""The planners a sweep names, and one run of one: ``NAME[:MODEL][@W]`` specs, the checkpoints
they refer to, and the record a run on a sweep's test instance writes (library functions that
``experiments.sweep`` and ``benchmarks.sweep_cost`` share)."""

from __future__ import annotations

import math
import os

from search import registry
from search.errors import InputError
from search.heuristics import HEURISTICS

LEARNED_FOCAL = ("gt", "gt-phi")  # focal CBS with a learned psi: depth-phi, phi


def base_names() -> tuple[str, ...]:
    """The planner names a spec may start with: every registered planner, ``gt`` and ``gt-phi``
    (focal CBS with a learned psi), and each hand-made psi's name (focal CBS with it)."""
    return tuple(registry.PLANNERS) + LEARNED_FOCAL + tuple(sorted(HEURISTICS))


def psi_variant(name: str) -> str:
    """The learned psi a spec's model gives: depth-phi for focal CBS (``gt``), phi for the rest."""
    return "depth-phi" if name in ("gt", "focal") else "phi"


def takes_preset(planner) -> bool:
    """Whether a spec's MODEL names a preset (``cbs:icbs``): a planner with CBS options that takes
    no learned psi (the sweep's CBS flags apply to these specs too)."""
    return planner.has_tree and not planner.learned_psi


def parse_spec(spec: str, checkpoints: dict) -> dict:
    """``NAME[:MODEL][@W]`` -> {"spec", "name", "model", "w", "changes"}; InputError for a bad
    spec. For a planner with settings of its own (``lacam``), MODEL is ``SETTING=VALUE[,...]``
    (``lacam:anytime=false``). For a planner that takes a learned psi (``gt``, ``ecbs``, ``eecbs``, ...), MODEL is a
    ``--checkpoint`` name, whose model orders its FOCAL list; for another planner with CBS
    options (``cbs``), MODEL is ``PRESET[,OPTION=VALUE...]`` (``cbs:strongest,conflict_ranker=FILE``:
    the preset with those options changed, for this spec alone)."""
    body, _, w_txt = spec.partition("@")
    name, _, model = body.partition(":")
    if name not in base_names():
        raise InputError("--planners", f"unknown planner {name!r} in {spec!r}; choose from {sorted(base_names())}")
    planner = registry.get("focal" if name in LEARNED_FOCAL or name in HEURISTICS else name)
    w = None
    if w_txt:
        try:
            w = math.inf if w_txt.lower() in ("inf", "infinity") else float(w_txt)
        except ValueError:
            raise InputError("--planners", f"bad bound in {spec!r}") from None
        if not w >= 1:
            raise InputError("--planners", f"bound must be >= 1 in {spec!r}")
        if not planner.bounded:
            raise InputError("--planners", f"{name} takes no bound ({spec!r})")
    learned = name in LEARNED_FOCAL or (name in registry.PLANNERS and planner.learned_psi and bool(model))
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
    elif name in registry.PLANNERS and takes_preset(planner) and model:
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
            ranker = resolve(name, model, **option_changes).conflict_ranker
            if ranker:  # a missing or broken ranker fails now, in one line
                from search.selection import load_ranker

                load_ranker(ranker)
        except InputError as exc:
            raise InputError("--planners", f"{spec!r}: {exc.field}: {exc.message}") from None
    elif name in registry.PLANNERS and planner.settings and model:
        for item in model.split(","):  # lacam:anytime=false,refine=false
            key, eq, text = item.partition("=")
            x = planner.setting(key)
            if not eq or x is None:
                names_ = ", ".join(y.name for y in planner.settings)
                raise InputError("--planners", f"{spec!r}: SETTING=VALUE expected, settings {names_}; got {item!r}")
            value: object = text
            if x.values is bool:
                if text.lower() not in ("true", "false"):
                    raise InputError("--planners", f"{spec!r}: {key} is true or false, not {text!r}")
                value = text.lower() == "true"
            elif x.values is float:
                try:
                    value = float(text)
                except ValueError:
                    raise InputError("--planners", f"{spec!r}: {key} is a number, not {text!r}") from None
            try:
                option_changes[key] = x.check(value, name)
            except InputError as exc:
                raise InputError("--planners", f"{spec!r}: {exc.field}: {exc.message}") from None
        model = ""
    elif model:
        takers = ", ".join(LEARNED_FOCAL + registry.names(learned_psi=True))
        presets = ", ".join(n for n, x in registry.PLANNERS.items() if takes_preset(x))
        raise InputError("--planners", f"{spec!r}: only {takers} take a model, {presets} a preset")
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
    name = p["name"]
    planner = "focal" if name in LEARNED_FOCAL or name in HEURISTICS else name
    # a task may name the search core (benchmarks.sweep_cost); planners without a tree have none
    core = {"core": task["core"]} if task.get("core") and registry.get(planner).has_tree else {}
    if name in LEARNED_FOCAL or (p["model"] and registry.get(planner).learned_psi):
        from jgt.heuristic import cached_heuristic

        h = cached_heuristic(task["checkpoints"][p["model"]], "depth-phi" if name == "gt" else psi_variant(name))
        h.warm_steps = task["warm_steps"]
        res = plan(inst, planner, w=w, heuristic=h, **kw, **core)
    elif name in HEURISTICS:
        res = plan(inst, "focal", w=w, heuristic=name, **kw, **core)
    elif name in registry.PLANNERS and takes_preset(registry.get(name)):  # a preset and its changes
        changes = {**task.get("cbs_changes", {}), **p.get("changes", {}), **core}
        res = plan(inst, planner, options=p["model"], **kw, **changes)
    else:  # the planner's own settings (lacam:anytime=false) travel as the spec's changes
        res = plan(inst, planner, w=w, **kw, **core, **p.get("changes", {}))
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
    if res.anytime is not None:  # anytime planners: first solution, improvements, proof
        rec["anytime"] = res.anytime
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
