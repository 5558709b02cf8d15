"""The learned heuristic against collision checking, per constraint-tree node.

    python -m benchmarks.heuristic_vs_collision [--checkpoint DIR] [--json OUT.json]

Nodes come from real focal CBS searches on Maze instances with 10 and 20 agents. Per node:
(a) the jitted learned heuristic (graph tokens cached, both children of an expansion in one call),
(b) the vectorised conflict count (``ConflictDetector.table``), (c) a conflict count done pair by
pair and step by step with shapely buffers (buffer both motion segments, then intersect), as in the
authors' implementation; and (a) as a share of the mean time to expand a node in the same search.
For (a) it also reports the floating-point operations XLA counts per node and the rate achieved,
which bounds what any CPU implementation of the same model can reach.
Without ``--checkpoint`` an untrained model of the default size is timed (same cost).
"""

from __future__ import annotations

import argparse
import time
import sys

import jax
import shapely

from experiments.cli import main_guard

from benchmarks.common import machine, table, write_json
from jgt.heuristic import LearnedHeuristic
from jgt.model import GraphTransformer, ModelConfig, init_params
from search.cbs import ConflictBasedSearch
from search.conflicts import ConflictDetector
from search.heuristics import DepthConflicts
from search.instance import random_instance


def shapely_count(instance, paths) -> int:
    pos = instance.roadmap.positions
    r = instance.radii
    horizon = max(len(p) for p in paths)
    at = lambda p, t: pos[p[min(t, len(p) - 1)]]
    count = 0
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            for t in range(1, horizon):
                a = shapely.LineString([at(paths[i], t - 1), at(paths[i], t)]).buffer(r[i])
                b = shapely.LineString([at(paths[j], t - 1), at(paths[j], t)]).buffer(r[j])
                if a.intersects(b):
                    count += 1
                    break
    return count


def sibling_sets(instance, node_limit: int):
    def run():
        return ConflictBasedSearch(instance, w=float("inf"), psi=DepthConflicts(), record_tree=True, time_limit=60,
                                   node_limit=node_limit).solve()
    run()  # compile the conflict kernels first: the timed run is warm
    r = run()
    tree = r.tree
    by_parent = {}
    for n in tree.nodes:
        if n.parent is not None:
            by_parent.setdefault(n.parent.id, []).append(n.id)
    sets = [[tree.paths(k) for k in kids] for kids in by_parent.values()]
    per_node = r.stats.time_s / max(r.stats.nodes_expanded, 1)
    return sets, per_node, r


@main_guard
def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.heuristic_vs_collision")
    ap.add_argument("--checkpoint")
    ap.add_argument("--json")
    ap.add_argument("--node-limit", type=int, default=80)
    ap.add_argument("--shapely-nodes", type=int, default=4)
    a = ap.parse_args(argv)
    if a.checkpoint:
        h = LearnedHeuristic.from_checkpoint(a.checkpoint)
    else:
        cfg = ModelConfig()
        h = LearnedHeuristic(GraphTransformer(cfg), init_params(cfg, jax.random.PRNGKey(0)))
    res = {"machine": machine(), "checkpoint": a.checkpoint, "learned_ms_per_node": {}, "conflict_count_ms_per_node": {},
           "shapely_count_ms_per_node": {}, "expansion_ms": {}, "learned_share_of_expansion": {}, "nodes": {},
           "learned_mflop_per_node": {}, "learned_gflop_per_s": {}}
    rows = []
    for m in (10, 20):
        inst = random_instance("maze", m, 7)
        sets, per_node, r = sibling_sets(inst, a.node_limit)
        h.reset(inst)
        for sol in sets:  # compile every bucket outside the timing
            h.phi(sol)
        t = time.perf_counter()
        n = 0
        for _ in range(3):
            for sol in sets:
                h.phi(sol)
                n += len(sol)
        learned = (time.perf_counter() - t) / n
        flops = sum(h.flops(sol) for sol in sets) / sum(len(sol) for sol in sets)
        det = ConflictDetector.for_instance(inst)
        flat = [p for sol in sets for p in sol]
        for p in flat[:4]:
            det.table(p)
        t = time.perf_counter()
        for _ in range(3):
            for p in flat:
                det.table(p).num_conflicting_pairs
        vec = (time.perf_counter() - t) / (3 * len(flat))
        sample = flat[: a.shapely_nodes]
        t = time.perf_counter()
        for p in sample:
            shapely_count(inst, p)
        sh = (time.perf_counter() - t) / len(sample)
        key = str(m)
        res["learned_ms_per_node"][key] = 1e3 * learned
        res["conflict_count_ms_per_node"][key] = 1e3 * vec
        res["shapely_count_ms_per_node"][key] = 1e3 * sh
        res["expansion_ms"][key] = 1e3 * per_node
        res["learned_share_of_expansion"][key] = learned * 2 / (per_node + learned * 2)
        res["nodes"][key] = len(flat)
        res["learned_mflop_per_node"][key] = flops / 1e6
        res["learned_gflop_per_s"][key] = flops / learned / 1e9
        rows.append([m, len(flat), f"{1e3 * learned:.3f}", f"{flops / 1e6:.0f}", f"{flops / learned / 1e9:.1f}", f"{1e3 * vec:.3f}", f"{1e3 * sh:.1f}",
                     f"{1e3 * per_node:.3f}", f"{100 * res['learned_share_of_expansion'][key]:.0f}%"])
    print(table(rows, ["agents", "nodes", "learned ms/node", "learned MFLOP/node", "GFLOP/s", "vectorised count ms/node", "shapely count ms/node",
                       "expansion ms (without psi)", "learned share of expansion"]))
    write_json(a.json, res)


if __name__ == "__main__":
    sys.exit(main())
