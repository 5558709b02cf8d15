"""Write seeded random instances.

python -m experiments.instances --env maze --agents 10 --seed 0 --out inst.json --png inst.png
python -m experiments.instances --env box --agents 4 --seed 0 --count 20 --out-dir DIR
"""

from __future__ import annotations

import os
import sys

from experiments.cli import (
    AGENTS,
    IMAGE_SUFFIXES,
    INSTANCES,
    VERTICES,
    Parser,
    check_output,
    check_output_dir,
    main_guard,
    seed_int,
)
from search.environments import ENV_NAMES
from search.errors import InputError
from search.instance import CONFLICT_MODELS, random_instance


def parse(argv):
    p = Parser(prog="python -m experiments.instances", description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=ENV_NAMES, required=True, help="environment")
    p.add_argument("--agents", type=AGENTS, required=True, help="agents")
    p.add_argument("--seed", type=seed_int, default=0, help="seed (the first one, with --count)")
    p.add_argument("--vertices", type=VERTICES, default=1000, help="roadmap vertices")
    p.add_argument("--conflicts", choices=CONFLICT_MODELS, default="swept", help="conflict model")
    p.add_argument("--out", help="one instance: JSON file to write")
    p.add_argument("--png", help="one instance: picture to write")
    p.add_argument(
        "--count", type=INSTANCES, help="write this many instances, seeds seed..seed+count-1 (at most 100000)"
    )
    p.add_argument("--out-dir", help="directory for --count instances")
    a = p.parse_args(argv)  # --agents and --vertices are checked by their argparse types
    if a.count is None:
        if not a.out:
            p.error("give --out FILE (or --count N --out-dir DIR)")
        if a.out_dir:
            p.error("--out-dir: only with --count N")
        check_output(a.out, "--out", (".json",))  # before any work: the picture too
        check_output(a.png, "--png", IMAGE_SUFFIXES)
    else:
        if a.count < 1 or not a.out_dir:
            p.error("--count needs N >= 1 and --out-dir DIR")
        for flag in ("out", "png"):
            if getattr(a, flag):
                p.error(f"--{flag}: one instance's file; with --count the instances go to --out-dir")
        check_output_dir(a.out_dir, "--out-dir")
    return a


@main_guard
def main(argv=None) -> int:
    a = parse(argv)
    if a.count is None:
        inst = random_instance(a.env, a.agents, a.seed, a.vertices, a.conflicts)
        inst.save(a.out)
        if a.png:
            from search.plotting import plot_instance

            plot_instance(inst, a.png)
        print(
            f"wrote {a.out}: {a.env}, {inst.num_agents} agents, {inst.roadmap.num_vertices} vertices, "
            f"{inst.roadmap.num_edges} directed edges"
        )
        return 0
    if os.path.exists(a.out_dir) and not os.path.isdir(a.out_dir):
        raise InputError("--out-dir", f"{a.out_dir} is not a directory")
    os.makedirs(a.out_dir, exist_ok=True)
    for s in range(a.seed, a.seed + a.count):
        inst = random_instance(a.env, a.agents, s, a.vertices, a.conflicts)
        inst.save(os.path.join(a.out_dir, f"{a.env}-{a.agents:02d}-{s:05d}.json"))
    print(f"wrote {a.count} instances to {a.out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
