"""Which agents make an instance hard for CBS: pair costs, then the smallest growing cluster
that CBS cannot solve alone.

    python -m benchmarks.hard_core --env maze --agents 12 --seed 5 [--vertices 1000]
        [--pair-node-limit 5000] [--pair-time-limit 20] [--time-limit 60] [--wdg]
        [--json OUT.json]

A diagnostic for the instances CBS times out on (``search`` only; no learned model). First every
pair of agents is solved alone by two-agent CBS (every default improvement on): its extra cost
over the two shortest paths, exact where the search finished within the pair limits, else the
proven lower bound (marked ``>=``). Then a cluster grows from the pair with the largest extra
cost, one agent at a time (the one whose pairs with the cluster cost the most), each cluster
solved alone by CBS (``--wdg``: with the WDG heuristic) within ``--time-limit``, until one is
not solved or every agent with a costly pair is in. The first unsolved cluster is the instance's
hard core: those agents alone already defeat CBS, whatever the others do.
"""

from __future__ import annotations

import argparse
import itertools
import sys

from benchmarks.common import legacy_options, shortest_lengths, table, write_json
from experiments.cli import Parser, main_guard, seed_int, time_limit


def pair_costs(inst, shortest: list[int], node_limit: int, limit: float) -> list[dict]:
    from search.cbs import ConflictBasedSearch

    out = []
    for i, j in itertools.combinations(range(inst.num_agents), 2):
        sub = inst.with_agent_subset([i, j])
        r = ConflictBasedSearch(sub, time_limit=limit, node_limit=node_limit, options="icbs").solve()
        bound = r.flowtime if r.status == "solved" else r.lower_bound
        out.append(
            {
                "agents": [i, j],
                "status": r.status,
                "exact": r.status == "solved",
                "extra": None if bound is None else int(bound) - shortest[i] - shortest[j],
                "nodes": r.stats.nodes_expanded,
                "time_s": r.stats.time_s,
            }
        )
    return out


def grow(pairs: list[dict]) -> list[list[int]]:
    """Clusters of growing size: the costliest pair, then each time the agent whose pairs with
    the cluster add up to the largest extra cost (ties: the lower index)."""
    cost = {tuple(p["agents"]): p["extra"] or 0 for p in pairs}
    costly = [p for p in pairs if (p["extra"] or 0) > 0]
    if not costly:
        return []
    first = max(costly, key=lambda p: (p["extra"], [-a for a in p["agents"]]))["agents"]
    cluster, out = list(first), [list(first)]
    members = {a for p in costly for a in p["agents"]}
    while True:
        rest = sorted(members - set(cluster))
        gain = {a: sum(cost.get((min(a, b), max(a, b)), 0) for b in cluster) for a in rest}
        gain = {a: g for a, g in gain.items() if g > 0}
        if not gain:
            return out
        best = max(gain, key=lambda a: (gain[a], -a))
        cluster = sorted(cluster + [best])
        out.append(cluster)


def solve_cluster(inst, shortest: list[int], agents: list[int], limit: float, wdg: bool) -> dict:
    from search.planners import plan

    sub = inst.with_agent_subset(agents)
    r = plan(sub, "cbs", time_limit=limit, options=legacy_options("cbs", {"wdg": wdg}))
    return {
        "agents": agents,
        "status": r.status,
        "root": sum(shortest[a] for a in agents),
        "flowtime": r.flowtime,
        "lower_bound": r.lower_bound,
        "nodes": r.stats.nodes_expanded,
        "time_s": r.stats.time_s,
    }


def parse(argv) -> argparse.Namespace:
    p = Parser(prog="python -m benchmarks.hard_core", description=__doc__.split("\n\n")[0])
    p.add_argument("--env", choices=["maze", "box"], default="maze")
    p.add_argument("--agents", type=int, required=True)
    p.add_argument("--seed", type=seed_int, required=True)
    p.add_argument("--vertices", type=int, default=1000)
    p.add_argument("--pair-node-limit", type=int, default=5000)
    p.add_argument("--pair-time-limit", type=time_limit, default=20.0)
    p.add_argument("--time-limit", type=time_limit, default=60.0)
    p.add_argument("--wdg", action="store_true", help="solve the clusters with the WDG heuristic")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    if a.agents < 2 or a.vertices < 2 or a.pair_node_limit < 1:
        p.error("--agents and --vertices must be at least 2, --pair-node-limit at least 1")
    return a


@main_guard
def main(argv=None) -> int:
    from search.instance import random_instance

    a = parse(argv)
    inst = random_instance(a.env, a.agents, a.seed, a.vertices)
    shortest = shortest_lengths(inst)
    root = sum(shortest)
    pairs = pair_costs(inst, shortest, a.pair_node_limit, a.pair_time_limit)
    costly = sorted((p for p in pairs if (p["extra"] or 0) > 0), key=lambda p: -p["extra"])
    print(f"{a.env} {a.agents} agents, seed {a.seed}: root bound {root}; pairs with a cost alone:")
    rows = [
        [f"{i}, {j}", ("" if p["exact"] else ">= ") + str(p["extra"]), p["nodes"], f"{p['time_s']:.2f}"]
        for p in costly
        for i, j in [p["agents"]]
    ]
    print(table(rows, ["pair", "extra cost", "CT nodes", "time s"]))
    clusters = []
    for agents in grow(pairs):
        c = solve_cluster(inst, shortest, agents, a.time_limit, a.wdg)
        clusters.append(c)
        if c["status"] != "solved":
            break
    rows = [
        [
            ", ".join(map(str, c["agents"])),
            c["status"],
            c["root"],
            c["flowtime"] if c["status"] == "solved" else f">= {c['lower_bound']:g}",
            c["nodes"],
            f"{c['time_s']:.1f}",
        ]
        for c in clusters
    ]
    print(f"\nclusters, each alone (CBS{' + WDG' if a.wdg else ''}, {a.time_limit:g} s):")
    print(table(rows, ["agents", "status", "root bound", "flowtime", "CT nodes", "time s"]))
    hard = next((c["agents"] for c in clusters if c["status"] != "solved"), None)
    print(f"\nhard core: {hard}" if hard else "\nevery cluster solved alone")
    write_json(
        a.json,
        {
            "env": a.env,
            "agents": a.agents,
            "seed": a.seed,
            "vertices": a.vertices,
            "wdg": a.wdg,
            "time_limit_s": a.time_limit,
            "root": root,
            "pairs": pairs,
            "clusters": clusters,
            "hard_core": hard,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
