"""Summaries and figures of a sweep written by ``experiments.sweep``.

    python -m experiments.figures OUT [--runtime-agents M] [--limits 25 50 ...] [--first N]

Writes ``OUT/summary.json``, ``OUT/table.md`` and three PNGs into OUT (with ``--first N``, those
of the first N instances of each point, into ``OUT/first-N/``):
- ``overall.png``: success rate, mean computation time (unsolved runs count with the time they
  used, as in the paper) and flowtime against the number of agents (the paper's Fig. 4;
  ablations (a) and (b) are the same figure over their planner specs). With CBS in the sweep the
  flowtime panel shows each planner's mean ratio to CBS's optimum on the instances both solved
  (means over different subsets of instances are not comparable); else the mean flowtime over
  each planner's own solved instances.
  The summary also gives flowtime over the instances that every planner except CBS solved.
- ``runtime.png``: success rate against the runtime limit for one agent count (ablation (c)). A
  search stopped at limit L behaves exactly as the first L seconds of a longer one, so the curve
  is read off one sweep at the largest limit: solved with time <= L.
- ``profile.png``: mean time per instance in the low level, conflict detection, the focal
  heuristic and the rest (ablation (d)).
"""

from __future__ import annotations

import glob
import json
import math
import os
import sys

import numpy as np

from experiments.cli import Parser, main_guard
from search.errors import InputError
from search.instance import read_json

# one colour, marker and line style per planner family, the same in every figure
_FAMILIES = [
    "cbs",
    "ecbs",
    "eecbs",
    "depth-conflicts",
    "depth-random",
    "conflicts",
    "gt",
    "gt-phi",
    "paper",
    "linear",
    "pp",
    "orca",
]
_MARKERS = "osD^v<>ph*XP"


_COLORS = [
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#393b79",
    "#637939",
]  # one per family in _FAMILIES
_EXTRA = ["#e7298a", "#66a61e", "#a6761d", "#1b9e77", "#d95f02", "#7570b3", "#e6ab02", "#666666"]


def planner_style(spec: str) -> dict:
    """Matplotlib style of a sweep spec (``name@w``, ``name`` possibly ``family:model``): the
    colour by name (fixed for the known ones, else a stable hash into a second palette), the
    marker by family, a dashed line and a lighter colour for a finite bound w."""
    import zlib

    from matplotlib.colors import to_rgb

    name, _, w = spec.partition("@")
    fam = name.split(":")[0]
    if name in _FAMILIES:
        color = _COLORS[_FAMILIES.index(name)]
    else:
        color = _EXTRA[zlib.crc32(name.encode()) % len(_EXTRA)]
    m = _FAMILIES.index(fam) if fam in _FAMILIES else zlib.crc32(fam.encode())
    finite = w.split(":")[0] not in ("", "inf")
    rgb = to_rgb(color)
    if finite and fam != "ecbs" and fam != "eecbs":  # the same planner at a finite w: lighter, dashed
        rgb = tuple(0.55 * c + 0.45 for c in rgb)
    return {"color": rgb, "marker": _MARKERS[m % len(_MARKERS)], "linestyle": "--" if finite else "-", "markersize": 4}


RUN_KEYS = frozenset({"spec", "agents", "k", "status", "flowtime", "time_s", "stats"})
PARTS = ("time_low_level_s", "time_conflicts_s", "time_heuristic_s", "time_other_s")


def load_runs(out: str) -> tuple[dict, list[dict]]:
    cfg_path = os.path.join(out, "sweep.json")
    if not os.path.exists(cfg_path):
        raise InputError("OUT", f"{out}: no sweep.json (not a sweep directory)")
    cfg = read_json(cfg_path)
    if not isinstance(cfg, dict) or not {"env", "agents", "planners"} <= set(cfg):
        raise InputError("OUT", f"{cfg_path}: not a sweep configuration")
    runs = []
    for path in sorted(glob.glob(os.path.join(out, "runs", "*", "*.json"))):
        try:
            with open(path) as f:
                runs.append(json.load(f))
        except (OSError, ValueError) as exc:
            raise InputError("OUT", f"{path}: unreadable run ({exc})") from None
        missing = RUN_KEYS - set(runs[-1]) if isinstance(runs[-1], dict) else RUN_KEYS
        if missing:
            raise InputError("OUT", f"{path}: not a run record (missing {', '.join(sorted(missing))})")
    return cfg, runs


