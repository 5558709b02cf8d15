"""A sweep's summary: per planner and agent count, success with its Wilson interval, times,
flowtimes against the optimum, nodes, the time profile; and the same as a Markdown table. A
library module: ``experiments.figures`` writes them, ``experiments.sweep`` and
``experiments.compare`` use them, and the cells of a paired comparison's row."""

from __future__ import annotations

import math

import numpy as np

from experiments.runs import load_runs, optimal_spec, wilson
from search.errors import InputError

PARTS = ("time_low_level_s", "time_conflicts_s", "time_heuristic_s", "time_other_s")


def summarize(out: str, limits=None, first: int | None = None, skip_damaged: bool = False) -> dict:
    """``first``: only the runs on the first ``first`` instances of each point (k < first)."""
    cfg, runs = load_runs(out, skip_damaged)
    if first is not None:
        runs = [r for r in runs if r["k"] < first]
    if not runs:
        raise InputError("OUT", f"{out}: the sweep has no finished runs yet")
    specs = [s for s in cfg["planners"] if any(r["spec"] == s for r in runs)]
    agents = sorted({r["agents"] for r in runs})
    by = {(r["spec"], r["agents"], r["k"]): r for r in runs}
    # the optimum: the first optimal CBS spec of the sweep (``cbs`` or ``cbs:PRESET``)
    opt_spec = next((s for s in specs if optimal_spec(s)), None)
    cbs_solved = {(m, k) for (s, m, k), r in by.items() if s == opt_spec and r["status"] == "solved"}
    have_cbs = opt_spec is not None
    ks = {(r["agents"], r["k"]) for r in runs}
    # instances every planner but CBS solved (CBS solves few of the large ones within the limit)
    others = [s for s in specs if not optimal_spec(s)] or specs
    all_solved = {mk for mk in ks if all(by.get((s, *mk), {}).get("status") == "solved" for s in others)}
    limit = cfg["time_limit"]
    limits = sorted(limits or [limit * f for f in (1 / 12, 1 / 6, 1 / 4, 1 / 3, 1 / 2, 2 / 3, 5 / 6, 1)])
    table = {}
    for s in specs:
        rows = {}
        for m in agents:
            rs = [r for (ss, mm, _), r in by.items() if ss == s and mm == m]
            if not rs:
                continue
            solved = [r for r in rs if r["status"] == "solved"]
            flow = [r["flowtime"] for r in solved if not have_cbs or (m, r["k"]) in cbs_solved]
            # the ratio to the optimum (CBS) where both solved; above the planner's w is a bug
            ratios, violations = [], 0
            for r in solved:
                opt = by.get((opt_spec, m, r["k"]))
                if s == opt_spec or opt is None or opt["status"] != "solved":
                    continue
                ratio = r["flowtime"] / opt["flowtime"]
                ratios.append(ratio)
                w = r.get("w")
                bound = math.inf if w in (None, "inf") else float(w)
                violations += ratio > bound + 1e-9
            times = [min(r["time_s"], limit) for r in rs]
            rows[str(m)] = {
                "runs": len(rs),
                "solved": len(solved),
                "success_rate": len(solved) / len(rs),
                "success_wilson95": list(wilson(len(solved), len(rs))),
                "mean_time_s": float(np.mean(times)),
                "median_time_s": float(np.median(times)),
                "time_quartiles_s": [float(np.percentile(times, 25)), float(np.percentile(times, 75))],
                "mean_flowtime": float(np.mean(flow)) if flow else None,
                "flowtime_instances": len(flow),
                "mean_flowtime_all_solved": float(np.mean(f))
                if (f := [r["flowtime"] for r in solved if (m, r["k"]) in all_solved])
                else None,
                "all_solved_instances": sum((m, r["k"]) in all_solved for r in solved),
                "mean_nodes_expanded": float(np.mean([r["stats"]["nodes_expanded"] for r in rs])),
                # what a CT node cost the low level, over every run (where a psi leads the search)
                "low_level_expansions_per_node": (
                    sum(r["stats"].get("low_level_expansions", 0) for r in rs) / nodes
                    if (nodes := sum(r["stats"]["nodes_expanded"] for r in rs))
                    else None  # no constraint tree (PP, ORCA)
                ),
                "invalid": sum(r["status"] == "invalid" for r in rs),
                "flowtime_ratio_to_cbs": float(np.mean(ratios)) if ratios else None,
                "bound_violations": violations,
                "success_by_limit": {
                    f"{L:g}": sum(r["status"] == "solved" and r["time_s"] <= L for r in rs) / len(rs) for L in limits
                },
                "profile_s": {p: float(np.mean([r["stats"].get(p, 0.0) for r in rs])) for p in PARTS},
            }
        table[s] = rows
    return {
        "config": cfg,
        "bound_violations": sum(row["bound_violations"] for rows in table.values() for row in rows.values()),
        # CPU spent: the searches' clocks and their warm-ups (one run per core)
        "cpu_hours": {
            "search": sum(r["time_s"] for r in runs) / 3600,
            "warm_up": sum(r["stats"].get("time_warmup_s", 0.0) for r in runs) / 3600,
        },
        "not_run": cfg.get("not_run", {}),
        "speed_probes": cfg.get("speed_probes", []),
        "settled": cfg.get("settled", {}),
        "first_pass": cfg.get("first_pass"),
        "second_pass": cfg.get("second_pass"),
        "leaders": cfg.get("leaders", {}),
        "optimum": opt_spec,
        "flowtime_rule": "instances CBS solved" if have_cbs else "own solved instances",
        "limits": limits,
        "table": table,
    }


