"""The same searches on two commits: are the trees identical, and how does the time compare?

    python -m benchmarks.same_trees --baseline REV [--repeats 3] [--cases maze12 box6 ...]
        [--json OUT.json]
    python -m benchmarks.same_trees --baseline REV --nodes

``--nodes`` compares every CT node (parent, replanned agent, cost, bound, conflicts, path) of
small searches over the presets (paper, icbs, strongest, meta-agents), focal CBS, ECBS and EECBS,
the three conflict models and both cores, for a change that rewrites search code.

For a change meant to make the planners faster without changing what they do. Each case is one
search with a node limit on a sweep test instance (``experiments.sweep``'s seeds, sweep seed 0).
The baseline is checked out into a temporary git worktree; every run is a fresh process (the
current tree's and the baseline's alternate, ``--repeats`` times each), so both pay the same
start-up and caches start cold. What a search did (status, flowtime, proved bound, CT nodes,
low-level calls and expansions) must agree between the two commits, or the command fails; the
time is compared as the ratio of medians of the search's own clock (start-up excluded).
Run it on an otherwise idle core (``taskset -c 1 ...``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from benchmarks.common import CASES, table, write_json
from experiments.cli import main_guard
from search.errors import InputError

# what must be identical between the commits
SAME = (
    "status",
    "flowtime",
    "lower_bound",
    "nodes_expanded",
    "nodes_generated",
    "low_level_calls",
    "low_level_expansions",
)

# Run in the tree under test (``python -c``), so it may use only what both commits have.
WORKER = r"""
import json, math, sys
from search.instance import random_instance
from search.planners import plan
env, m, seed, planner, w, heuristic, node_limit = json.loads(sys.argv[1])
inst = random_instance(env, m, seed, 1000)
kw = {} if heuristic is None else {"heuristic": heuristic}
w = math.inf if w == "inf" else w
kw.update(w=w, time_limit=600.0, node_limit=node_limit, seed=seed % 2**31)
try:  # the options every commit ran by default before presets (a commit without them: TypeError/InputError)
    res = plan(inst, planner, **kw, **({"options": "icbs"} if planner in ("cbs", "focal") else {}))
except Exception as exc:
    if "options" not in str(exc):
        raise
    res = plan(inst, planner, **kw)
s = res.stats.to_json()
print(json.dumps({"status": res.status, "flowtime": res.flowtime, "lower_bound": res.lower_bound,
    **{k: s[k] for k in ("nodes_expanded", "nodes_generated", "low_level_calls", "low_level_expansions",
    "time_s", "time_low_level_s")}}))
"""


# ``--nodes``: every CT node of small searches over the presets, the three conflict models and
# both cores (what the tree holds, node for node: parent, agent, cost, bound, conflicts, path)
NODES_WORKER = r"""
import json
from search.instance import random_instance
from search.cbs import ConflictBasedSearch
from search.ecbs import ECBS, EECBS
out = {}
runs = [("cbs-" + p, ConflictBasedSearch, dict(options=p)) for p in ("paper", "icbs", "strongest")]
runs += [("cbs-merge", ConflictBasedSearch, dict(options="strongest", merge=1))]
runs += [("focal", ConflictBasedSearch, dict(w=1.1)), ("ecbs", ECBS, dict(w=1.1)), ("eecbs", EECBS, dict(w=1.1))]
for model in ("swept", "kinematic", "graph"):
    for env, m, seed in (("maze", 8, 3), ("box", 4, 2)):
        inst = random_instance(env, m, seed, num_vertices=300, conflict_model=model)
        for core in ("python", "compiled"):
            for name, cls, kw in runs:
                s = cls(inst, record_tree=True, node_limit=60, time_limit=600, core=core, **kw)
                r = s.solve()
                nodes = [(n.id, -1 if n.parent is None else n.parent.id, n.agent, n.cost, n.lb, n.num_conflicts,
                          None if n.path is None else [int(v) for v in n.path]) for n in s.nodes]
                st = r.stats
                out[f"{model}/{env}/{core}/{name}"] = [r.status, r.flowtime, r.lower_bound, st.nodes_expanded,
                                                       st.low_level_calls, st.low_level_expansions, nodes]
