"""The learned heuristic against collision checking, per constraint-tree node.

    python -m benchmarks.heuristic_vs_collision [--checkpoint [NAME=]DIR ...] [--json OUT.json]

Part 1 (each checkpoint, any architecture: paper, fast, linear): focal CBS (w = inf) with the
learned psi on Maze instances of 10, 20 and 26 agents (seeds 7-9, node limit 60 each), warmed up
before the clock as every planner is: the heuristic's time per expansion and its share of the
search time, in the search it guides (the fast architecture's per-path cache only pays off
there). Part 2 (the paper architecture, on the nodes of a (-depth, conflicts) search):

Nodes come from real focal CBS searches on Maze instances with 10 and 20 agents. Per node:
(a) the jitted learned heuristic (graph tokens cached, both children of an expansion in one call),
(b) the vectorised conflict count (``ConflictDetector.table``), (c) a conflict count done pair by
pair and step by step with shapely buffers (buffer both motion segments, then intersect), as in the
authors' implementation; and (a) as a share of the mean time to expand a node in the same search.
For (a) it also reports the floating-point operations XLA counts per node and the rate achieved,
which bounds what any CPU implementation of the same model can reach (an untrained model of
the default size: the same cost as a trained one).
"""

from __future__ import annotations

import argparse
import sys
import time

import jax
import shapely

from benchmarks.common import machine, table, write_json
from experiments.cli import main_guard
from jgt.architectures import init_params
from jgt.heuristic import LearnedHeuristic
from jgt.model import GraphTransformer, ModelConfig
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
        return ConflictBasedSearch(
            instance, w=float("inf"), psi=DepthConflicts(), record_tree=True, time_limit=60, node_limit=node_limit
        ).solve()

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


def share_in_search(h, m: int, seeds, node_limit: int) -> dict:
    """Totals over focal CBS (w = inf) searches guided by ``h``."""
    from jgt.heuristic import TRACE_COUNTS

    tot = {"nodes_expanded": 0, "nodes_generated": 0, "time_s": 0.0, "time_heuristic_s": 0.0, "time_warmup_s": 0.0}
    tot["compilations_in_search"] = 0  # jitted traces between the end of warm-up and the end of a search
    for seed in seeds:
        inst = random_instance("maze", m, seed)
        s = ConflictBasedSearch(inst, w=float("inf"), psi=h, time_limit=120, node_limit=node_limit)
        s.warm_up()
        before = sum(TRACE_COUNTS.values())
        r = s.solve()
        tot["compilations_in_search"] += sum(TRACE_COUNTS.values()) - before
        for k in ("nodes_expanded", "nodes_generated", "time_s", "time_heuristic_s", "time_warmup_s"):
            tot[k] += getattr(r.stats, k)
    tot["heuristic_ms_per_expansion"] = 1e3 * tot["time_heuristic_s"] / max(tot["nodes_expanded"], 1)
    tot["heuristic_share_of_search"] = tot["time_heuristic_s"] / max(tot["time_s"], 1e-9)
    rest = tot["time_s"] - tot["time_heuristic_s"]
    tot["expansion_ms_without_psi"] = 1e3 * rest / max(tot["nodes_expanded"], 1)
    return tot


@main_guard
def main(argv=None):
    from jgt.heuristic import load_heuristic

    ap = argparse.ArgumentParser(prog="python -m benchmarks.heuristic_vs_collision")
    ap.add_argument("--checkpoint", action="append", default=[], metavar="[NAME=]DIR")
    ap.add_argument("--json")
    ap.add_argument("--node-limit", type=int, default=80)
    ap.add_argument("--search-node-limit", type=int, default=60)
    ap.add_argument("--shapely-nodes", type=int, default=4)
    a = ap.parse_args(argv)
    named = [c.split("=", 1) if "=" in c else (c, c) for c in a.checkpoint]
    res = {"machine": machine(), "checkpoints": dict(named), "in_search": {}}
    rows = []
    for name, ck in named:
        h = load_heuristic(ck)
        arch = {"LearnedHeuristic": "paper", "FastHeuristic": "fast", "LinearHeuristic": "linear"}[type(h).__name__]
        res["in_search"][name] = {"arch": arch}
        for m in (10, 20, 26):
            t = share_in_search(h, m, (7, 8, 9), a.search_node_limit)
            res["in_search"][name][str(m)] = t
            rows.append(
                [
                    name,
                    arch,
                    m,
                    t["nodes_expanded"],
                    f"{t['heuristic_ms_per_expansion']:.3f}",
                    f"{t['expansion_ms_without_psi']:.3f}",
                    f"{100 * t['heuristic_share_of_search']:.1f}%",
                    t["compilations_in_search"],
                ]
            )
            print(rows[-1], flush=True)
    if rows:
        print(
            table(
                rows,
                [
                    "model",
                    "arch",
                    "agents",
                    "expansions",
                    "psi ms/expansion",
                    "rest ms/expansion",
                    "psi share of search",
                    "compilations in search",
                ],
            )
        )
    # the shipped (or first) model's share, keyed by agent count
    if named:
        first = res["in_search"][named[0][0]]
        res["learned_share_of_expansion"] = {k: v["heuristic_share_of_search"] for k, v in first.items() if k != "arch"}
    # Part 2: the paper architecture per node, against conflict counting
    cfg = ModelConfig()
    h = LearnedHeuristic(GraphTransformer(cfg), init_params(cfg, jax.random.PRNGKey(0)))
    part2 = {
        "learned_ms_per_node": {},
        "conflict_count_ms_per_node": {},
        "shapely_count_ms_per_node": {},
        "nodes": {},
        "learned_mflop_per_node": {},
        "learned_gflop_per_s": {},
    }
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
        learned = (time.perf_counter() - t) / max(n, 1)
        flops = sum(h.flops(sol) for sol in sets) / max(sum(len(sol) for sol in sets), 1)
        det = ConflictDetector.for_instance(inst)
        flat = [p for sol in sets for p in sol]
        for p in flat[:4]:
            det.table(p)
        t = time.perf_counter()
        for _ in range(3):
            for p in flat:
                _ = det.table(p).num_conflicting_pairs  # the count the search reads
        vec = (time.perf_counter() - t) / max(3 * len(flat), 1)
        sample = flat[: a.shapely_nodes]
        t = time.perf_counter()
        for p in sample:
            shapely_count(inst, p)
        sh = (time.perf_counter() - t) / max(len(sample), 1)
        key = str(m)
        part2["learned_ms_per_node"][key] = 1e3 * learned
        part2["conflict_count_ms_per_node"][key] = 1e3 * vec
        part2["shapely_count_ms_per_node"][key] = 1e3 * sh
        part2["nodes"][key] = len(flat)
        part2["learned_mflop_per_node"][key] = flops / 1e6
        part2["learned_gflop_per_s"][key] = flops / max(learned, 1e-12) / 1e9
        rows.append(
            [
                m,
                len(flat),
                f"{1e3 * learned:.3f}",
                f"{flops / 1e6:.0f}",
                f"{flops / max(learned, 1e-12) / 1e9:.1f}",
                f"{1e3 * vec:.3f}",
                f"{1e3 * sh:.1f}",
            ]
        )
    res["paper_arch_per_node"] = part2
    print(
        table(
            rows,
            [
                "agents",
                "nodes",
                "paper-arch ms/node",
                "MFLOP/node",
                "GFLOP/s",
                "vectorised count ms/node",
                "shapely count ms/node",
            ],
        )
    )
    write_json(a.json, res)


if __name__ == "__main__":
    sys.exit(main())
