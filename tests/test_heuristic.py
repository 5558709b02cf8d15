"""The learned heuristic inside focal CBS: bounded suboptimality, caching, no recompilation."""

import json
import os

import jax
import pytest

from jgt import heuristic as H
from jgt.architectures import init_params
from jgt.heuristic import LearnedHeuristic
from jgt.model import GraphTransformer, ModelConfig
from search.cbs import focal_cbs
from search.instance import random_instance
from search.validate import validate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CFG = ModelConfig(d_model=16, mp_layers=1, encoder_layers=1)


@pytest.fixture(scope="module")
def learned():
    return LearnedHeuristic(GraphTransformer(CFG), init_params(CFG, jax.random.PRNGKey(0)))


@pytest.mark.slow
def test_learned_focal_cbs_is_bounded_and_valid(learned):
    """An untrained phi as psi (an uninformed order): the bound holds on the instances where it
    binds (``tests/test_bounds.py``), and w = inf stays complete."""
    from test_bounds import CASES, case

    binding = 0
    for spec in CASES:
        if spec[0] == "tiny":
            continue
        inst, opt = case(*spec)
        loose = focal_cbs(inst, w=float("inf"), psi=learned, time_limit=600, node_limit=20000)
        assert loose.status == "solved" and validate(inst, loose.paths).ok
        for w in (1.05, 1.2):
            r = focal_cbs(inst, w=w, psi=learned, time_limit=600, node_limit=20000)
            assert r.status == "solved" and validate(inst, r.paths).ok, (spec, w)
            assert r.lower_bound <= opt <= r.flowtime <= w * opt + 1e-9, (spec, w)
            binding += loose.flowtime > w * opt
    assert binding >= 3


@pytest.mark.slow
def test_no_recompilation_across_agent_counts_and_lengths(learned):
    inst = random_instance("maze", 12, 3, num_vertices=300)
    focal_cbs(inst.with_agents(3), w=float("inf"), psi=learned, time_limit=600)
    before = sum(H.TRACE_COUNTS.values())
    for m in (2, 3, 4):  # 2..4 agents share the agent bucket 4
        focal_cbs(inst.with_agents(m), w=float("inf"), psi=learned, time_limit=600, node_limit=30)
    after = sum(H.TRACE_COUNTS.values())
    # only new time or batch buckets may compile; never one per node or per agent count
    assert after - before <= 3


@pytest.mark.slow
def test_agent_order_invariance_of_score(learned):
    inst = random_instance("box", 3, 1, num_vertices=200)
    learned.reset(inst)
    paths = [[int(inst.starts[i]), int(inst.goals[i])] for i in range(3)]
    a = learned.phi([paths])[0]
    b = learned.phi([paths[::-1]])[0]
    assert abs(a - b) < 1e-5


@pytest.mark.slow
def test_score_and_solve_cli_with_a_checkpoint(tmp_path, capsys):
    from helpers import tiny_checkpoint

    ck = tiny_checkpoint(tmp_path / "ck", CFG)
    from experiments import score, solve

    res = tmp_path / "r.json"
    argv = ["--env", "maze", "--agents", "3", "--vertices", "200", "--planner", "gt", "--checkpoint", str(ck)]
    assert solve.main(argv + ["--w", "1.1", "--out", str(res)]) == 0
    assert json.loads(res.read_text())["planner"] == "gt"
    capsys.readouterr()
    assert score.main(["--checkpoint", str(ck), "--result", str(res)]) == 0
    phi = json.loads(capsys.readouterr().out)["phi"]
    d = json.loads(res.read_text())
    d["paths"] = d["paths"][::-1]
    d["instance"]["starts"] = d["instance"]["starts"][::-1]
    d["instance"]["goals"] = d["instance"]["goals"][::-1]
    (tmp_path / "rev.json").write_text(json.dumps(d))
    assert score.main(["--checkpoint", str(ck), "--result", str(tmp_path / "rev.json")]) == 0
    assert abs(json.loads(capsys.readouterr().out)["phi"] - phi) < 1e-5
    assert (
        solve.main(["--env", "maze", "--agents", "2", "--planner", "gt", "--checkpoint", str(tmp_path / "none")]) == 2
    )
    err = capsys.readouterr().err
    assert "checkpoint" in err and "Traceback" not in err
