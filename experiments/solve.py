"""Solve one instance with one planner.

    python -m experiments.solve [--env maze|box --agents M --seed S | --instance FILE [--scen FILE]]
        [--planner NAME] [--w W] [--heuristic PSI] [--conflicts MODEL]
        [--time-limit SEC] [--out RESULT.json] [--png FILE] [--gif FILE]

``--planner``: any planner of ``search.registry`` (``gt``: focal CBS with a learned psi, kept for
old scripts). ``--heuristic``: for every planner that takes a psi, a hand-made one by name, or a
learned one: a shipped model's name or a checkpoint folder (``--psi`` picks its variant).

Exit code 0: solved; 2: bad input or usage; 3: not solved (timeout, node limit, infeasible, failed).
"""

from __future__ import annotations

import math
import os
import sys

from experiments.cli import (
    AGENTS,
    IMAGE_SUFFIXES,
    NODE_LIMIT,
    VERTICES,
    Parser,
    check_output,
    main_guard,
    seed_int,
    time_limit,
)
from search import registry
from search.environments import ENV_NAMES
from search.errors import InputError
from search.heuristics import HEURISTICS
from search.instance import CONFLICT_MODELS, random_instance, write_json_atomic
from search.options import add_flags, from_flags
from search.planners import plan
from search.validate import validate

EXIT_UNSOLVED = 3


def parse_w(s: str) -> float:
    try:
        w = math.inf if s.lower() in ("inf", "infinity") else float(s)
    except ValueError:
        raise InputError("--w", f"not a number: {s!r}") from None
    if not (w >= 1):
        raise InputError("--w", f"must be >= 1 or inf, got {s}")
    return w


def add_instance_args(p):
    p.add_argument("--env", choices=ENV_NAMES, help="environment of a generated instance")
    p.add_argument("--agents", type=AGENTS, help="agents (of a generated instance, or the first N of a file's)")
    p.add_argument("--seed", type=seed_int, default=0, help="instance seed, and the search's tie-breaking seed")
    p.add_argument("--vertices", type=VERTICES, help="roadmap vertices of a generated instance (default 1000)")
    p.add_argument("--instance", help="jgt-instance JSON, libMultiRobotPlanning YAML, or MovingAI .map")
    p.add_argument("--scen", help="MovingAI scenario for a .map instance")
    p.add_argument("--conflicts", choices=CONFLICT_MODELS, help="override the instance's conflict model")


def load_from_args(p, a):
    if a.instance:
        from search.formats import load_any

        inst = load_any(a.instance, a.scen, a.agents)
        if a.agents is not None and not a.instance.lower().endswith(".map"):
            if not 1 <= a.agents <= inst.num_agents:
                raise InputError("--agents", f"the instance has {inst.num_agents} agents")
            inst = inst.with_agents(a.agents)
    else:
        if a.env is None or a.agents is None:
            p.error("give --env and --agents, or --instance FILE")
        vertices = 1000 if a.vertices is None else a.vertices  # both checked by their argparse types
        inst = random_instance(a.env, a.agents, a.seed, vertices)
    if a.conflicts:
        inst = inst.with_conflict_model(a.conflicts)
    return inst


SHARED_FLAGS = ("core",)  # settings whose flag the CBS options declare too


def add_setting_flags(p) -> None:
    """``--NAME/--no-NAME`` for the planners' own switches (``search.registry.Setting``);
    ``--core`` is shared with the CBS options' flag of the same name."""
    import argparse

    for x in _settings().values():
        if x.values is bool:
            p.add_argument(f"--{x.name}", action=argparse.BooleanOptionalAction, default=None, help=x.help)
        elif x.values is float:
            p.add_argument(f"--{x.name}", type=float, default=None, help=x.help)
        elif x.name not in SHARED_FLAGS:
            p.add_argument(f"--{x.name}", choices=list(x.values), default=None, help=x.help)


def _settings() -> dict:
    """Every planner's own settings by name (the first declaration of a name gives its flag)."""
    out: dict = {}
    for spec in registry.PLANNERS.values():
        for x in spec.settings:
            out.setdefault(x.name, x)
    return out


