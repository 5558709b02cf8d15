"""Planners: optimality against an independent oracle, bounded suboptimality, validity, limits."""

import math
import time

import numpy as np
import pytest

from search.astar import space_time_astar
from search.sipp import safe_intervals, sipp
from search.cbs import ConflictBasedSearch, cbs, focal_cbs
from search.constraints import ConstraintTable, MotionConstraint, VertexConstraint
from search.ecbs import ecbs
from search.heuristics import ConflictCount, DepthConflicts, DepthRandom
from search.instance import Instance, random_agents, random_instance
from search.pp import prioritized_planning
from search.roadmap import Roadmap
from search.validate import validate
from search.workspace import Workspace

from helpers import line_instance
from oracle import optimal_flowtime


def tiny_instance(seed, m, n=9, model="swept"):
    rng = np.random.default_rng(seed)
    from scipy.spatial import cKDTree
    while True:
        pos = rng.uniform(0, 1, (n, 2))
        _, nn = cKDTree(pos).query(pos, 3)
        e = [(u, int(v)) for u in range(n) for v in nn[u, 1:]]
        rm = Roadmap.from_edges(pos, e + [(v, u) for u, v in e], n)
        if len(set(rm.components.tolist())) == 1:
            break
    radius = 0.12
    s, g = random_agents(rm, radius * 0.5, m, rng)  # closer than the radius allows: more conflicts
    inst = Instance(rm, Workspace((-0.5, -0.5, 1.5, 1.5)), s, g, np.full(m, radius), model)
    try:
        return inst.check()
    except Exception:
        return None


def tiny_cases(model, count, agents=(2, 3)):
    out, seed = [], 0
    while len(out) < count:
        m = agents[seed % len(agents)]
        inst = tiny_instance(1000 + seed, m, n=9 if m == 2 else 7, model=model)
        seed += 1
        if inst is not None:
            out.append(inst)
    return out


def independent_lower_bound(inst):
    return sum(int(inst.roadmap.hop_distances_to(int(g))[s]) for s, g in zip(inst.starts, inst.goals))


@pytest.mark.parametrize("model", ["swept", "kinematic", "graph"])
def test_cbs_is_optimal_against_joint_state_oracle(model):
    solved = 0
    for inst in tiny_cases(model, 14):
        opt = optimal_flowtime(inst)
        # CBS is exponential in (optimum - lower bound); keep the puzzles it can finish quickly.
        if opt is None or opt - independent_lower_bound(inst) > 5:
            continue
        r = cbs(inst, time_limit=20)
        assert r.status == "solved", (model, r.status)
        assert r.flowtime == opt
        rep = validate(inst, r.paths)
        assert rep.ok and rep.flowtime == opt
        solved += 1
        # w = 1 is optimal too, for focal CBS and ECBS
        assert focal_cbs(inst, w=1.0, time_limit=20).flowtime == opt
        assert ecbs(inst, w=1.0, time_limit=20).flowtime == opt
    assert solved >= 6


def brute_force_single(adj, start, goal, table, horizon):
    """Breadth-first over (v, t) up to ``horizon``: earliest time an allowed path can finish."""
    frontier = {start} if (start, 0) not in table.vertex else set()
    for t in range(horizon + 1):
        if goal in frontier and table.may_finish_at(t):
            return t
        nxt = set()
        for u in frontier:
            for v in adj[u] + [u]:
                if (v, t + 1) not in table.vertex and (u, v, t + 1) not in table.motion:
                    nxt.add(v)
        frontier = nxt
    return None


