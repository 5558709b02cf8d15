"""The README's main command: every planner on the default Maze instance, side by side.

    python -m experiments.demo [--env maze] [--agents 8] [--seed 0] [--time-limit 20] [--png demo.png]

Where a shipped model exists for the environment (``jgt.pretrained``), focal CBS with the learned
psi = (-depth, phi) runs too; its jitted scorer is compiled before the clock starts.
"""

from __future__ import annotations

import math
import sys

from experiments.cli import Parser, main_guard
from search.environments import ENV_NAMES
from search.instance import random_instance
from search.planners import plan
from search.validate import validate

RUNS = [
    ("cbs", None, "CBS"),
    ("focal", math.inf, "focal CBS, psi = (-depth, conflicts), w = inf"),
    ("focal", 1.1, "focal CBS, psi = (-depth, conflicts), w = 1.1"),
    ("ecbs", 1.1, "ECBS, w = 1.1"),
    ("eecbs", 1.1, "EECBS, w = 1.1"),
    ("pp", None, "prioritized planning"),
    ("orca", None, "ORCA"),
]


@main_guard
def main(argv=None) -> int:
    p = Parser(prog="python -m experiments.demo", description=__doc__.splitlines()[0])
    p.add_argument("--env", default="maze", choices=ENV_NAMES)
    p.add_argument("--agents", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit", type=float, default=20.0)
    p.add_argument("--png", default="demo.png")
    a = p.parse_args(argv)
    if a.agents < 1 or a.time_limit <= 0:
        p.error("--agents must be >= 1 and --time-limit positive")
    inst = random_instance(a.env, a.agents, a.seed)
    print(
        f"{a.env} seed {a.seed}: {a.agents} agents, {inst.roadmap.num_vertices} vertices, "
        f"{inst.roadmap.num_edges} directed edges, radius {inst.radius:.4f}, time limit {a.time_limit:g} s\n"
    )
    runs = [(planner, w, label, None) for planner, w, label in RUNS]
    from jgt.pretrained import names

    if a.env in names():
        from jgt.heuristic import LearnedHeuristic

        h = LearnedHeuristic.from_checkpoint(a.env)  # the planner compiles it before its clock
        runs[3:3] = [("focal", w, f"focal CBS, learned psi = (-depth, phi), w = {w:g}", h) for w in (math.inf, 1.1)]
    rows, best = [], None
    for planner, w, label, psi in runs:
        r = plan(inst, planner, w=w, time_limit=a.time_limit, **({"heuristic": psi} if psi else {}))
        valid = "own check" if planner == "orca" and r.solved else ""
        if r.paths is not None:
            rep = validate(inst, r.paths)
            valid = "yes" if rep.ok else "NO"
            if rep.ok and (best is None or r.flowtime < best[1].flowtime):
                best = (label, r)
        rows.append(
            [
                label,
                r.status,
                r.flowtime if r.flowtime is not None else "-",
                f"{r.stats.time_s:.3f}",
                r.stats.nodes_expanded,
                valid or "-",
            ]
        )
    head = ["planner", "status", "flowtime", "time s", "nodes", "valid"]
    w = [max(len(str(x[k])) for x in rows + [head]) for k in range(len(head))]
    for r in [head] + rows:
        print("  ".join(str(c).ljust(w[k]) for k, c in enumerate(r)))
    if best is not None:
        from search.plotting import plot_solution

        plot_solution(inst, best[1].paths, a.png, title=f"{best[0]}: flowtime {best[1].flowtime}")
        print(f"\nwrote {a.png} ({best[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
