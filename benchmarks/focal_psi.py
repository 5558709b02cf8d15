"""A learned FOCAL order's cost inside ECBS and EECBS: its time per expansion and its share of
the search, with the node features computed by the compiled core (``jgt.linear.candidates_features``)
and by the NumPy reference (``jgt.linear.reference_features``), side by side.

    python -m benchmarks.focal_psi --checkpoint DIR [--agents 20 24 26] [--seeds 7 8 9]
        [--node-limit 300] [--repeats 2] [--json OUT.json]

Both psi give bit-identical phi, so each pair of searches expands the same constraint tree (the
benchmark checks that the node counts agree); runs alternate between the two, ``--repeats`` times,
and each setting reports medians. A linear checkpoint (the FOCAL-label model,
``experiments/results/ecbs-focal/maze-ecbs-focal-linear``) is what ECBS and EECBS were evaluated with.
"""

from __future__ import annotations

import argparse
import statistics
import sys

import numpy as np

from benchmarks.common import machine, table, write_json
from experiments.cli import main_guard
from jgt.linear import LinearHeuristic, reference_features
from search.ecbs import ECBS, EECBS
from search.instance import random_instance


class NumpyFeatures(LinearHeuristic):
    """The same psi, its features from the NumPy reference (one batch per expansion)."""

    def phi(self, candidates):
        f = reference_features(candidates)
        return np.array([row @ self.w + self.b for row in f], np.float32)


def one(planner, inst, h, w: float, node_limit: int):
    cls = {"ecbs": ECBS, "eecbs": EECBS}[planner]
    s = cls(inst, w=w, psi=h, node_limit=node_limit, time_limit=120)
    s.warm_up()
    r = s.solve()
    return r.stats


@main_guard
def main(argv=None):
    from jgt.checkpoints import load_model

    ap = argparse.ArgumentParser(prog="python -m benchmarks.focal_psi")
    ap.add_argument("--checkpoint", required=True, metavar="DIR", help="a linear model (arch linear)")
    ap.add_argument("--env", default="maze")
    ap.add_argument("--agents", type=int, nargs="+", default=[20, 24, 26])
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 8, 9])
    ap.add_argument("--planners", nargs="+", default=["ecbs", "eecbs"], choices=["ecbs", "eecbs"])
    ap.add_argument("--w", type=float, default=1.1)
    ap.add_argument("--node-limit", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    _, params, config = load_model(a.checkpoint)
    if config["model"].get("arch") != "linear":
        ap.error(f"--checkpoint {a.checkpoint}: a linear model is needed, got arch {config['model'].get('arch')!r}")
    variants = {"compiled": LinearHeuristic(params, "phi"), "numpy": NumpyFeatures(params, "phi")}
    res: dict = {"machine": machine(), "checkpoint": a.checkpoint, "w": a.w, "node_limit": a.node_limit, "runs": []}
    rows = []
    for planner in a.planners:
        for m in a.agents:
            tot: dict = {v: {"nodes": 0, "time_s": [], "psi_s": []} for v in variants}
            for seed in a.seeds:
                inst = random_instance(a.env, m, seed)
                per = {v: {"time_s": [], "psi_s": [], "nodes": None} for v in variants}
                for _ in range(a.repeats):
                    for v, h in variants.items():
                        st = one(planner, inst, h, a.w, a.node_limit)
                        if per[v]["nodes"] is None:
                            per[v]["nodes"] = st.nodes_expanded
                        per[v]["time_s"].append(st.time_s)
                        per[v]["psi_s"].append(st.time_heuristic_s)
                if per["compiled"]["nodes"] != per["numpy"]["nodes"]:
                    raise SystemExit(f"{planner} {m} agents seed {seed}: the two psi expanded different trees")
                for v in variants:
                    tot[v]["nodes"] += per[v]["nodes"]
                    tot[v]["time_s"].append(statistics.median(per[v]["time_s"]))
                    tot[v]["psi_s"].append(statistics.median(per[v]["psi_s"]))
            rec = {"planner": planner, "agents": m, "expansions": tot["compiled"]["nodes"]}
            for v in variants:
                t, p = sum(tot[v]["time_s"]), sum(tot[v]["psi_s"])
                rec[v] = {
                    "time_s": t,
                    "psi_s": p,
                    "psi_ms_per_expansion": 1e3 * p / max(rec["expansions"], 1),
                    "rest_ms_per_expansion": 1e3 * (t - p) / max(rec["expansions"], 1),
                    "psi_share": p / max(t, 1e-12),
                }
            rec["psi_ratio"] = rec["compiled"]["psi_s"] / max(rec["numpy"]["psi_s"], 1e-12)
            rec["search_ratio"] = rec["compiled"]["time_s"] / max(rec["numpy"]["time_s"], 1e-12)
            res["runs"].append(rec)
            rows.append(
                [
                    planner,
                    m,
                    rec["expansions"],
                    f"{rec['numpy']['psi_ms_per_expansion']:.3f}",
                    f"{rec['compiled']['psi_ms_per_expansion']:.3f}",
                    f"{rec['compiled']['rest_ms_per_expansion']:.2f}",
                    f"{100 * rec['numpy']['psi_share']:.1f}%",
                    f"{100 * rec['compiled']['psi_share']:.1f}%",
                    f"{rec['search_ratio']:.2f}",
                ]
            )
            print(rows[-1], flush=True)
    print(
        table(
            rows,
            [
                "planner",
                "agents",
                "expansions",
                "psi ms/exp (NumPy)",
                "psi ms/exp (compiled)",
                "rest ms/exp",
                "psi share (NumPy)",
                "psi share (compiled)",
                "search time compiled / NumPy",
            ],
        )
    )
    if a.json:
        write_json(a.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