@pytest.mark.parametrize("env", ["maze", "box"])
def test_low_levels_are_optimal_under_random_constraints(env):
    inst = random_instance(env, 1, 3, num_vertices=120)
    rm = inst.roadmap
    rng = np.random.default_rng(0)
    for trial in range(80):
        s, g = (int(x) for x in rng.choice(rm.num_vertices, 2, replace=False))
        if not rm.reachable(s, g):
            continue
        h = rm.hop_distances_to(g).tolist()
        free = space_time_astar(rm.adjacency, h, s, g, ConstraintTable((), g))
        cons = []
        for _ in range(int(rng.integers(1, 25))):
            t = int(rng.integers(1, len(free) + 4))
            v = free[min(t, len(free) - 1)] if rng.random() < 0.6 else int(rng.integers(rm.num_vertices))
            r = rng.random()
            if r < 0.55:
                cons.append(VertexConstraint(0, v, t))
            elif r < 0.7:
                cons.append(MotionConstraint(0, v, v, t))  # a wait constraint
            else:
                u = free[min(t - 1, len(free) - 1)]
                nb = rm.neighbors(u)
                cons.append(MotionConstraint(0, u, int(nb[0]) if rng.random() < 0.5 else u, t))
        table = ConstraintTable(cons, g)
        ref = brute_force_single(rm.adjacency, s, g, table, table.latest + rm.num_vertices)
        for search in (space_time_astar, sipp):
            path = search(rm.adjacency, h, s, g, table)
            if ref is None:
                assert path is None
                continue
            assert len(path) - 1 == ref
            assert path[0] == s and path[-1] == g
            for t in range(1, len(path)):
                assert path[t] == path[t - 1] or rm.has_edge(path[t - 1], path[t])
                assert (path[t], t) not in table.vertex and (path[t - 1], path[t], t) not in table.motion
            assert table.may_finish_at(len(path) - 1)


def test_safe_intervals():
    cons = [VertexConstraint(0, 5, 3), VertexConstraint(0, 5, 4), MotionConstraint(0, 5, 5, 8),
            VertexConstraint(0, 6, 0), MotionConstraint(0, 1, 2, 3)]
    iv = safe_intervals(ConstraintTable(cons, 9))
    assert iv[5] == [(0, 2), (5, 7), (8, 1 << 60)]
    assert iv[6] == [(1, 1 << 60)] and 1 not in iv and 2 not in iv


def test_cbs_with_either_low_level_gives_the_same_cost():
    for seed in (13, 14, 18):  # Box instances that need several expansions yet solve quickly
        inst = random_instance("box", 3, seed, num_vertices=250)
        a = ConflictBasedSearch(inst, low_level="astar", time_limit=20).solve()
        b = ConflictBasedSearch(inst, low_level="sipp", time_limit=20).solve()
        assert a.status == b.status == "solved" and a.flowtime == b.flowtime


def test_goal_constraint_after_arrival():
    # corridor 0-1-2-3 with a pocket 4 at vertex 1; agent 0 rests at 1, agent 1 crosses it
    xs = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [1.0, 1.0]]
    inst = line_instance(xs, [2, 0], [1, 3], radius=0.2, edges=[(0, 1), (1, 2), (2, 3), (1, 4)])
    opt = optimal_flowtime(inst)
    r = cbs(inst, time_limit=10)
    assert r.status == "solved" and r.flowtime == opt
    assert validate(inst, r.paths).ok
    # agent 0 cannot simply stay at its goal from time 1: agent 1 passes through it later
    assert len(r.paths[0]) - 1 > 1
    # the low level honours a vertex constraint on the goal after the first arrival
    h = inst.roadmap.hop_distances_to(1).tolist()
    p = space_time_astar(inst.roadmap.adjacency, h, 2, 1, ConstraintTable([VertexConstraint(0, 1, 4)], 1))
    assert p[-1] == 1 and len(p) - 1 == 5 and p[4] != 1


