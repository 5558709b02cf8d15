"""The compiled low level against the Python reference, on identical trees.

    python -m benchmarks.core [--repeats 3] [--cases maze12 maze16 ...] [--json OUT.json]

Each case is one search of ``benchmarks.same_trees``'s cases (a sweep test instance, a node
limit), run with ``core="python"`` and ``core="compiled"`` alternately in this process, each
planner at its default preset. What the searches did (status, cost, CT nodes, low-level calls
and expansions) must agree, or the command fails. Reported per case, as medians over the
repeats: low-level expansions per second of low-level time, CT nodes per second of search time,
and the ratios compiled / python.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys

from benchmarks.common import CASES, machine, table, write_json
from experiments.cli import main_guard
from search.errors import InputError

SAME = ("status", "flowtime", "nodes_expanded", "nodes_generated", "low_level_calls", "low_level_expansions")


def run_case(name: str, core: str) -> dict:
    from experiments.runs import instance_seed
    from search.instance import random_instance
    from search.planners import plan

    env, m, k, planner, w, heuristic, node_limit = CASES[name]
    seed = instance_seed(0, m, k)
    inst = random_instance(env, m, seed, 1000)
    kw: dict = {"time_limit": 600.0, "node_limit": node_limit, "seed": seed % 2**31, "core": core}
    if w is not None:
        kw["w"] = math.inf if w == "inf" else w
    if heuristic is not None:
        kw["heuristic"] = heuristic
    res = plan(inst, planner, **kw)
    s = res.stats.to_json()
    return {
        "status": res.status,
        "flowtime": res.flowtime,
        **{k: s[k] for k in SAME[2:]},
        "time_s": s["time_s"],
        "time_low_level_s": s["time_low_level_s"],
        "options": res.options,
    }


@main_guard
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.core", description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="runs of each core per case (default: 3)")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES), help="default: all")
    ap.add_argument("--json", help="write the measurements here")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        raise InputError("--repeats", "must be at least 1")
    results = []
    for name in a.cases:
        runs: dict[str, list] = {"python": [], "compiled": []}
        for _ in range(a.repeats):
            for core in ("python", "compiled"):
                runs[core].append(run_case(name, core))
        first = runs["python"][0]
        same = all({f: r[f] for f in SAME} == {f: first[f] for f in SAME} for rs in runs.values() for r in rs)

        def med(core, key):
            return statistics.median(r[key] for r in runs[core])

        rec = {"case": name, "spec": CASES[name], "same_search": same, "runs": runs}
        for core in runs:
            rec[core] = {
                "time_s": med(core, "time_s"),
                "time_low_level_s": med(core, "time_low_level_s"),
                "low_level_expansions_per_s": first["low_level_expansions"] / med(core, "time_low_level_s"),
                "ct_nodes_per_s": first["nodes_expanded"] / med(core, "time_s"),
            }
        rec["low_level_speedup"] = rec["python"]["time_low_level_s"] / rec["compiled"]["time_low_level_s"]
        rec["search_speedup"] = rec["python"]["time_s"] / rec["compiled"]["time_s"]
        results.append(rec)
        print(
            f"{name}: {'same search' if same else 'SEARCHES DIFFER'}, low level {rec['low_level_speedup']:.1f}x, "
            f"search {rec['search_speedup']:.2f}x",
            flush=True,
        )
    rows = [
        [
            r["case"],
            r["runs"]["python"][0]["nodes_expanded"],
            "yes" if r["same_search"] else "NO",
            f"{r['python']['low_level_expansions_per_s'] / 1e3:.0f}k",
            f"{r['compiled']['low_level_expansions_per_s'] / 1e3:.0f}k",
            f"{r['low_level_speedup']:.1f}",
            f"{r['python']['ct_nodes_per_s']:.0f}",
            f"{r['compiled']['ct_nodes_per_s']:.0f}",
            f"{r['search_speedup']:.2f}",
        ]
        for r in results
    ]
    print(
        table(
            rows,
            ["case", "CT nodes", "same", "LL exp/s py", "LL exp/s compiled", "x", "nodes/s py", "nodes/s comp.", "x"],
        )
    )
    write_json(a.json, {"machine": machine(), "repeats": a.repeats, "results": results})
    if not all(r["same_search"] for r in results):
        print("error: the two cores search differently", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