def instance_recipe(run: dict, cfg: dict) -> tuple[str, int, int, int]:
    """``(env, agents, seed, vertices)``: what rebuilds a sweep run's instance with
    ``search.instance.random_instance`` (the run's own record first, the sweep's settings for
    runs written before runs kept one)."""
    meta = run.get("instance") or {}
    return (
        meta.get("env", cfg["env"]),
        int(meta.get("agents", run["agents"])),
        int(meta.get("seed", run["instance_seed"])),
        int(meta.get("vertices", cfg.get("vertices", 1000))),
    )


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95% by default) of a success rate k / n."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    # at 0 or n of n the interval ends at the rate itself (exactly, not up to rounding)
    return (0.0 if k == 0 else max(0.0, c - h)), (1.0 if k == n else min(1.0, c + h))


def summarize(out: str, limits=None, first: int | None = None) -> dict:
    """``first``: only the runs on the first ``first`` instances of each point (k < first)."""
    cfg, runs = load_runs(out)
    if first is not None:
        runs = [r for r in runs if r["k"] < first]
    specs = [s for s in cfg["planners"] if any(r["spec"] == s for r in runs)]
    agents = sorted({r["agents"] for r in runs})
    by = {(r["spec"], r["agents"], r["k"]): r for r in runs}
    cbs_solved = {(m, k) for (s, m, k), r in by.items() if s == "cbs" and r["status"] == "solved"}
    have_cbs = "cbs" in specs
    ks = {(r["agents"], r["k"]) for r in runs}
    # instances every planner but CBS solved (CBS solves few of the large ones within the limit)
    others = [s for s in specs if s != "cbs"] or specs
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
                opt = by.get(("cbs", m, r["k"]))
                if s == "cbs" or opt is None or opt["status"] != "solved":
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
        "flowtime_rule": "instances CBS solved" if have_cbs else "own solved instances",
        "limits": limits,
        "table": table,
    }


