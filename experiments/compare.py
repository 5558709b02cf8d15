"""Paired comparison of planners run on the same test instances, possibly in different sweeps.

    python -m experiments.compare --run DIR SPEC --run DIR SPEC [--run ...] [--json FILE]

The first ``--run`` is the reference. Sweeps with the same environment, seed, vertex count and
time limit draw the same instance at each (agent count, k), so runs pair by (agents, instance
seed). For each agent count, and pooled over them: runs paired, solved by each, the discordant
pairs (solved by one only) and the exact two-sided McNemar p-value (a sign test on the
discordant pairs: under "equally good" each is a fair coin), the median time of each over the
paired runs (an unsolved run counts as the limit) and the median of time ratios where both
solved. Also: 95% Wilson intervals of each success rate; the McNemar p-values times the number
of per-count tests (Bonferroni); where both solved, the median ratio of CT nodes expanded (and
how often B's are fewer, equal, more), how B's flowtime compares with A's, the runs whose
flowtime exceeds w (1 for optimal CBS) times the better of the two recorded lower bounds, and
the share of B's search time spent choosing conflicts and in the high-level heuristic, and for
EECBS which of its lists (FOCAL, OPEN, CLEANUP) gave the expansions of each side. Two
success rates whose Wilson intervals overlap can still differ clearly on paired instances, and
the converse: this is the test to quote for "A solves more than B".
"""

from __future__ import annotations

import math
import sys

import numpy as np

from experiments.cli import Parser, check_output, main_guard
from experiments.runs import load_runs, mcnemar_exact, wilson
from experiments.summary import PROBE_TOLERANCE, comparison_cells, probe_seconds
from search.errors import InputError

SAME = ("env", "seed", "vertices", "time_limit")


def pair_up(runs_a: list[dict], runs_b: list[dict]) -> dict[int, list[tuple[dict, dict]]]:
    """Runs of A and B on the same instance, by agent count."""
    b_at = {(r["agents"], r["instance_seed"]): r for r in runs_b}
    out: dict[int, list[tuple[dict, dict]]] = {}
    for r in sorted(runs_a, key=lambda r: (r["agents"], r["k"])):
        other = b_at.get((r["agents"], r["instance_seed"]))
        if other is not None:
            out.setdefault(r["agents"], []).append((r, other))
    return out


def compare_pairs(pairs: list[tuple[dict, dict]], limit: float) -> dict:
    sa = [a["status"] == "solved" for a, _ in pairs]
    sb = [b["status"] == "solved" for _, b in pairs]
    only_a = sum(x and not y for x, y in zip(sa, sb))
    only_b = sum(y and not x for x, y in zip(sa, sb))
    ta = [min(a["time_s"], limit) if ok else limit for (a, _), ok in zip(pairs, sa)]
    tb = [min(b["time_s"], limit) if ok else limit for (_, b), ok in zip(pairs, sb)]
    both = [(a, b) for (a, b), x, y in zip(pairs, sa, sb) if x and y]
    neither = [(a, b) for (a, b), x, y in zip(pairs, sa, sb) if not (x or y)]
    n = len(pairs)
    return {
        "paired": n,
        "solved": [sum(sa), sum(sb)],
        "wilson": [list(wilson(sum(sa), n)), list(wilson(sum(sb), n))],
        "only": [only_a, only_b],
        "mcnemar_p": mcnemar_exact(only_a, only_b),
        "median_time_s": [float(np.median(ta)), float(np.median(tb))] if pairs else [None, None],
        "both_solved": len(both),
        # B's time over A's where both solved (a few ms floor: a search solved at the root)
        "median_time_ratio": _median_ratio([(a["time_s"], b["time_s"]) for a, b in both], 1e-3),
        "median_nodes_ratio": _median_ratio([(_expanded(a), _expanded(b)) for a, b in both], 1),
        "nodes": {
            "fewer": sum(_expanded(b) < _expanded(a) for a, b in both),
            "equal": sum(_expanded(b) == _expanded(a) for a, b in both),
            "more": sum(_expanded(b) > _expanded(a) for a, b in both),
        },
        # where both solved: B's flowtime against A's (higher, equal, lower), and the runs of
        # either whose flowtime exceeds its bound w times the better of the two lower bounds
        # sums over the runs both solved, and the ratios by the size of A's tree (CT nodes
        # expanded: under 10, 10 to 99, 100 or more) as geometric means
        "total_time_s": [sum(a["time_s"] for a, _ in both), sum(b["time_s"] for _, b in both)],
        "total_nodes": [sum(_expanded(a) for a, _ in both), sum(_expanded(b) for _, b in both)],
        "by_tree_size": _by_size(both),
        "flowtime": _flowtimes(both),
        "bound_violations": [_violations(both, 0), _violations(both, 1)],
        # B's share of its own search time spent choosing conflicts (a ranker) and in the high
        # level's heuristic (WDG for optimal CBS, psi for the focal searches), over its solved runs
        "share": {key: _share([b for _, b in both], key) for key in ("time_ranker_s", "time_heuristic_s")},
        # EECBS: which list gave the expansions (FOCAL, OPEN, CLEANUP), summed over the runs both
        # solved and over those neither solved, for A and for B (None: runs without the counters)
        "expansions_by_list": {
            "both_solved": [_by_list([a for a, _ in both]), _by_list([b for _, b in both])],
            "neither_solved": [_by_list([a for a, _ in neither]), _by_list([b for _, b in neither])],
            "neither": len(neither),
        },
    }