print(json.dumps(out))
"""


def _nodes(tree: str) -> dict:
    env = dict(os.environ, PYTHONPATH=tree)
    p = subprocess.run([sys.executable, "-c", NODES_WORKER], cwd=tree, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["no message"])[-1]
        raise InputError("--baseline", f"the node comparison failed in {tree}: {last}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _run(tree: str, args: list) -> dict:
    env = dict(os.environ, PYTHONPATH=tree)
    p = subprocess.run(
        [sys.executable, "-c", WORKER, json.dumps(args)], cwd=tree, env=env, capture_output=True, text=True
    )
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["no message"])[-1]
        raise InputError("--baseline", f"a search failed in {tree} (a commit without this API?): {last}")
    return json.loads(p.stdout.strip().splitlines()[-1])


@main_guard
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.same_trees")
    ap.add_argument("--baseline", required=True, help="git revision to compare with")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--json")
    ap.add_argument(
        "--nodes",
        action="store_true",
        help="instead: every CT node of small searches over the presets, the three conflict models and both cores",
    )
    a = ap.parse_args(argv)
    if a.repeats < 1:
        raise InputError("--repeats", "must be at least 1")
    from experiments.runs import instance_seed

    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    rev = subprocess.run(
        ["git", "rev-parse", "--verify", a.baseline + "^{commit}"], cwd=here, capture_output=True, text=True
    )
    if rev.returncode != 0:
        raise InputError("--baseline", f"{a.baseline!r} is not a commit of this repository")
    base_sha = rev.stdout.strip()
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True).stdout.strip()
    # uncommitted changes to Python files (what runs), not to results or documents
    status = ["git", "status", "--porcelain", "--untracked-files=no", "--", "*.py"]
    dirty = bool(subprocess.run(status, cwd=here, capture_output=True, text=True).stdout.strip())
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        base = os.path.join(tmp, "baseline")
        subprocess.run(
            ["git", "worktree", "add", "--detach", base, base_sha], cwd=here, check=True, capture_output=True
        )
        try:
            if a.nodes:
                old, new = _nodes(base), _nodes(here)
                differ = sorted(k for k in old if old[k] != new.get(k))
                count = sum(len(v[-1]) for v in old.values())
                print(f"{len(old)} searches, {count} CT nodes: " + (f"DIFFER in {differ}" if differ else "identical"))
                return 1 if differ else 0
            for name in a.cases:
                env, m, k, planner, w, heuristic, nl = CASES[name]
                args = [env, m, instance_seed(0, m, k), planner, w, heuristic, nl]
                runs: dict[str, list] = {"baseline": [], "current": []}
                for _ in range(a.repeats):
                    runs["baseline"].append(_run(base, args))
                    runs["current"].append(_run(here, args))
                first = runs["baseline"][0]
                same = all({f: r[f] for f in SAME} == {f: first[f] for f in SAME} for rs in runs.values() for r in rs)
                tb = statistics.median(r["time_s"] for r in runs["baseline"])
                tc = statistics.median(r["time_s"] for r in runs["current"])
                rec = {
                    "case": name,
                    "spec": CASES[name],
                    "same_search": same,
                    "baseline_s": tb,
                    "current_s": tc,
                    "speedup": tb / tc if tc > 0 else None,
                    "runs": runs,
                }
                results.append(rec)
                verdict = "same search" if same else "SEARCHES DIFFER"
                print(f"{name}: {verdict}, {tb:.2f} s -> {tc:.2f} s ({tb / tc:.2f}x)", flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", base], cwd=here, capture_output=True)
    rows = [
        [
            r["case"],
            r["runs"]["current"][0]["nodes_expanded"],
            "yes" if r["same_search"] else "NO",
            f"{r['baseline_s']:.2f}",
            f"{r['current_s']:.2f}",
            f"{r['speedup']:.2f}",
        ]
        for r in results
    ]
    print(table(rows, ["case", "CT nodes", "same search", "baseline s", "current s", "speed-up"]))
    write_json(
        a.json,
        {
            "baseline": base_sha,
            "current": head,
            "current_has_uncommitted_changes": dirty,
            "repeats": a.repeats,
            "results": results,
        },
    )
    if not all(r["same_search"] for r in results):
        print("error: the two commits search differently", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
