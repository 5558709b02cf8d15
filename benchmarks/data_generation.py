"""Data-generation throughput: instances and samples per second, bytes per sample.

    python -m benchmarks.data_generation [--json OUT.json] [--instances 100] [--workers 2]
        [--time-limit 5] [--out DIR]

Runs ``experiments.generate_data`` for Maze with 2-10 agents and extrapolates to the paper's
2700 instances per environment. ``--out`` keeps the dataset (otherwise a temporary directory).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from benchmarks.common import machine, table, write_json
from experiments import generate_data
from jgt.dataset import stats


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.data_generation")
    ap.add_argument("--json")
    ap.add_argument("--instances", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    out = a.out or tempfile.mkdtemp(prefix="jgt-data-")
    t = time.perf_counter()
    rc = generate_data.main(
        [
            "--env",
            "maze",
            "--instances",
            str(a.instances),
            "--agents",
            "2",
            "10",
            "--seed",
            str(a.seed),
            "--time-limit",
            str(a.time_limit),
            "--workers",
            str(a.workers),
            "--out",
            out,
            "--quiet",
        ]
    )
    dt = time.perf_counter() - t
    if rc != 0:
        raise SystemExit(rc)
    st = stats(out)
    res = {
        "machine": machine(),
        "instances": st["instances"],
        "solved": st["solved"],
        "samples": st["samples"],
        "workers": a.workers,
        "time_limit_s": a.time_limit,
        "wall_s": dt,
        "instances_per_s": st["instances"] / dt,
        "samples_per_s": st["samples"] / dt,
        "bytes_per_sample": st["bytes_per_sample"],
        "estimate_2700_instances_h": 2700 / (st["instances"] / dt) / 3600,
        "dir": os.path.abspath(out),
    }
    print(
        table(
            [
                [
                    res["instances"],
                    res["solved"],
                    res["samples"],
                    a.workers,
                    f"{dt:.1f}",
                    f"{res['instances_per_s']:.3f}",
                    f"{res['samples_per_s']:.1f}",
                    f"{res['bytes_per_sample']:.0f}",
                    f"{res['estimate_2700_instances_h']:.2f}",
                ]
            ],
            [
                "instances",
                "solved",
                "samples",
                "workers",
                "wall s",
                "instances/s",
                "samples/s",
                "bytes/sample",
                "2700 instances (h)",
            ],
        )
    )
    write_json(a.json, res)


if __name__ == "__main__":
    main()
