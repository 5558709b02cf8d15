"""EECBS on seeded 32 x 32 random grids with 20% blocked cells (the MovingAI random-32-32-20
class, ``search.generators.random_grid``), both low-level cores side by side.

    python -m benchmarks.grid [--agents 100 150] [--seeds 0 1 2 3 4] [--w 1.2]
        [--time-limit 30] [--json OUT.json]

Per instance the two cores run one after the other (python, then compiled), so both meet the
same load. Where both solve, what they found (cost, CT nodes, low-level expansions) must agree.
Reported per agent count: solved by each, and the median search time ratio where both solved.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile

from benchmarks.common import machine, table, write_json
from experiments.cli import AGENTS, main_guard


def run(map_path: str, scen_path: str, agents: int, w: float, time_limit: float, core: str) -> dict:
    from search.formats import load_movingai
    from search.planners import plan

    inst = load_movingai(map_path, scen_path, agents)
    r = plan(inst, "eecbs", w=w, time_limit=time_limit, core=core)
    s = r.stats.to_json()
    return {
        "status": r.status,
        "flowtime": r.flowtime,
        "nodes_expanded": s["nodes_expanded"],
        "low_level_expansions": s["low_level_expansions"],
        "time_s": s["time_s"],
        "time_low_level_s": s["time_low_level_s"],
    }


@main_guard
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.grid", description=__doc__.split("\n\n")[0])
    ap.add_argument("--agents", type=AGENTS, nargs="+", default=[100, 150], help="default: 100 150")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4], help="grid seeds (default: 0-4)")
    ap.add_argument("--w", type=float, default=1.2, help="suboptimality bound (default: 1.2)")
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds per search (default: 30)")
    ap.add_argument("--json", help="write the measurements here")
    a = ap.parse_args(argv)
    from search.generators import write_random_grid

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for m in a.agents:
            for seed in a.seeds:
                d = os.path.join(tmp, f"{m}-{seed}")
                os.makedirs(d)
                map_path, scen_path = write_random_grid(d, 32, 32, 0.2, m, seed)
                rec = {"agents": m, "seed": seed}
                for core in ("python", "compiled"):
                    rec[core] = run(map_path, scen_path, m, a.w, a.time_limit, core)
                both = all(rec[c]["status"] == "solved" for c in ("python", "compiled"))
                keys = ("flowtime", "nodes_expanded", "low_level_expansions")
                rec["same_search"] = (not both) or all(rec["python"][k] == rec["compiled"][k] for k in keys)
                results.append(rec)
                print(
                    f"{m} agents, seed {seed}: python {rec['python']['status']} {rec['python']['time_s']:.2f} s, "
                    f"compiled {rec['compiled']['status']} {rec['compiled']['time_s']:.2f} s",
                    flush=True,
                )
    rows = []
    for m in a.agents:
        rs = [r for r in results if r["agents"] == m]
        solved = {c: sum(r[c]["status"] == "solved" for r in rs) for c in ("python", "compiled")}
        ratios = [
            r["python"]["time_s"] / r["compiled"]["time_s"]
            for r in rs
            if r["python"]["status"] == r["compiled"]["status"] == "solved"
        ]
        med = {
            c: statistics.median([r[c]["time_s"] for r in rs if r[c]["status"] == "solved"] or [float("nan")])
            for c in ("python", "compiled")
        }
        rows.append(
            [
                m,
                f"{solved['python']}/{len(rs)}",
                f"{med['python']:.2f}",
                f"{solved['compiled']}/{len(rs)}",
                f"{med['compiled']:.2f}",
                f"{statistics.median(ratios):.1f}" if ratios else "-",
                "yes" if all(r["same_search"] for r in rs) else "NO",
            ]
        )
    print(
        table(
            rows,
            ["agents", "python solved", "median s", "compiled solved", "median s", "speed-up (both solved)", "same"],
        )
    )
    write_json(a.json, {"machine": machine(), "w": a.w, "time_limit": a.time_limit, "results": results})
    return 0 if all(r["same_search"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