def settings_from(a, spec) -> dict:
    """The planner's own settings that the flags give (refused where the planner has none)."""
    out = {}
    for name in _settings():
        value = getattr(a, name, None)
        if value is None:
            continue
        if spec.setting(name) is not None:
            out[name] = value
        elif name not in SHARED_FLAGS:
            raise InputError(f"--{name}", f"does not apply to {spec.name}")
    return out


def parse(argv):
    p = Parser(prog="python -m experiments.solve", description=__doc__.splitlines()[0])
    add_instance_args(p)
    bounded = ", ".join(f"{n} {registry.PLANNERS[n].default_w:g}" for n in registry.names(bounded=True))
    takers = registry.names(takes_psi=True)
    p.add_argument(
        "--planner", default="cbs", choices=list(registry.PLANNERS) + ["gt"], help="gt: focal CBS with a learned psi"
    )
    p.add_argument("--w", type=str, help=f"suboptimality bound (default: {bounded})")
    p.add_argument(
        "--heuristic",
        metavar="PSI",
        help=f"psi, the order of FOCAL ({', '.join(takers)}): a hand-made one ({', '.join(sorted(HEURISTICS))}; "
        "focal's default depth-conflicts), or a learned one, a shipped model's name or a checkpoint folder "
        "(ecbs and eecbs: in place of their own order, conflicting pairs then cost)",
    )
    p.add_argument("--checkpoint", help="trained model for --planner gt (a shipped model's name or a folder)")
    p.add_argument(
        "--psi",
        choices=["depth-phi", "phi"],
        help="a learned psi's variant (default: depth-phi for focal CBS and gt, phi for the others)",
    )
    p.add_argument("--time-limit", type=time_limit, default=60.0, help="seconds of search")
    p.add_argument("--node-limit", type=NODE_LIMIT, help="constraint-tree nodes to expand at most (default: no limit)")
    add_flags(p)
    add_setting_flags(p)
    p.add_argument("--out", help="result JSON (status, paths, statistics, options, the instance)")
    p.add_argument("--png", help="picture of the solution")
    p.add_argument("--gif", help="animation of the solution")
    a = p.parse_args(argv)
    if a.node_limit is not None and a.node_limit < 1:
        p.error("--node-limit must be at least 1")
    spec = registry.PLANNERS.get("focal" if a.planner == "gt" else a.planner)
    if a.w is not None and not spec.bounded:
        p.error(f"--w: {a.planner} has no suboptimality bound (it takes none)")
    # flags that do not apply are refused, not ignored (a result must say what ran)
    if a.heuristic is not None and (not spec.takes_psi or a.planner == "gt"):
        takers = ", ".join(registry.names(takes_psi=True))
        p.error(f"--heuristic: only --planner {takers} take a psi, not {a.planner}")
    if a.checkpoint is not None and a.planner != "gt":
        p.error(f"--checkpoint: only --planner gt takes it, not {a.planner} (give the model as --heuristic)")
    learned = a.planner == "gt" or (a.heuristic is not None and a.heuristic not in HEURISTICS)
    if a.psi is not None and not learned:
        p.error("--psi: picks a learned psi's variant; give --planner gt or a model as --heuristic")
    if a.instance is not None:
        for flag in ("env", "vertices"):
            if getattr(a, flag) is not None:
                p.error(f"--{flag}: describes a generated instance; --instance gives one already")
    if a.scen is not None and not (a.instance or "").lower().endswith(".map"):
        p.error("--scen: only a MovingAI .map --instance takes a scenario")
    if a.planner == "focal":
        a.heuristic = a.heuristic or "depth-conflicts"
    a.psi = a.psi or ("depth-phi" if a.planner in ("gt", "focal") else "phi")
    inputs = {"--instance": a.instance, "--scen": a.scen}
    check_output(a.out, "--out", (".json",), inputs)
    check_output(a.png, "--png", IMAGE_SUFFIXES, inputs)
    check_output(a.gif, "--gif", (".gif",), inputs)
    return p, a