def _expanded(r: dict) -> float:
    return float(r.get("stats", {}).get("nodes_expanded", 0))


def _median_ratio(xy: list[tuple[float, float]], floor: float) -> float | None:
    return float(np.median([max(y, floor) / max(x, floor) for x, y in xy])) if xy else None


SIZES = ((1, 10), (10, 100), (100, math.inf))


def _by_size(both: list[tuple[dict, dict]]) -> list[dict]:
    def geo(xy, floor):
        return float(np.exp(np.mean([math.log(max(y, floor) / max(x, floor)) for x, y in xy]))) if xy else None

    out = []
    for lo, hi in SIZES:
        sel = [(a, b) for a, b in both if lo <= max(_expanded(a), 1) < hi]
        out.append(
            {
                "nodes_from": lo,
                "nodes_below": None if hi == math.inf else hi,
                "both_solved": len(sel),
                "geomean_nodes_ratio": geo([(_expanded(a), _expanded(b)) for a, b in sel], 1),
                "geomean_time_ratio": geo([(a["time_s"], b["time_s"]) for a, b in sel], 1e-3),
            }
        )
    return out


def _flowtimes(both: list[tuple[dict, dict]]) -> dict:
    d = [b["flowtime"] - a["flowtime"] for a, b in both]
    return {"higher": sum(x > 0 for x in d), "equal": sum(x == 0 for x in d), "lower": sum(x < 0 for x in d)}


def _violations(both: list[tuple[dict, dict]], side: int) -> int:
    bad = 0
    for pair in both:
        lbs = [r.get("lower_bound") for r in pair if r.get("lower_bound") is not None]
        r = pair[side]
        w = r.get("w") if r.get("w") not in (None, "inf", math.inf) else None
        if lbs and w is not None and r["flowtime"] > float(w) * max(lbs) + 1e-9:
            bad += 1
        elif lbs and w is None and r.get("spec", "").startswith("cbs") and r["flowtime"] > max(lbs) + 1e-9:
            bad += 1  # optimal CBS: its cost above a proven lower bound
    return bad


LISTS = ("eecbs_focal", "eecbs_open", "eecbs_cleanup")


def _by_list(runs: list[dict]) -> list[float] | None:
    """The fractions of ``runs``' expansions (summed) that came from FOCAL, OPEN and CLEANUP."""
    counts = [sum(r.get("stats", {}).get(k, 0) for r in runs) for k in LISTS]
    total = sum(counts)
    return [c / total for c in counts] if total > 0 else None


def _share(runs: list[dict], key: str) -> float | None:
    total = sum(r.get("stats", {}).get("time_s", 0.0) for r in runs)
    return sum(r.get("stats", {}).get(key, 0.0) for r in runs) / total if total > 0 else None


