"""Print phi of the solution in a result file.

python -m experiments.score --checkpoint DIR --result RESULT.json
"""

from __future__ import annotations

import json
import sys

from experiments.cli import Parser, main_guard
from search.errors import InputError
from search.instance import Instance, read_json


@main_guard
def main(argv=None) -> int:
    p = Parser(prog="python -m experiments.score", description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", required=True, help="trained model (a shipped model's name or a folder)")
    p.add_argument("--result", required=True, help="a result file of experiments.solve --out")
    a = p.parse_args(argv)
    res = read_json(a.result)
    if not isinstance(res, dict) or "instance" not in res:
        raise InputError("instance", f"{a.result}: not a result file with an 'instance'")
    if not res.get("paths"):
        raise InputError("paths", f"{a.result}: the result holds no solution")
    inst = Instance.from_json(res["instance"])
    paths = res["paths"]
    if len(paths) != inst.num_agents or not all(isinstance(q, list) and q for q in paths):
        raise InputError("paths", "need one non-empty vertex list per agent")
    n = inst.roadmap.num_vertices
    for i, q in enumerate(paths):
        bad = next((v for v in q if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < n), None)
        if bad is not None:
            raise InputError("paths", f"agent {i}: {bad!r} is not a vertex id of this roadmap (0..{n - 1})")
    from search.validate import validate

    rep = validate(inst, paths)  # phi of a solution that is not one would mean nothing
    if not rep.ok:
        raise InputError("paths", f"{a.result}: not a valid solution of its instance ({rep.errors[0]})")
    from jgt.heuristic import load_heuristic

    h = load_heuristic(a.checkpoint)
    h.reset(inst)
    print(json.dumps({"phi": float(h.phi([paths])[0])}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
