"""Timing helpers for benchmarks: warm up, then the median of repeated runs."""

from __future__ import annotations

import statistics
import time

from experiments.runs import machine  # noqa: F401  (the benchmarks record it)


def timeit(fn, repeat: int = 20, number: int = 1, warmup: int = 2) -> float:
    """Median seconds per call of ``fn``."""
    for _ in range(warmup):
        fn()
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t) / number)
    return statistics.median(runs)


# the CBS switches of the benchmarks' tables, written before search.options: on top of each
# planner's default of then (``icbs`` for CBS and focal CBS, ``ecbs`` for ECBS and EECBS)
IMPROVEMENTS = ("cat", "prioritize", "bypass", "disjoint")


def legacy_options(planner: str, switches: dict):
    """The ``search.options.CBSOptions`` that a table's switches (``{"wdg": True}``,
    ``{"disjoint": False}``, ``{"biclique": True}``) meant when the table was measured."""
    from search.options import PRESETS, CBSOptions

    base = PRESETS["ecbs" if planner in ("ecbs", "eecbs") else "icbs"]
    return CBSOptions.from_json(dict(switches), base)


def shortest_lengths(inst) -> list[int]:
    """Each agent's shortest-path length alone (hops); their sum is the CBS root's bound."""
    return [int(inst.roadmap.hop_distances_to(int(g))[int(s)]) for s, g in zip(inst.starts, inst.goals)]


def write_json(path: str | None, obj: dict) -> None:
    if path:
        from search.instance import write_json_atomic

        write_json_atomic(path, obj)


def table(rows: list[list], header: list[str]) -> str:
    cols = [header] + [[str(c) for c in r] for r in rows]
    w = [max(len(r[k]) for r in cols) for k in range(len(header))]
    line = lambda r: "| " + " | ".join(c.ljust(w[k]) for k, c in enumerate(r)) + " |"
    return "\n".join([line(header), "|" + "|".join("-" * (x + 2) for x in w) + "|"] + [line(r) for r in cols[1:]])


# the searches that compare two implementations on identical trees (benchmarks.same_trees, benchmarks.core)
# name -> (env, agents, instance index k, planner, w, heuristic, node limit)
CASES = {
    "maze12": ("maze", 12, 0, "cbs", None, None, 300),
    "maze12b": ("maze", 12, 13, "cbs", None, None, 300),
    "maze16": ("maze", 16, 1, "cbs", None, None, 300),
    "maze20-focal": ("maze", 20, 0, "focal", "inf", "depth-conflicts", 300),
    "box6": ("box", 6, 2, "cbs", None, None, 150),
    "box8-focal": ("box", 8, 0, "focal", "inf", "depth-conflicts", 150),
    "box8-ecbs": ("box", 8, 0, "ecbs", 1.1, None, 150),
}
