"""Re-validate a sweep's solved runs from its files alone.

    python -m experiments.recheck OUT [OUT ...]

Each run JSON names its instance (environment, seed, agent and vertex counts); the instance is
rebuilt with ``search.instance.random_instance`` and the stored paths are checked by the
independent validator (``search.validate``): every path starts and ends where it must, uses only
roadmap edges and waits, and no two agents collide under the instance's conflict model. The
recorded flowtime and makespan must be those of the paths, and a bounded planner's flowtime at
most w times CBS's on the same instance. Runs written before runs kept their paths are counted
apart (they can only be re-run). Exit 0 when every checked run passes, 1 otherwise, 2 on bad
input.
"""

from __future__ import annotations

import math
import sys

from experiments.cli import Parser, main_guard
from experiments.runs import instance_recipe, load_runs, optimal_spec


def recheck(out: str, skip_damaged: bool = False) -> dict:
    """``{"checked", "without_paths", "failures": [(spec, agents, k, why)]}`` for sweep ``out``."""
    from search.instance import random_instance
    from search.validate import validate

    cfg, runs = load_runs(out, skip_damaged)
    instances: dict = {}
    cbs_flowtime: dict = {}
    checked, without, failures = 0, 0, []
    for r in sorted(runs, key=lambda r: not optimal_spec(r["spec"])):  # CBS first: the optimum for the bounds
        if r["status"] != "solved":
            continue
        key = (r["spec"], r["agents"], r["k"])
        if "paths" not in r:
            without += 1
            continue
        recipe = instance_recipe(r, cfg)
        if recipe not in instances:
            instances[recipe] = random_instance(*recipe)
        inst = instances[recipe]
        checked += 1
        try:
            rep = validate(inst, r["paths"])
        except Exception as exc:  # a malformed path list is a failed check, not a crash
            failures.append((*key, f"unreadable paths ({exc})"))
            continue
        if not rep.ok:
            failures.append((*key, rep.errors[0] if rep.errors else "rejected"))
            continue
        if rep.flowtime != r["flowtime"] or (r.get("makespan") is not None and rep.makespan != r["makespan"]):
            failures.append(
                (
                    *key,
                    f"recorded flowtime {r['flowtime']} / makespan {r.get('makespan')}, "
                    f"paths give {rep.flowtime} / {rep.makespan}",
                )
            )
            continue
        if optimal_spec(r["spec"]):
            cbs_flowtime[(r["agents"], r["k"])] = rep.flowtime
            continue
        w = r.get("w")
        opt = cbs_flowtime.get((r["agents"], r["k"]))
        if opt is not None and w not in (None, "inf") and not math.isinf(float(w)):
            if rep.flowtime > float(w) * opt + 1e-9:
                failures.append((*key, f"flowtime {rep.flowtime} > {w} x CBS's {opt}"))
    return {"checked": checked, "without_paths": without, "failures": failures}


def parse(argv):
    p = Parser(prog="python -m experiments.recheck", description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="+", metavar="OUT", help="sweep folders (experiments.sweep --out)")
    p.add_argument(
        "--skip-damaged",
        action="store_true",
        help="read the intact runs of a damaged run file (default: refuse it, naming the damage)",
    )
    return p.parse_args(argv)


@main_guard
def main(argv=None) -> int:
    a = parse(argv)
    bad = 0
    for out in a.out:
        res = recheck(out, a.skip_damaged)
        print(
            f"{out}: {res['checked']} solved runs re-validated, {len(res['failures'])} failed, "
            f"{res['without_paths']} written without paths (not checkable)"
        )
        for spec, m, k, why in res["failures"]:
            print(f"  {spec} {m}-{k}: {why}")
        bad += len(res["failures"])
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
