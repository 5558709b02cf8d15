"""Print a dataset's statistics as JSON.

python -m experiments.dataset_stats DIR
"""

from __future__ import annotations

import json
import sys

from experiments.cli import Parser, main_guard
from jgt.dataset import read_manifest, stats


@main_guard
def main(argv=None) -> int:
    p = Parser(prog="python -m experiments.dataset_stats", description=__doc__.splitlines()[0])
    p.add_argument("dir", help="dataset folder (experiments.generate_data --out)")
    a = p.parse_args(argv)
    read_manifest(a.dir)
    print(json.dumps(stats(a.dir), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