def compare(runs: list[tuple[str, str]], skip_damaged: bool = False) -> dict:
    """``runs``: (sweep directory, planner spec); the first is the reference."""
    if len(runs) < 2:
        raise InputError("--run", "give at least two (the first is the reference)")
    loaded = []
    for d, spec in runs:
        cfg, rs = load_runs(d, skip_damaged)
        mine = [r for r in rs if r["spec"] == spec]
        if not mine:
            have = sorted({r["spec"] for r in rs})
            raise InputError("--run", f"{d}: no runs of {spec!r} (there: {', '.join(have) or 'none'})")
        loaded.append((d, spec, cfg, mine))
    d0, spec0, cfg0, ref = loaded[0]
    out = {"reference": {"dir": d0, "spec": spec0}, "config": {k: cfg0.get(k) for k in SAME}, "against": []}
    for d, spec, cfg, mine in loaded[1:]:
        diff = [k for k in SAME if cfg.get(k) != cfg0.get(k)]
        if diff:
            raise InputError("--run", f"{d}: {', '.join(diff)} differ from {d0}; its instances are not the same")
        by_m = pair_up(ref, mine)
        rows = {str(m): compare_pairs(p, float(cfg0["time_limit"])) for m, p in sorted(by_m.items())}
        pooled = compare_pairs([x for p in by_m.values() for x in p], float(cfg0["time_limit"]))
        out["against"].append(
            {"dir": d, "spec": spec, "by_agents": rows, "pooled": pooled, "speed_note": speed_note(cfg0, cfg)}
        )
    # Bonferroni over the per-count tests of every B (the pooled rows are not extra tests)
    tests = sum(len(o["by_agents"]) for o in out["against"])
    out["tests"] = tests
    for o in out["against"]:
        for r in [*o["by_agents"].values(), o["pooled"]]:
            r["mcnemar_p_bonferroni"] = min(1.0, r["mcnemar_p"] * tests)
    return out


def speed_note(cfg_a: dict, cfg_b: dict) -> str | None:
    """A warning where the two sweeps' speed probes (``experiments.sweep.speed_probe``) differ by
    more than 25%, or where either has none: then times, and successes within the limit, mix
    machine speed into the comparison."""
    a, b = probe_seconds(cfg_a.get("speed_probes")), probe_seconds(cfg_b.get("speed_probes"))
    if not a or not b:
        return "no speed probe in one of the sweeps: run both side by side to compare times"
    lo, hi = min(a + b), max(a + b)
    if hi > PROBE_TOLERANCE * lo:
        return f"speed probes differ {hi / lo:.1f}x between the sweeps' invocations: times are not comparable"
    return None


def markdown(result: dict) -> str:
    ref = result["reference"]["spec"]
    lines = [
        f"reference A = {ref} ({result['reference']['dir']}); Bonferroni over {result['tests']} tests",
        "",
        "| B | agents | paired | A solved (95% Wilson) | B solved (95% Wilson) | only A / only B | McNemar p "
        "| Bonferroni p | median s A / B | median time B / A (both solved, n) "
        "| median CT nodes B / A (B fewer / equal / more) | flowtime B higher / equal / lower "
        "| bound violations A / B | B's share: ranker, heuristic |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for o in result["against"]:
        for m, r in [*o["by_agents"].items(), ("all", o["pooled"])]:
            lines.append("| " + " | ".join([o["spec"], m, *comparison_cells(r)]) + " |")
    notes = {f"{o['spec']}: {o['speed_note']}" for o in result["against"] if o.get("speed_note")}
    return "\n".join(lines + ([""] + sorted(notes) if notes else []))


@main_guard
def main(argv=None) -> int:
    from search.instance import write_json_atomic

    p = Parser(prog="python -m experiments.compare", description=__doc__.splitlines()[0])
    p.add_argument(
        "--run", nargs=2, action="append", metavar=("DIR", "SPEC"), required=True, help="a sweep and a planner spec"
    )
    p.add_argument("--json", help="also write the comparison here")
    p.add_argument(
        "--skip-damaged",
        action="store_true",
        help="read the intact runs of a damaged run file (default: refuse it, naming the damage)",
    )
    a = p.parse_args(argv)
    check_output(a.json, "--json", (".json",))  # before any work
    result = compare([tuple(r) for r in a.run], a.skip_damaged)
    print(markdown(result))
    if a.json:
        write_json_atomic(a.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