PROBE_TOLERANCE = 1.25  # speed probes further apart than this: times are not comparable


# the speed probe's workload (``experiments.sweep.speed_probe``): probes written before it was
# named ran it too
PROBE_WORKLOAD = "icbs/python"


def probe_seconds(probes) -> list[float]:
    """The timings of a sweep's speed probes (``experiments.sweep.speed_probe``) that ran the
    probe's one workload (``icbs`` on the Python core; a probe that names another is left out)."""
    return [
        p["seconds"]
        for p in probes or []
        if isinstance(p, dict) and p.get("seconds") and p.get("workload", PROBE_WORKLOAD) == PROBE_WORKLOAD
    ]


def probe_spread(probes: list[dict]) -> str | None:
    """One line on the sweep's speed probes, or None."""
    secs = probe_seconds(probes)
    if not secs:
        return None
    lo, hi = min(secs), max(secs)
    line = f"speed probe (fixed CBS work, best of 3): {lo:.3f}-{hi:.3f} s over {len(secs)} invocations"
    if hi > PROBE_TOLERANCE * lo:
        line += f"; the machine's speed varied {hi / lo:.1f}x between invocations: compare times within one"
    return line


def markdown(summary: dict) -> str:
    """The summary as a Markdown table: one row per planner spec and agent count."""
    lines = [
        "| planner | agents | runs | success (Wilson 95%) | median time s (quartiles) | mean flowtime (n) "
        "| flowtime where all but CBS solved (n) | flowtime / CBS's | mean nodes expanded "
        "| low-level expansions per node |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s, rows in summary["table"].items():
        for m, r in sorted(rows.items(), key=lambda kv: int(kv[0])):
            flow = "-" if r["mean_flowtime"] is None else f"{r['mean_flowtime']:.1f} ({r['flowtime_instances']})"
            both = (
                "-"
                if r["mean_flowtime_all_solved"] is None
                else f"{r['mean_flowtime_all_solved']:.1f} ({r['all_solved_instances']})"
            )
            lo, hi = r.get("success_wilson95", (r["success_rate"], r["success_rate"]))
            med = r.get("median_time_s", r["mean_time_s"])
            q1, q3 = r.get("time_quartiles_s", (med, med))
            ratio = r.get("flowtime_ratio_to_cbs")
            ratio_txt = "-" if ratio is None else f"{ratio:.3f}"
            lines.append(
                f"| {s} | {m} | {r['runs']} | {r['success_rate']:.2f} ({lo:.2f}-{hi:.2f}) | "
                f"{med:.2f} ({q1:.2f}-{q3:.2f}) | {flow} | {both} | {ratio_txt} | {r['mean_nodes_expanded']:.0f} | "
                + ("-" if (x := r.get("low_level_expansions_per_node")) is None else f"{x:.0f}")
                + " |"
            )
    for spec, ms in summary.get("not_run", {}).items():
        lines.append(f"\n{spec}: not run at {', '.join(map(str, ms))} agents (0 solved at two smaller counts)")
    for spec, ms in summary.get("settled", {}).items():
        lines.append(
            f"\n{spec}: {summary.get('first_pass')} runs only at {', '.join(map(str, ms))} agents "
            "(all solved or all unsolved in the first pass)"
        )
    for m, specs in summary.get("leaders", {}).items():
        lines.append(
            f"\n{' and '.join(specs)}: the two best at {m} agents after {summary.get('second_pass')} runs, "
            "with overlapping intervals: the only planners run past them there"
        )
    if probe := probe_spread(summary.get("speed_probes", [])):
        lines.append("\n" + probe)
    if "cpu_hours" in summary:
        c = summary["cpu_hours"]
        lines.append(
            f"\nbound violations: {summary['bound_violations']}; CPU hours: search {c['search']:.2f}, "
            f"warm-up {c['warm_up']:.2f}"
        )
    return "\n".join(lines)


def comparison_cells(r: dict) -> list[str]:
    """One row of a paired comparison (``experiments.compare``), the cells past (B, agents), as its
    Markdown and the docs print them."""

    def solved(i):
        lo, hi = r["wilson"][i]
        return f"{r['solved'][i]} ({100 * lo:.0f}-{100 * hi:.0f}%)"

    def ratio(x):
        return "-" if x is None else f"{x:.2f}"

    def share(key):
        x = r["share"][key]
        return "-" if x is None else f"{100 * x:.0f}%"

    ta, tb = r["median_time_s"]
    f = r["flowtime"]
    return [
        str(r["paired"]),
        solved(0),
        solved(1),
        f"{r['only'][0]} / {r['only'][1]}",
        f"{r['mcnemar_p']:.3f}",
        f"{r['mcnemar_p_bonferroni']:.3f}",
        f"{ta:.2f} / {tb:.2f}",
        f"{ratio(r['median_time_ratio'])} ({r['both_solved']})",
        f"{ratio(r['median_nodes_ratio'])} ({r['nodes']['fewer']} / {r['nodes']['equal']} / {r['nodes']['more']})",
        f"{f['higher']} / {f['equal']} / {f['lower']}",
        f"{r['bound_violations'][0]} / {r['bound_violations'][1]}",
        f"{share('time_ranker_s')}, {share('time_heuristic_s')}",
    ]
