"""Meta-agents (``CBSOptions.merge``, ``search.joint``): the joint search against the joint-state
oracle and against two-agent CBS under constraints, and optimal CBS with merging against the
oracle under all three conflict models, on both cores."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from oracle import optimal_flowtime
from test_planners import tiny_cases

from search import native
from search.cbs import ConflictBasedSearch, cbs
from search.constraints import ConstraintTable, MotionConstraint, VertexConstraint
from search.instance import random_instance
from search.joint import JointStats, joint_search
from search.validate import validate

MODELS = ("swept", "kinematic", "graph")


def _joint(inst, tables, core="python", cats=None):
    rm = inst.roadmap
    m = inst.num_agents
    starts, goals = [int(s) for s in inst.starts], [int(g) for g in inst.goals]
    stats = JointStats()
    if core == "compiled":
        ll = native.LowLevel(inst)
        paths = ll.joint(starts, goals, tables, [float(r) for r in inst.radii], cats, stats)
    else:
        hs = [rm.hop_distances_to(g).tolist() for g in goals]
        rs = {(a, b): float(inst.radii[a] + inst.radii[b]) for a in range(m) for b in range(a + 1, m)}
        paths = joint_search(
            rm.adjacency,
            rm.positions.tolist(),
            inst.conflict_model,
            starts,
            goals,
            tables,
            hs,
            rs,
            lambda v: rm.hop_distances_to(v).tolist(),
            cats,
            stats,
        )
    return paths, stats.expansions


@pytest.mark.parametrize("model", MODELS)
def test_joint_search_is_optimal_against_the_oracle(model):
    """With no constraints the joint search of all agents is the optimum (or None exactly when
    the oracle finds no solution), valid, and the same on both cores, expansion for expansion."""
    seen = infeasible = 0
    for inst in tiny_cases(model, 12):
        tables = [ConstraintTable([], int(g)) for g in inst.goals]
        paths, exp = _joint(inst, tables)
        opt = optimal_flowtime(inst)
        if opt is None:
            assert paths is None
            infeasible += 1
        else:
            assert paths is not None and sum(len(p) - 1 for p in paths) == opt
            assert validate(inst, paths).ok
        if native.available():
            assert _joint(inst, tables, "compiled") == (paths, exp)
        seen += 1
    assert seen == 12 and (model == "graph" or infeasible > 0)


@pytest.mark.parametrize("model", MODELS)
def test_joint_search_under_constraints_equals_two_agent_cbs(model):
    """Two agents under random vertex and motion constraints: the joint search's cost is the
    optimum that two-agent CBS proves (CBS itself is tested against the oracle), its paths obey
    the constraints, and both cores return the same."""
    rng = np.random.default_rng(2)
    checked = constrained = 0
    for seed in range(40):
        inst = random_instance("maze", 2, 100 + seed, 60 if model == "graph" else 120, conflict_model=model)
        base = cbs(inst, time_limit=600, node_limit=3000)
        if base.paths is None:
            continue
        cons: dict[int, list] = {0: [], 1: []}
        for _ in range(int(rng.integers(1, 6))):
            a = int(rng.integers(2))
            p = base.paths[a]
            t = int(rng.integers(1, len(p) + 2))
            v = p[min(t, len(p) - 1)]
            if rng.integers(2):
                cons[a].append(VertexConstraint(a, v, t))
            else:
                cons[a].append(MotionConstraint(a, p[min(t - 1, len(p) - 1)], v, t))
        ref = cbs(inst, time_limit=600, node_limit=3000, initial_constraints=cons)
        if ref.status not in ("solved", "infeasible"):
            continue
        tables = [ConstraintTable(cons[a], int(inst.goals[a])) for a in range(2)]
        paths, exp = _joint(inst, tables)
        if ref.status == "infeasible":
            assert paths is None
        else:
            assert paths is not None and sum(len(p) - 1 for p in paths) == ref.flowtime
            assert all(tables[a].admits(paths[a]) for a in range(2))
            assert validate(inst, paths).ok
            constrained += ref.flowtime > base.flowtime
        if native.available():
            assert _joint(inst, tables, "compiled") == (paths, exp)
        checked += 1
    assert checked >= 20 and constrained >= 3


@pytest.mark.parametrize("model", MODELS)
def test_cbs_with_meta_agents_is_optimal_against_the_oracle(model):
    """Optimal CBS that merges pairs after 1 or 2 splits (merge and restart; with 2, meta-agents
    planned by the joint search alone, not by CBS on their members first) stays optimal under
    every preset: the oracle's flowtime, valid paths, infeasibility proved where the oracle finds
    no solution; both cores build the same trees."""
    merged = joint = 0
    for inst in tiny_cases(model, 14):
        opt = optimal_flowtime(inst)
        for options in ("strongest", "icbs", "paper"):
            for bound in (1, 2):
                trees = []
                for core in ("python", "compiled") if native.available() else ("python",):
                    s = ConflictBasedSearch(
                        inst,
                        time_limit=600,
                        node_limit=20000,
                        options=options,
                        merge=bound,
                        core=core,
                        record_tree=True,
                    )
                    if bound == 2:  # meta-agents planned by the joint search alone
                        s.meta.cbs_nodes = 0
                    r = s.solve()
                    if opt is None:
                        assert r.status == "infeasible", (options, bound)
                    else:
                        assert r.status == "solved" and r.flowtime == opt, (options, bound, r.status)
                        rep = validate(inst, r.paths)
                        assert rep.ok and rep.flowtime == opt
                    merged += r.stats.merges
                    joint += r.stats.joint_calls
                    trees.append((r.paths, r.stats.merges, [(n.id, n.agent, n.cost, n.lb) for n in s.nodes]))
                assert all(t == trees[0] for t in trees)
    assert merged > 20 and joint > 10


@pytest.mark.parametrize("core", ["python", "compiled"])
def test_a_joint_search_out_of_nodes_splits_its_meta_agent(core):
    """A joint search that runs out of nodes raises JointBudget (both cores); CBS then splits
    that meta-agent again, never merges it again, and still returns the optimum."""
    from search.joint import JointBudget

    if core == "compiled" and not native.available():
        pytest.skip("search._core is not built")
    inst = tiny_cases("swept", 19)[18]  # three agents, which plain CBS solves in a few hundred nodes
    tables = [ConstraintTable([], int(g)) for g in inst.goals]
    with pytest.raises(JointBudget):
        if core == "compiled":
            ll = native.LowLevel(inst)
            ll.joint([int(s) for s in inst.starts], [int(g) for g in inst.goals], tables, list(inst.radii), max_nodes=3)
        else:
            rm = inst.roadmap
            hs = [rm.hop_distances_to(int(g)).tolist() for g in inst.goals]
            rs = {(a, b): float(inst.radii[a] + inst.radii[b]) for a in range(3) for b in range(a + 1, 3)}
            starts, goals = [int(s) for s in inst.starts], [int(g) for g in inst.goals]
            joint_search(rm.adjacency, rm.positions.tolist(), "swept", starts, goals, tables, hs, rs, None, max_nodes=3)
    opt = optimal_flowtime(inst)
    s = ConflictBasedSearch(inst, time_limit=600, node_limit=20000, merge=1, core=core)
    s.meta.cbs_nodes, s.meta.joint_nodes = 0, 3
    r = s.solve()
    assert r.status == "solved" and r.flowtime == opt and validate(inst, r.paths).ok
    assert r.stats.merges >= 1 and r.stats.unmerges == r.stats.merges


def test_merge_option_is_checked():
    from search.errors import InputError
    from search.options import CBSOptions

    with pytest.raises(InputError, match="merge"):
        CBSOptions(merge=-1)
    with pytest.raises(InputError, match="merge"):
        dataclasses.replace(CBSOptions(), merge=True)
    inst = random_instance("maze", 2, 3, 60)
    with pytest.raises(InputError, match="merge"):
        from search.planners import plan

        plan(inst, "focal", merge=2)
