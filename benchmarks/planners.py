"""Planner benchmark on seeded Maze (8, 12 agents) and Box (4, 6 agents) instances.

    python -m benchmarks.planners [--json OUT.json] [--seeds 3] [--time-limit 20]

Per planner and setting: success rate, mean flowtime over solved runs, mean time (failures count
at their time), high-level nodes per second and low-level expansions per second (over the time
spent in the low level). Memory per constraint-tree node is measured with tracemalloc on CBS
trees and reported next to the mean replanned path length.
"""

from __future__ import annotations

import argparse
import math
import tracemalloc

import numpy as np

from benchmarks.common import machine, table, write_json
from search.cbs import ConflictBasedSearch
from search.instance import random_instance
from search.planners import plan
from search.validate import validate

SETTINGS = [("maze", 8), ("maze", 12), ("box", 4), ("box", 6)]
PLANNERS = [("cbs", None), ("focal", math.inf), ("focal", 1.1), ("ecbs", 1.1), ("pp", None), ("orca", None)]


def node_memory(env: str, m: int, seed: int, time_limit: float):
    inst = random_instance(env, m, seed)
    s = ConflictBasedSearch(inst, record_tree=True, time_limit=time_limit)
    s.root()  # compile and warm the detector outside the measurement
    s = ConflictBasedSearch(inst, record_tree=True, time_limit=time_limit)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    r = s.solve()
    held = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    nodes = s.nodes
    steps = np.mean([len(n.path) for n in nodes if n.path is not None]) if len(nodes) > 1 else 0.0
    return {"env": env, "agents": m, "nodes": len(nodes), "bytes_per_node": held / max(len(nodes), 1),
            "mean_replanned_path_steps": float(steps), "status": r.status}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.planners")
    ap.add_argument("--json")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=20.0)
    a = ap.parse_args(argv)
    plan(random_instance("maze", 3, 0), "cbs", time_limit=10)  # JIT warm-up
    results, rows = [], []
    for env, m in SETTINGS:
        for planner, w in PLANNERS:
            runs = []
            for seed in range(a.seeds):
                inst = random_instance(env, m, seed)
                r = plan(inst, planner, w=w, time_limit=a.time_limit, seed=seed)
                if r.paths is not None:
                    assert validate(inst, r.paths).ok
                runs.append(r)
            st = [r.stats for r in runs]
            ok = [r for r in runs if r.solved]
            t_ll = sum(s.time_low_level_s for s in st)
            rec = {"env": env, "agents": m, "planner": planner, "w": w if w is None or w < math.inf else "inf",
                   "success": len(ok) / len(runs),
                   "flowtime_mean": float(np.mean([r.flowtime for r in ok])) if ok else None,
                   "time_s_mean": float(np.mean([s.time_s for s in st])),
                   "hl_nodes_per_s": sum(s.nodes_expanded for s in st) / max(sum(s.time_s for s in st), 1e-9),
                   "ll_expansions_per_s": sum(s.low_level_expansions for s in st) / t_ll if t_ll > 0 else None,
                   "time_split_s": {k: float(np.mean([getattr(s, k) for s in st])) for k in
                                    ("time_low_level_s", "time_conflicts_s", "time_heuristic_s", "time_other_s")}}
            results.append(rec)
            label = planner + ("" if w is None else f" w={rec['w']}")
            rows.append([f"{env} {m}", label, f"{rec['success']:.2f}",
                         "-" if rec["flowtime_mean"] is None else f"{rec['flowtime_mean']:.1f}",
                         f"{rec['time_s_mean']:.2f}", f"{rec['hl_nodes_per_s']:.0f}",
                         "-" if rec["ll_expansions_per_s"] is None else f"{rec['ll_expansions_per_s']:.0f}"])
            print(rows[-1], flush=True)
    mem = [node_memory("maze", 12, 0, 10.0), node_memory("maze", 20, 1, 10.0)]
    print()
    print(table(rows, ["setting", "planner", "success", "flowtime", "time s", "HL nodes/s", "LL expansions/s"]))
    print()
    print(table([[f"{x['env']} {x['agents']}", x["nodes"], f"{x['bytes_per_node']:.0f}",
                  f"{x['mean_replanned_path_steps']:.1f}"] for x in mem],
                ["CBS tree", "nodes", "bytes per node", "mean replanned path steps"]))
    write_json(a.json, {"machine": machine(), "seeds": a.seeds, "time_limit_s": a.time_limit,
                        "results": results, "node_memory": mem})


if __name__ == "__main__":
    main()
