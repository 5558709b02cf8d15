"""The shipped models: they load by name, keep the invariances, and rank fresh CBS trees."""

import functools

import numpy as np
import pytest

from jgt import pretrained
from jgt.dataset import label_tree
from jgt.heuristic import LearnedHeuristic
from search.cbs import ConflictBasedSearch
from search.conflicts import ConflictDetector
from search.heuristics import Candidate
from search.instance import random_instance

# model -> (environment and CBS it was trained on, agents of the fresh instances, the sibling
# pairs they gave when shipped)
SHIPPED = {
    "maze": ("maze", "icbs", 6, "46 of 55"),
    "maze-paper": ("maze-fixed", "paper", 6, "58 of 81"),
    "box-paper": ("box", "paper", 4, "104 of 109"),
    "maze-linear": ("maze", "icbs", 6, "41 of 55"),
    "box": ("box", "icbs", 4, "121 of 132"),
    "box-linear": ("box", "icbs", 4, "122 of 132"),
}
# CBS trees of the fresh instances, shared by the models that rank the same ones; a Box node of
# the default CBS costs several times a Maze one, so its unsolved seeds stop sooner, and its
# trees are larger, so fewer seeds give enough pairs
NODE_LIMIT = {"box": 150}
SEEDS = {"box": 11}


@functools.cache
def fresh_trees(env: str, preset: str, agents: int) -> list:
    out = []
    limit = NODE_LIMIT.get(env, 400) if preset == "icbs" else 400
    for seed in range(10_000, 10_000 + (SEEDS.get(env, 30) if preset == "icbs" else 30)):
        inst = random_instance(env, agents, seed)
        r = ConflictBasedSearch(inst, record_tree=True, node_limit=limit, options=preset).solve()
        if r.status == "solved":
            out.append((inst, r.tree))
    return out


ENVS = [
    pytest.param(e, marks=pytest.mark.skipif(e not in pretrained.names(), reason=f"no shipped {e} model"))
    for e in SHIPPED
]


@pytest.fixture(scope="module", params=ENVS)
def shipped(request):
    return request.param, LearnedHeuristic.from_checkpoint(request.param)


@pytest.mark.slow
def test_loads_by_name_and_is_invariant_to_agent_order(shipped):
    name, model = shipped
    inst = random_instance(SHIPPED[name][0], 4, 123)
    model.reset(inst)
    paths = [[int(inst.starts[i]), int(inst.goals[i])] for i in range(4)]
    a, b = model.phi([paths, paths[::-1]])
    assert np.isfinite(a) and abs(a - b) < 1e-5


@pytest.mark.slow
def test_ranks_siblings_on_fresh_cbs_trees(shipped):
    """Unseen instances (seeds apart from the training data's): on sibling pairs (a node on the
    chain to the solution and a sibling off it) the shipped phi orders the chain node first
    clearly more often than chance (about 0.5). Counts when shipped: see SHIPPED."""
    name, model = shipped
    env, options, agents, _ = SHIPPED[name]
    good = total = 0
    for inst, tree in fresh_trees(env, options, agents):
        recs = tree.records()
        pos, neg = label_tree([x["parent"] for x in recs], tree.solution_id)
        if not neg:
            continue
        model.reset(inst)
        depth = {x["id"]: x["depth"] for x in recs}
        det = ConflictDetector.for_instance(inst, backend="numpy")
        cands = []
        for k in pos + neg:  # as the search passes them to psi
            x, paths = recs[k], tree.paths(k)
            tab = det.table(paths)
            cands.append(
                Candidate(
                    k,
                    x["depth"],
                    x["cost"],
                    x["num_conflicts"],
                    paths,
                    x["lower_bound"],
                    x["agent"],
                    -1 if x["parent"] is None else x["parent"],
                    tab.earliest,
                    tab.endpoint,
                )
            )
        phi = dict(
            zip(
                pos + neg,
                model.phi(cands) if not isinstance(model, LearnedHeuristic) else model.phi([c.paths for c in cands]),
            )
        )
        for p in pos:
            for n in neg:
                if depth[p] == depth[n]:
                    total += 1
                    good += phi[p] < phi[n]
    print(f"{name}: {good} of {total} sibling pairs ordered correctly")
    assert total >= 30
    assert good / total > 0.6, (good, total)


def test_a_packed_model_is_the_same_bytes_each_time_and_loads_by_name(tmp_path, monkeypatch):
    """``pretrained.pack`` gives the same archive for the same folder; a shipped archive
    (``NAME.tar.gz``) is listed and resolves, unpacked, to a folder with the files it packed."""
    import hashlib
    import os

    src = tmp_path / "model"
    (src / "7" / "state").mkdir(parents=True)
    (src / "7" / "state" / "a").write_bytes(b"weights")
    (src / "7" / "config").write_text("{}")
    first = pretrained.pack(str(src))
    os.utime(src / "7" / "config", (1, 1))  # a different time changes nothing
    (tmp_path / "again").mkdir()
    second = pretrained.pack(str(src), str(tmp_path / "again" / "model.tar.gz"))
    with pytest.raises(ValueError, match="must be named model.tar.gz"):
        pretrained.pack(str(src), str(tmp_path / "other.tar.gz"))
    digest = [hashlib.sha256(open(p, "rb").read()).hexdigest() for p in (first, second)]
    assert digest[0] == digest[1]
    monkeypatch.setattr(pretrained, "HERE", str(tmp_path))
    monkeypatch.setenv("JGT_CACHE", str(tmp_path / "cache"))
    import shutil

    shutil.rmtree(src)  # only the archive is left here
    assert "model" in pretrained.names()
    got = pretrained.resolve("model")
    assert got != str(src)
    assert open(os.path.join(got, "7", "state", "a"), "rb").read() == b"weights"