@pytest.mark.parametrize("w", [1.0, 1.05, 1.2, 2.0])
def test_bounded_suboptimality(w):
    for seed in range(4):
        inst = random_instance("maze", 4, 20 + seed, num_vertices=150)
        ref = cbs(inst, time_limit=30)
        assert ref.status == "solved"
        for psi in (ConflictCount(), DepthConflicts(), DepthRandom()):
            r = focal_cbs(inst, w=w, psi=psi, time_limit=5)
            if isinstance(psi, DepthRandom) and r.status == "timeout":
                continue  # an uninformed psi may dive into deep subtrees; the bound still must hold
            assert r.status == "solved" and validate(inst, r.paths).ok
            assert r.flowtime <= w * ref.flowtime + 1e-9
            assert r.lower_bound <= ref.flowtime
        r = ecbs(inst, w=w, time_limit=30)
        assert r.status == "solved" and validate(inst, r.paths).ok
        assert r.flowtime <= w * ref.flowtime + 1e-9 and r.lower_bound <= ref.flowtime
        if w == 1.0:
            assert r.flowtime == ref.flowtime


def test_focal_w_inf_and_box_solutions_are_valid():
    solved = 0
    for env, m, seed in (("maze", 8, 1), ("box", 3, 2), ("box", 4, 2), ("maze", 6, 2)):
        inst = random_instance(env, m, seed, num_vertices=400)
        for r in (focal_cbs(inst, w=math.inf, time_limit=5), ecbs(inst, time_limit=5),
                  prioritized_planning(inst, time_limit=5)):
            if r.status == "solved":
                solved += 1
                rep = validate(inst, r.paths)
                assert rep.ok and rep.flowtime == r.flowtime and rep.makespan == r.makespan
    assert solved >= 10


def test_unreachable_goal_is_infeasible_at_once():
    inst = line_instance([0.0, 1.0, 5.0, 6.0], [0, 2], [3, 1], edges=[(0, 1), (2, 3)])
    for f in (cbs, focal_cbs, ecbs, prioritized_planning):
        t = time.perf_counter()
        r = f(inst, time_limit=10)
        assert r.status == "infeasible" and time.perf_counter() - t < 0.5


def test_time_and_node_limits():
    inst = random_instance("maze", 14, 0, num_vertices=1000)
    for f in (cbs, ecbs):
        t = time.perf_counter()
        r = f(inst, time_limit=1.0)
        took = time.perf_counter() - t
        if r.status != "solved":
            assert r.status == "timeout"
            assert took < 1.0 + 0.5
    r = cbs(inst, node_limit=5, time_limit=30)
    assert r.status in ("node_limit", "solved")
    if r.status == "node_limit":
        assert r.stats.nodes_expanded == 5


def test_seeded_runs_are_deterministic():
    inst = random_instance("maze", 6, 3, num_vertices=300)
    for f in (cbs, lambda i, **k: focal_cbs(i, w=1.2, psi=DepthRandom(), seed=5, **k), ecbs):
        a, b = f(inst, time_limit=30), f(inst, time_limit=30)
        assert a.paths == b.paths and a.stats.nodes_expanded == b.stats.nodes_expanded
        assert a.stats.low_level_expansions == b.stats.low_level_expansions


def test_search_tree_recording():
    inst = random_instance("maze", 5, 2, num_vertices=200)
    s = ConflictBasedSearch(inst, record_tree=True, time_limit=30)
    r = s.solve()
    tree = r.tree
    assert r.status == "solved" and tree.solution_id is not None
    chain = tree.chain()
    assert chain[0] == 0 and chain[-1] == tree.solution_id
    recs = tree.records()
    assert len(recs) == r.stats.nodes_generated
    for a, b in zip(chain, chain[1:]):
        assert recs[b]["parent"] == a and recs[b]["depth"] == recs[a]["depth"] + 1
    assert tree.paths(tree.solution_id) == r.paths
    # a child shares every path but one with its parent
    for rec in recs[1:]:
        pp, cp = tree.paths(rec["parent"]), tree.paths(rec["id"])
        diff = [k for k in range(inst.num_agents) if list(pp[k]) != list(cp[k])]
        assert set(diff) <= {rec["agent"]}
