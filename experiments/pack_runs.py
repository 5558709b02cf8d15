"""Pack an older sweep folder's per-run JSON files into one ``runs.jsonl.gz``.

    python -m experiments.pack_runs OUT [OUT ...] [--relabel-cbs PRESET]

Sweeps written before runs were packed kept ``runs/SPEC/AGENTS-K.json``; ``sweep --resume``,
``figures``, ``compare`` and ``recheck`` read the packed file. ``--relabel-cbs icbs``: the
sweep's ``cbs`` runs ran plain ``plan(instance, "cbs")`` when its default was the ``icbs``
preset: they become ``cbs:icbs`` (records, ``sweep.json``) and record those options, so that
they keep their meaning now that plain ``cbs`` is ``strongest``.
"""

from __future__ import annotations

import os
import sys

from experiments.cli import Parser, main_guard
from search.errors import InputError


@main_guard
def main(argv=None) -> int:
    from experiments.runs import pack_folder
    from search.options import PRESETS, record

    p = Parser(prog="python -m experiments.pack_runs", description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="+", metavar="OUT", help="sweep folders holding runs/SPEC/*.json")
    p.add_argument("--relabel-cbs", choices=list(PRESETS), metavar="PRESET", help="what plain cbs ran then")
    a = p.parse_args(argv)
    for out in a.out:
        if not os.path.isdir(os.path.join(out, "runs")):
            raise InputError("OUT", f"{out}: no runs/ folder to pack")
    for out in a.out:
        relabel, options = {}, {}
        if a.relabel_cbs:
            relabel = {"cbs": f"cbs:{a.relabel_cbs}"}
            options = {"cbs": record(PRESETS[a.relabel_cbs], "cbs")}
        n = pack_folder(out, relabel, options)
        print(f"{out}: {n} runs packed into runs.jsonl.gz")
    return 0


if __name__ == "__main__":
    sys.exit(main())
