"""Several paired comparisons in one table, with one Bonferroni correction over all of them.

    python -m experiments.grid FILE [FILE ...] [--json OUT]

Each FILE is the ``--json`` of ``python -m experiments.compare``. Every (B against A, agent
count) of every file is one cell of the grid: runs paired, solved by each, the discordant pairs,
B's success minus A's in points with Tango's 95% score interval on the pairs (the largest gain
or loss the data still admit), the exact McNemar p-value and that p-value times the number of
cells in the grid (a study that runs many cells must correct for all of them, not only for the
counts of one sweep), the median time ratio where both solved, B's share of search time in the
learned part (conflict choice and high-level heuristic) and the bound violations of each. A cell
is a win for B only where its corrected p is below 0.05 and B solves at least ten more instances
of a hundred.
"""

from __future__ import annotations

import json
import os
import sys

from experiments.cli import Parser, check_output, main_guard
from experiments.runs import paired_difference_interval
from search.errors import InputError

WIN_P = 0.05  # corrected p below this ...
WIN_POINTS = 10.0  # ... and at least this many points of success more


def _load(path: str) -> dict:
    try:
        with open(path) as f:
            d = json.load(f)
    except FileNotFoundError:
        raise InputError("FILE", f"{path}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError("FILE", f"{path}: not JSON ({e})") from None
    if not (isinstance(d, dict) and {"reference", "config", "against"} <= d.keys()):
        raise InputError("FILE", f"{path}: not a comparison written by experiments.compare --json")
    return d


def cells(paths: list[str]) -> list[dict]:
    """The grid's cells, in file order and then agent count, each with ``p_grid``."""
    out = []
    for path in paths:
        d = _load(path)
        cfg, ref = d["config"], d["reference"]["spec"]
        for o in d["against"]:
            for agents, r in sorted(o["by_agents"].items(), key=lambda kv: int(kv[0])):
                n = r["paired"]
                out.append(
                    {
                        "source": path,
                        "env": cfg["env"],
                        "time_limit": cfg["time_limit"],
                        "a": ref,
                        "b": o["spec"],
                        "agents": int(agents),
                        "paired": n,
                        "solved": r["solved"],
                        "only": r["only"],
                        "mcnemar_p": r["mcnemar_p"],
                        "median_time_ratio": r["median_time_ratio"],
                        "both_solved": r["both_solved"],
                        "share": r["share"],
                        "bound_violations": r["bound_violations"],
                        "expansions_by_list": r.get("expansions_by_list"),  # absent in older comparisons
                        "points": 100.0 * (r["solved"][1] - r["solved"][0]) / n if n else 0.0,
                        # B's success minus A's in points, Tango's 95% score interval on the pairs
                        "points_interval": [100.0 * x for x in paired_difference_interval(n, *r["only"])],
                    }
                )
    if not out:
        raise InputError("FILE", "the comparisons hold no paired runs")
    for c in out:
        c["p_grid"] = min(1.0, c["mcnemar_p"] * len(out))
        c["b_wins"] = c["p_grid"] < WIN_P and c["points"] >= WIN_POINTS
        c["a_wins"] = c["p_grid"] < WIN_P and -c["points"] >= WIN_POINTS
    return out


@main_guard
def main(argv=None) -> int:
    from search.instance import write_json_atomic

    p = Parser(prog="python -m experiments.grid", description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="+", metavar="FILE", help="comparisons (experiments.compare --json)")
    p.add_argument("--json", help="also write the grid here")
    a = p.parse_args(argv)
    check_output(a.json, "--json", (".json",), {"FILE": a.files})
    grid = cells(a.files)
    for c in grid:
        verdict = "B wins" if c["b_wins"] else "A wins" if c["a_wins"] else "no significant difference"
        print(
            f"{c['b']} / {c['a']} ({c['env']} {c['agents']}): {c['solved'][1]} / {c['solved'][0]} of "
            f"{c['paired']}, {c['points']:+.0f} points (95% {c['points_interval'][0]:+.1f} to "
            f"{c['points_interval'][1]:+.1f}), p = {c['mcnemar_p']:.3f}, over the grid {c['p_grid']:.3f}: {verdict}"
        )
    if a.json:
        write_json_atomic(a.json, {"cells": grid, "files": [os.path.normpath(f) for f in a.files]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