def plot(summary: dict, out: str, runtime_agents: int | None = None) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    table = summary["table"]
    written = []
    ratio_panel = "cbs" in table
    all_agents = sorted({int(m) for rows in table.values() for m in rows})
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    dodge = 0.15 * (min(np.diff(all_agents)) if len(all_agents) > 1 else 1) / max(len(table), 1)
    for i, (s, rows) in enumerate(table.items()):
        st = planner_style(s)
        ms = sorted(int(m) for m in rows)
        rate = np.array([rows[str(m)]["success_rate"] for m in ms])
        ci = np.array([rows[str(m)].get("success_wilson95", [r, r]) for m, r in zip(ms, rate)])
        x = np.array(ms) + (i - (len(table) - 1) / 2) * dodge  # side by side: equal rates stay visible
        # (clipped: at 0 or n of n the interval's end equals the rate up to rounding)
        yerr = np.maximum([rate - ci[:, 0], ci[:, 1] - rate], 0.0)
        axes[0].errorbar(x, rate, yerr=yerr, capsize=2, label=s, **st)
        med = [rows[str(m)].get("median_time_s", rows[str(m)]["mean_time_s"]) for m in ms]
        axes[1].plot(ms, med, label=s, **st)
        if ratio_panel:  # each planner's flowtime over CBS's optimum on the instances both solved
            fl = [
                (m, 1.0 if s == "cbs" else rows[str(m)].get("flowtime_ratio_to_cbs"))
                for m in ms
                if (rows[str(m)]["solved"] if s == "cbs" else rows[str(m)].get("flowtime_ratio_to_cbs") is not None)
            ]
        else:
            fl = [(m, rows[str(m)]["mean_flowtime"]) for m in ms if rows[str(m)]["mean_flowtime"] is not None]
        if fl:
            axes[2].plot(*zip(*fl), label=s, **st)
    third = "flowtime / CBS's optimum (both solved)" if ratio_panel else f"flowtime ({summary['flowtime_rule']})"
    titles = ("success rate (Wilson 95%)", "median computation time (s)", third)
    for ax, title in zip(axes, titles):
        ax.set_xlabel("agents")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        if len(all_agents) <= 16:
            ax.set_xticks(all_agents)
        else:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0].set_ylim(-0.02, 1.02)
    axes[1].set_yscale("log")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, frameon=False)
    fig.suptitle(f"{summary['config']['env']}, limit {summary['config']['time_limit']:g} s")
    fig.tight_layout()
    path = os.path.join(out, "overall.png")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    written.append(path)

    all_m = sorted({int(m) for rows in table.values() for m in rows})
    m = runtime_agents if runtime_agents is not None else (all_m[-1] if all_m else None)
    if m is not None and any(str(m) in rows for rows in table.values()):
        fig, ax = plt.subplots(figsize=(5, 3.6))
        for s, rows in table.items():
            if str(m) in rows:
                curve = rows[str(m)]["success_by_limit"]
                ax.plot([float(k) for k in curve], list(curve.values()), label=s, **planner_style(s))
        ax.set_xlabel("runtime limit (s)")
        ax.set_ylabel("success rate")
        ax.set_title(f"{m} agents")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
        fig.tight_layout()
        path = os.path.join(out, "runtime.png")
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(path)

    fig, ax = plt.subplots(figsize=(6, 3.6))
    specs = list(table)
    bottom = np.zeros(len(specs))
    for part in PARTS:
        vals = np.array([np.mean([r["profile_s"][part] for r in table[s].values()]) for s in specs])
        ax.bar(specs, vals, bottom=bottom, label=part[5:-2].replace("_", " "))
        bottom += vals
    ax.set_ylabel("mean time per instance (s)")
    ax.legend(fontsize=7)
    ax.tick_params(axis="x", labelrotation=30, labelsize=7)
    fig.tight_layout()
    path = os.path.join(out, "profile.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


PROBE_TOLERANCE = 1.25  # speed probes further apart than this: times are not comparable


def probe_seconds(probes) -> list[float]:
    """The timings of a sweep's speed probes (``experiments.sweep.speed_probe``)."""
    return [p["seconds"] for p in probes or [] if isinstance(p, dict) and p.get("seconds")]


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


@main_guard
def main(argv=None) -> int:
    from search.instance import write_json_atomic, write_text_atomic

    p = Parser(prog="python -m experiments.figures", description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("--runtime-agents", type=int)
    p.add_argument("--limits", type=float, nargs="+")
    p.add_argument(
        "--first",
        type=int,
        metavar="N",
        help="only the first N instances of each point (a sequential design's first pass); writes into OUT/first-N/",
    )
    a = p.parse_args(argv)
    if a.first is not None and a.first < 1:
        p.error("--first must be positive")
    summary = summarize(a.out, a.limits, a.first)
    if not summary["table"]:
        raise InputError("OUT", f"{a.out}: the sweep has no finished runs yet")
    dest = a.out if a.first is None else os.path.join(a.out, f"first-{a.first}")
    os.makedirs(dest, exist_ok=True)
    if a.first is not None:
        summary["first"] = a.first
    write_json_atomic(os.path.join(dest, "summary.json"), summary)
    text = markdown(summary)
    write_text_atomic(os.path.join(dest, "table.md"), text + "\n")
    print(text)
    for path in plot(summary, dest, a.runtime_agents):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
