"""Start-up cost of the commands: what a user waits for before any work.

    python -m benchmarks.startup [--repeat 5] [--json OUT.json]

Wall time of fresh processes (median of ``--repeat``): ``import search``, ``import jgt``, every
command's ``--help``, a classical ``solve`` of a small Maze instance (CBS, 4 agents, 200
vertices) and whether that solve imported JAX; then (``--learned``) a learned ``solve --planner
gt --checkpoint maze`` on a 10-agent Maze instance with an empty compilation cache, and a second
one on a new instance of the same size with the cache the first one filled (JAX's persistent
cache, ``jgt.heuristic.enable_compilation_cache``). Targets (the hygiene issue): ``--help`` under
1 s, the classical solve under 3 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

from benchmarks.common import table, write_json
from experiments import COMMANDS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOLVE = ["-m", "experiments.solve", "--env", "maze", "--agents", "4", "--seed", "1", "--vertices", "200"]


def wall(args: list[str], repeat: int) -> float:
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, check=True)
        runs.append(time.perf_counter() - t)
    return statistics.median(runs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.startup")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json")
    ap.add_argument("--learned", action="store_true", help="also time learned solves, cold and warm cache")
    a = ap.parse_args(argv)
    res = {"python": sys.version.split()[0], "repeat": a.repeat, "seconds": {}}
    cases = {
        "python -c pass": ["-c", "pass"],
        "import search": ["-c", "import search"],
        "import jgt": ["-c", "import jgt"],
    }
    cases.update({f"{c} --help": ["-m", f"experiments.{c}", "--help"] for c in COMMANDS})
    cases["solve (CBS, 4 agents)"] = SOLVE
    for name, args in cases.items():
        res["seconds"][name] = wall(args, a.repeat)
        print(f"{name}: {res['seconds'][name]:.2f} s", flush=True)
    probe = (
        "import sys, runpy; sys.argv = ['solve'] + sys.argv[1:]\n"
        "try:\n    runpy.run_module('experiments.solve', run_name='__main__')\n"
        "except SystemExit:\n    pass\nprint('jax' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", probe, *SOLVE[2:]], cwd=ROOT, capture_output=True, text=True)
    res["classical_solve_imports_jax"] = out.stdout.strip().splitlines()[-1] == "True"
    if a.learned:
        import tempfile

        gt = ["-m", "experiments.solve", "--env", "maze", "--agents", "10", "--planner", "gt", "--checkpoint", "maze"]
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "JGT_CACHE": cache}
            env.pop("JAX_COMPILATION_CACHE_DIR", None)
            for name, seed in (("solve --planner gt, empty cache", "1"), ("solve --planner gt, warm cache", "2")):
                t = time.perf_counter()
                subprocess.run(
                    [sys.executable, *gt, "--seed", seed], cwd=ROOT, capture_output=True, check=True, env=env
                )
                res["seconds"][name] = time.perf_counter() - t
                print(f"{name}: {res['seconds'][name]:.2f} s", flush=True)
    print(table([[k, f"{v:.2f}"] for k, v in res["seconds"].items()], ["process", "wall s (median)"]))
    print(f"classical solve imports JAX: {res['classical_solve_imports_jax']}")
    write_json(a.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
