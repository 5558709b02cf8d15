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

import os
import sys

import numpy as np

from experiments.cli import Parser, main_guard
from experiments.style import planner_style
from experiments.summary import PARTS, markdown, summarize
from search.plotting import save_atomic


def plot(summary: dict, out: str, runtime_agents: int | None = None) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    table = summary["table"]
    written = []
    opt_spec = summary.get("optimum", "cbs" if "cbs" in table else None)
    ratio_panel = opt_spec in table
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
                (m, 1.0 if s == opt_spec else rows[str(m)].get("flowtime_ratio_to_cbs"))
                for m in ms
                if (rows[str(m)]["solved"] if s == opt_spec else rows[str(m)].get("flowtime_ratio_to_cbs") is not None)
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
    save_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight"))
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
        save_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight"))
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
    save_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
    written.append(path)
    return written


@main_guard
def main(argv=None) -> int:
    from search.instance import write_json_atomic, write_text_atomic

    p = Parser(prog="python -m experiments.figures", description=__doc__.splitlines()[0])
    p.add_argument("out", help="sweep folder")
    p.add_argument("--runtime-agents", type=int, help="agent count of runtime.png (default: the largest)")
    p.add_argument(
        "--limits",
        type=float,
        nargs="+",
        help="runtime limits of runtime.png in seconds (default: fractions of the sweep's limit)",
    )
    p.add_argument(
        "--first",
        type=int,
        metavar="N",
        help="only the first N instances of each point (a sequential design's first pass); writes into OUT/first-N/",
    )
    p.add_argument(
        "--skip-damaged",
        action="store_true",
        help="read the intact runs of a damaged run file (default: refuse it, naming the damage)",
    )
    a = p.parse_args(argv)
    if a.first is not None and a.first < 1:
        p.error("--first must be positive")
    summary = summarize(a.out, a.limits, a.first, a.skip_damaged)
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