def learned_psi(inst, checkpoint: str, variant: str):
    """The learned psi of ``checkpoint`` (a shipped model's name or a folder), compiled before
    the search's clock; says so, and warns when it was trained on another environment."""
    from jgt.heuristic import load_heuristic
    from jgt.pretrained import resolve

    folder = resolve(checkpoint)
    if not (os.path.isdir(folder) or os.sep in checkpoint):
        raise InputError("--heuristic", f"{checkpoint!r}: not a hand-made psi, a shipped model or a checkpoint folder")
    psi = load_heuristic(folder, variant)
    if getattr(psi, "warm_steps", 0) and type(psi).__name__ != "LinearHeuristic":
        print(
            f"compiling the learned heuristic for {inst.num_agents} agents and up to {psi.warm_steps} steps "
            "(before the search's clock; cached on disk for the next run)",
            file=sys.stderr,
        )
    env = inst.meta.get("env") if isinstance(inst.meta, dict) else None
    trained = getattr(psi, "trained_on", None)
    if env and trained and env.split("-")[0] != trained.split("-")[0]:
        print(
            f"warning: the model in {checkpoint} was trained on {trained} instances, this one is {env}", file=sys.stderr
        )
    return psi


def run(inst, a):
    w = parse_w(a.w) if a.w is not None else None
    planner, heuristic, model = a.planner, a.heuristic, None
    if planner == "gt":
        if not a.checkpoint:
            raise InputError("--checkpoint", "--planner gt needs --checkpoint DIR")
        planner, model = "focal", a.checkpoint
    elif heuristic is not None and heuristic not in HEURISTICS:
        model = heuristic
    if model is not None:
        heuristic = learned_psi(inst, model, a.psi)
    spec = registry.get(planner)
    own = settings_from(a, spec)
    if "core" in own:  # the planner's own core, not a CBS option
        a.core = None
    try:
        res = plan(
            inst,
            planner,
            w=w,
            heuristic=heuristic,
            time_limit=a.time_limit,
            node_limit=a.node_limit,
            seed=a.seed,
            options=from_flags(a, planner),
            **own,
        )
    except InputError as exc:  # a flag's value refused by the planner: name the flag
        if exc.field in ("w", *(x.name for x in spec.settings)):
            raise InputError(f"--{exc.field}", exc.message) from None
        raise
    if a.planner == "gt":
        res.planner = "gt"
    if model is not None:  # which model ordered FOCAL, as the user named it
        res.heuristic = f"{res.heuristic}:{model}"
    return res


def _why(inst, res) -> str:
    """Why an infeasible instance is infeasible, naming the agents when their goals are cut off."""
    if res.status != "infeasible":
        return ""
    cut = inst.unreachable_agents()
    if cut:
        who = ", ".join(map(str, cut[:5])) + (" ..." if len(cut) > 5 else "")
        return f" (agent{'s' if len(cut) > 1 else ''} {who}: goal not reachable from the start)"
    return " (proved: no conflict-free solution exists)"


@main_guard
def main(argv=None) -> int:
    p, a = parse(argv)
    inst = load_from_args(p, a)
    res = run(inst, a)
    if res.paths is not None:
        rep = validate(inst, res.paths)
        if not rep.ok or rep.flowtime != res.flowtime:
            print(f"error: internal: {res.planner} returned an invalid solution: {rep.errors[:1]}", file=sys.stderr)
            return 1
    w = "" if res.w is None else f" w={res.w:g}"
    print(
        f"{res.planner}{w}: {res.status}, flowtime {res.flowtime}, makespan {res.makespan}, "
        f"{res.stats.time_s:.3f} s, {res.stats.nodes_expanded} nodes expanded, "
        f"{res.stats.low_level_expansions} low-level expansions{_why(inst, res)}"
    )
    if res.anytime is not None and res.anytime.get("first_time_s") is not None:
        at = res.anytime
        print(
            f"  first solution at {at['first_time_s']:.3f} s (flowtime {at['first_flowtime']}), "
            f"{len(at['improvements']) - 1} improvements, lower bound {at['lower_bound']}, "
            f"{'optimal (proven)' if at['proven'] else 'not proven optimal'}, stopped: {at['stopped']}"
        )
    if a.out:
        write_json_atomic(a.out, res.to_json(inst))
    if res.paths is not None and (a.png or a.gif):
        from search.plotting import animate_solution, plot_solution

        if a.png:
            plot_solution(inst, res.paths, a.png, title=f"{res.planner}: flowtime {res.flowtime}")
        if a.gif:
            animate_solution(inst, res.paths, a.gif)
    return 0 if res.solved else EXIT_UNSOLVED


if __name__ == "__main__":
    sys.exit(main())
