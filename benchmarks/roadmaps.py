"""Time to build the paper's roadmaps (1000 vertices) and whole instances.

python -m benchmarks.roadmaps [--json OUT.json] [--seeds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import machine, table, write_json
from search.environments import make_environment
from search.instance import random_instance
from search.roadmap import ROADMAP_DEFAULTS, build_roadmap


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.roadmaps")
    ap.add_argument("--json")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--vertices", type=int, default=1000)
    a = ap.parse_args(argv)
    res = {"machine": machine(), "vertices": a.vertices}
    rows = []
    for env in ("maze", "box"):
        build, whole, edges = [], [], []
        for s in range(a.seeds):
            e = make_environment(env, s)
            t = time.perf_counter()
            rm = build_roadmap(e.workspace, e.radius, a.vertices, rng=np.random.default_rng(s), **ROADMAP_DEFAULTS[env])
            build.append(time.perf_counter() - t)
            edges.append(rm.num_edges)
            t = time.perf_counter()
            random_instance(env, 10 if env == "maze" else 5, s, a.vertices)
            whole.append(time.perf_counter() - t)
        res[env] = {
            "roadmap_s_median": float(np.median(build)),
            "roadmap_s_max": float(np.max(build)),
            "instance_s_median": float(np.median(whole)),
            "directed_edges_mean": float(np.mean(edges)),
        }
        rows.append(
            [env, f"{np.median(build):.3f}", f"{np.max(build):.3f}", f"{np.median(whole):.3f}", f"{np.mean(edges):.0f}"]
        )
    print(table(rows, ["env", "roadmap s (median)", "roadmap s (max)", "whole instance s (median)", "directed edges"]))
    write_json(a.json, res)


if __name__ == "__main__":
    main()
