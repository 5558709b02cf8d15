"""Planners: optimality against an independent oracle, bounded suboptimality, validity, limits."""

import dataclasses
import math
import os
import time

import numpy as np
import pytest
from helpers import line_instance
from oracle import optimal_flowtime

from search.astar import space_time_astar
from search.cbs import Budgets, ConflictBasedSearch, cbs, focal_cbs
from search.constraints import ClearFrom, ConstraintTable, LengthConstraint, MotionConstraint, VertexConstraint
from search.ecbs import ecbs, eecbs
from search.errors import InputError
from search.generators import dense_roadmap
from search.heuristics import ConflictCount, DepthConflicts, DepthRandom
from search.instance import Instance, random_agents, random_instance
from search.kernels import choose_kernels
from search.lru import LRU
from search.options import PRESETS, SPLITS
from search.planners import PLANNERS, plan
from search.pp import prioritized_planning
from search.roadmap import Roadmap
from search.sipp import safe_intervals, sipp
from search.validate import validate
from search.workspace import Workspace


def tiny_instance(seed, m, n=9, model="swept"):
    rng = np.random.default_rng(seed)
    from scipy.spatial import cKDTree

    for _ in range(1000):  # a connected 2-nearest-neighbour graph comes within a few draws
        pos = rng.uniform(0, 1, (n, 2))
        _, nn = cKDTree(pos).query(pos, 3)
        e = [(u, int(v)) for u in range(n) for v in nn[u, 1:]]
        rm = Roadmap.from_edges(pos, e + [(v, u) for u, v in e], n)
        if len(set(rm.components.tolist())) == 1:
            break
    else:
        raise AssertionError(f"seed {seed}: no connected roadmap in 1000 draws")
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
        assert seed < 50 * count, f"only {len(out)} of {count} tiny {model} instances in {seed} seeds"
        m = agents[seed % len(agents)]
        inst = tiny_instance(1000 + seed, m, n=9 if m == 2 else 7, model=model)
        seed += 1
        if inst is not None:
            out.append(inst)
    return out


def independent_lower_bound(inst):
    return sum(int(inst.roadmap.hop_distances_to(int(g))[s]) for s, g in zip(inst.starts, inst.goals))


def solvable_tiny_cases(model, count):
    """``(instance, oracle optimum)`` for the tiny cases that have a solution within 5 of the sum
    of shortest paths (CBS is exponential in that gap: these it finishes in a few nodes)."""
    out = []
    for inst in tiny_cases(model, count):
        opt = optimal_flowtime(inst)
        if opt is not None and opt - independent_lower_bound(inst) <= 5:
            out.append((inst, opt))
    return out


# changes to the icbs preset: each improvement alone, all of them, none (the paper's CBS), WDG and
# target reasoning with either, every split mode (adaptive with WDG), and the presets themselves
PAPER = {"cat": False, "prioritize": False, "bypass": False, "split": "standard"}
OPTION_SETS = [{}, PAPER, {"wdg": True}, {**PAPER, "wdg": True}, {"target": True}]
OPTION_SETS += [{**PAPER, "target": True}]
OPTION_SETS += [{"split": "biclique"}, {**PAPER, "split": "biclique"}, {"split": "biclique", "target": True}]
OPTION_SETS += [{"split": "biclique", "wdg": True}]
OPTION_SETS += [{**PAPER, k: True} for k in ("cat", "prioritize", "bypass")] + [{**PAPER, "split": "disjoint"}]
OPTION_SETS += [{"split": s, "wdg": s == "adaptive"} for s in SPLITS]
OPTION_SETS += [dict(PRESETS[p].to_json()) for p in ("paper", "icbs", "strongest")]


@pytest.mark.parametrize("model", ["swept", "kinematic", "graph"])
def test_cbs_is_optimal_against_joint_state_oracle(model):
    solved = 0
    for inst in tiny_cases(model, 14):
        opt = optimal_flowtime(inst)
        # CBS is exponential in (optimum - lower bound); keep the puzzles it can finish quickly.
        if opt is None or opt - independent_lower_bound(inst) > 5:
            continue
        for options in OPTION_SETS:
            # bounded by nodes, not by a clock (a loaded machine must not fail the test)
            r = cbs(inst, time_limit=600, node_limit=20000, options="icbs", **options)
            assert r.status == "solved", (model, options, r.status)
            assert r.flowtime == opt, options
            rep = validate(inst, r.paths)
            assert rep.ok and rep.flowtime == opt
        solved += 1
        # w = 1 is optimal too, for focal CBS, ECBS and EECBS
        lim = dict(time_limit=600, node_limit=20000)
        assert focal_cbs(inst, w=1.0, **lim).flowtime == opt
        assert cbs(inst, **lim).flowtime == opt  # the default: the strongest preset
        for split in ("disjoint", "standard"):  # with disjoint splitting (the default) and without
            assert ecbs(inst, w=1.0, split=split, **lim).flowtime == opt
            assert eecbs(inst, w=1.0, split=split, **lim).flowtime == opt
            for f in (ecbs, eecbs):
                r = f(inst, w=1.3, split=split, **lim)
                assert r.status == "solved" and validate(inst, r.paths).ok
                assert r.lower_bound <= opt and r.flowtime <= 1.3 * opt + 1e-9
        # w = inf is complete for every psi (bounded by nothing, but it must finish)
        for psi in (ConflictCount(), DepthConflicts(), DepthRandom()):
            r = focal_cbs(inst, w=math.inf, psi=psi, node_limit=2000, time_limit=600)
            assert r.status == "solved" and validate(inst, r.paths).ok, (psi.name, r.status)
    assert solved >= 6


def test_a_stopped_search_reports_a_proven_lower_bound():
    """CBS stopped by a node limit reports the lower bound it proved: at least the independent
    bound, at most the oracle's optimum, never falling as the limit grows; an infeasible result
    reports none."""
    checked = 0
    for inst in tiny_cases("swept", 14):
        opt = optimal_flowtime(inst)
        root = independent_lower_bound(inst)
        if opt is None or opt == root:
            continue
        for options in ({}, PAPER, {"wdg": True}):
            last = -1.0
            for limit in (1, 2, 4, 8, 16):
                r = cbs(inst, time_limit=600, node_limit=limit, options="icbs", **options)
                if r.status == "solved":
                    assert r.flowtime == opt
                    break
                assert r.status == "node_limit" and r.lower_bound is not None
                assert root <= r.lower_bound <= opt and r.lower_bound >= last, (options, limit)
                last = r.lower_bound
                checked += 1
        r = focal_cbs(inst, w=1.5, node_limit=1, time_limit=600)
        assert r.status == "solved" or root <= r.lower_bound <= opt
    assert checked >= 10
    unreachable = line_instance([0.0, 1.0, 5.0, 6.0], [0, 2], [3, 1], edges=[(0, 1), (2, 3)])
    assert cbs(unreachable, time_limit=600).lower_bound is None


@pytest.mark.parametrize("model", ["swept", "kinematic", "graph"])
def test_hybrid_splitting_is_optimal_against_joint_state_oracle(model):
    """Disjoint and biclique splits mixed in one tree (a pair switches after one split here, so
    that the small puzzles see both kinds; counted in the whole search or on the node's branch):
    still optimal, alone and beside the other options."""
    one = Budgets(hybrid_after=1)
    solved = 0
    for inst in tiny_cases(model, 14):
        opt = optimal_flowtime(inst)
        if opt is None or opt - independent_lower_bound(inst) > 5:
            continue
        hybrid = {"split": "hybrid"}
        for options in (hybrid, {**PAPER, **hybrid}, {**hybrid, "target": True}):
            r = cbs(inst, time_limit=600, node_limit=20000, options="icbs", budgets=one, **options)
            assert r.status == "solved" and r.flowtime == opt, (model, options, r.status)
            assert validate(inst, r.paths).ok
        r = focal_cbs(inst, w=1.2, split="hybrid", time_limit=600, node_limit=20000, budgets=one)
        assert r.status == "solved" and r.flowtime <= 1.2 * opt and validate(inst, r.paths).ok
        solved += 1
    assert solved >= 6


@pytest.mark.parametrize("model", ["swept", "kinematic", "graph"])
def test_adaptive_splitting_and_deeper_ties_are_optimal_against_joint_state_oracle(model):
    """``adaptive`` (biclique splits for the pairs whose two-agent WDG search ran out of nodes;
    the limit is 1 here, so that the small puzzles mark pairs) and ``deeper`` (ties in OPEN go
    to the deeper node): still optimal, and pairs do get marked."""
    one = Budgets(pair_node_limit=1)
    solved = marked = bicliques = 0
    for inst in tiny_cases(model, 14):
        opt = optimal_flowtime(inst)
        if opt is None or opt - independent_lower_bound(inst) > 5:
            continue
        adaptive = {"split": "adaptive"}
        for options in (adaptive, {**adaptive, "target": True, "deeper": True}, {"deeper": True}):
            s = ConflictBasedSearch(
                inst, time_limit=600, node_limit=20000, options="icbs", wdg=True, budgets=one, **options
            )
            r = s.solve()
            assert r.status == "solved" and r.flowtime == opt, (model, options, r.status)
            assert validate(inst, r.paths).ok
            marked += bool(s._hard)
            # biclique splits made, at the high level or in the two-agent searches
            splitters = [s._splitter] + [parts[1] for _, parts in s.subs._parts.values()]
            bicliques += sum(sp._bicliques.misses for sp in splitters if sp is not None)
        solved += 1
    assert solved >= 6 and marked >= 2 and bicliques >= 1
    with pytest.raises(ValueError, match="needs wdg"):
        ConflictBasedSearch(tiny_cases(model, 1)[0], options="icbs", split="adaptive")


@pytest.mark.parametrize(
    "model,seeds,option_sets",
    [("swept", 100, [{}, {"split": "biclique", "target": True}, {"split": "hybrid"}]), ("kinematic", 20, [{}])],
)
def test_cbs_solves_dense_roadmaps_optimally_within_1000_nodes(model, seeds, option_sets):
    """Overlapping disks on neighbouring vertices: plain CBS needs thousands of nodes on some of
    these (12 of 98 solvable swept instances exceed 1000); with disjoint splitting and the other
    improvements every solvable one is solved optimally within 1000, and with biclique splitting
    and target reasoning too."""
    feasible = 0
    for seed in range(seeds):
        inst = dense_roadmap(seed, model=model)
        opt = optimal_flowtime(inst)
        if opt is None:  # no solution exists (CBS cannot prove that; the oracle can)
            continue
        feasible += 1
        for options in option_sets:
            r = cbs(inst, node_limit=1000, time_limit=600, options="icbs", **options)
            assert r.status == "solved" and r.flowtime == opt, (seed, options, r.status, r.flowtime, opt)
            assert validate(inst, r.paths).ok
    assert feasible >= 0.9 * seeds


def test_focal_w_inf_completes_a_two_agent_swap():
    # a line A-B-C with a side vertex D at B; agents A -> C and C -> A
    inst = line_instance(
        [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]], [0, 2], [2, 0], radius=0.2, edges=[(0, 1), (1, 2), (1, 3)]
    )
    opt = optimal_flowtime(inst)
    for options in ({}, PAPER):
        for psi in (ConflictCount(), DepthConflicts(), DepthRandom()):
            r = focal_cbs(inst, w=math.inf, psi=psi, node_limit=5000, time_limit=600, **options)
            assert r.status == "solved" and validate(inst, r.paths).ok, (options, psi.name)
            assert r.flowtime >= opt


def brute_force_single(adj, start, goal, table, horizon):
    """Breadth-first over (v, t) up to ``horizon``: earliest time an allowed path can finish."""
    levels = brute_force_levels(adj, start, table, horizon)
    for t, frontier in enumerate(levels):
        if goal in frontier and table.may_finish_at(t):
            return t
    return None


def brute_force_levels(adj, start, table, horizon):
    """The vertices reachable at each time 0..horizon under ``table`` (landmarks included)."""
    if not table.feasible:  # two landmarks at one time
        return [set() for _ in range(horizon + 1)]

    def keep(vs, t):
        if t in table.landmarks:
            vs = vs & {table.landmarks[t]}
        return {v for v in vs if (v, t) not in table.vertex and table.clear_vertex.get(v, t + 1) > t}

    frontier = keep({start}, 0)
    out = [frontier]
    for t in range(horizon):
        nxt = set()
        for u in frontier:
            for v in adj[u] + [u]:
                if (u, v, t + 1) not in table.motion and table.clear_move.get((u, v), t + 2) > t + 1:
                    nxt.add(v)
        frontier = keep(nxt, t + 1)
        out.append(frontier)
    return out


def target_constraints(rng, rm, free, g):
    """Target reasoning's constraints on agent 0, at random: arrive after t; stay clear of a few
    vertices near the free path (not the goal) and of moves out of them, for good from t."""
    cons = []
    if rng.random() < 0.5:
        cons.append(LengthConstraint(0, int(rng.integers(0, len(free) + 6))))
    if rng.random() < 0.7:
        near = {int(x) for x in rng.choice(free, size=min(3, len(free)), replace=False)} - {g, free[0]}
        moves = tuple((u, int(w)) for u in near for w in rm.neighbors(u) if rng.random() < 0.5)
        t = int(rng.integers(0, len(free) + 4))
        cons.append(ClearFrom(0, tuple(sorted(near)), moves, t, t + int(rng.integers(0, 3))))
    return cons


def random_table(rng, rm, free, g, positive=True, target=False):
    cons = target_constraints(rng, rm, free, g) if target else []
    for _ in range(int(rng.integers(1, 25))):
        t = int(rng.integers(1, len(free) + 4))
        v = free[min(t, len(free) - 1)] if rng.random() < 0.6 else int(rng.integers(rm.num_vertices))
        r = rng.random()
        if r < 0.5:
            cons.append(VertexConstraint(0, v, t))
        elif r < 0.65:
            cons.append(MotionConstraint(0, v, v, t))  # a wait constraint
        elif r < 0.9 or not positive:
            u = free[min(t - 1, len(free) - 1)]
            nb = rm.neighbors(u)
            cons.append(MotionConstraint(0, u, int(nb[0]) if rng.random() < 0.5 else u, t))
        else:  # a landmark: near the free path, so that it is often reachable
            w = free[min(t, len(free) - 1)]
            nb = rm.neighbors(w)
            cons.append(
                VertexConstraint(0, int(nb[rng.integers(len(nb))]) if rng.random() < 0.5 else w, t, positive=True)
            )
    return ConstraintTable(cons, g)


@pytest.mark.parametrize("env,model", [("maze", "swept"), ("box", "kinematic"), ("maze", "graph")])
def test_lexicographic_astar_is_optimal_then_fewest_conflicts(env, model):
    """Against a brute-force dynamic programme over (vertex, time): the same optimal cost under
    random constraints and landmarks, and the fewest conflicts with the other agents' paths."""
    from helpers import random_walks

    from search.cat import CATFactory, path_conflicts

    inst = random_instance(env, 6, 4, num_vertices=120).with_conflict_model(model)
    rm = inst.roadmap
    rng = np.random.default_rng(1)
    factory = CATFactory(inst)
    checked = marked = 0
    for _trial in range(200):
        s, g = int(inst.starts[0]), int(rng.integers(rm.num_vertices))
        if not rm.reachable(s, g) or s == g:
            continue
        others = random_walks(inst, rng, 12)
        cat = factory([None] + others[1:], 0)
        h = rm.hop_distances_to(g).tolist()
        free = space_time_astar(rm.adjacency, h, s, g, ConstraintTable((), g))
        table = random_table(rng, rm, free, g, target=_trial % 2 == 1)
        horizon = table.latest + rm.num_vertices
        ref = brute_force_single(rm.adjacency, s, g, table, horizon)
        dist = lambda v: rm.hop_distances_to(v).tolist()
        path = space_time_astar(rm.adjacency, h, s, g, table, cat=cat, dist_to=dist)
        quick = sipp(rm.adjacency, h, s, g, table, dist_to=dist)  # landmarks by segments
        if ref is None:
            assert path is None and quick is None
            continue
        assert len(quick) - 1 == ref and all(quick[t] == v for t, v in table.landmarks.items() if t <= ref)
        # CBS's default: SIPP's cost, then the fewest conflicts among paths of that cost
        fewer = space_time_astar(rm.adjacency, h, s, g, table, cat=cat, dist_to=dist, known_cost=ref)
        assert fewer is not None and len(fewer) - 1 == ref
        T = len(path) - 1
        assert T == ref and path[0] == s and path[-1] == g and table.may_finish_at(T)
        for t in range(1, T + 1):
            assert path[t] == path[t - 1] or rm.has_edge(path[t - 1], path[t])
            assert (path[t], t) not in table.vertex and (path[t - 1], path[t], t) not in table.motion
            assert not table.blocked(path[t - 1], path[t], t)
        assert all(path[t] == v for t, v in table.landmarks.items() if t <= T)
        # ``admits`` (what WDG's reuse trusts) accepts what the low levels return, and a path it
        # accepts is feasible: never shorter than the constrained optimum
        assert table.admits(path) and table.admits(quick) and table.admits(fewer)
        assert not table.admits(free) or len(free) - 1 >= ref
        marked += not table.admits(free)
        # fewest conflicts among all allowed paths that arrive at T, by dynamic programming
        levels = brute_force_levels(rm.adjacency, s, table, T)
        best = {s: 0}
        for t in range(1, T + 1):
            nxt = {}
            for u, c in best.items():
                for v in rm.adjacency[u] + [u]:
                    if v in levels[t] and (u, v, t) not in table.motion and not table.blocked(u, v, t):
                        k = c + cat.move_conflicts(u, [v], t)[0]
                        if k < nxt.get(v, 1 << 30):
                            nxt[v] = k
            best = nxt
        for p in (path, fewer):
            got = sum(cat.move_conflicts(p[t - 1], [p[t]], t)[0] for t in range(1, T + 1)) + cat.rest_conflicts(g, T)
            assert got == best[g] + cat.rest_conflicts(g, T)
            assert path_conflicts(cat, p) == got
        # asked for fewer conflicts than the fewest: nothing; for fewer than one more: the fewest
        least = best[g] + cat.rest_conflicts(g, T)
        kw = dict(cat=cat, dist_to=dist, known_cost=ref)
        assert space_time_astar(rm.adjacency, h, s, g, table, below=least, **kw) is None
        again = space_time_astar(rm.adjacency, h, s, g, table, below=least + 1, **kw)
        assert again is not None and len(again) - 1 == ref and path_conflicts(cat, again) == least
        for p in (quick, fewer):  # both obey the table
            assert p[0] == s and p[-1] == g
            for t in range(1, T + 1):
                assert p[t] == p[t - 1] or rm.has_edge(p[t - 1], p[t])
                assert (p[t], t) not in table.vertex and (p[t - 1], p[t], t) not in table.motion
                assert not table.blocked(p[t - 1], p[t], t)
        checked += 1
        if checked == 25:
            break
    assert checked >= 20 and marked >= 5


@pytest.mark.parametrize("w", [1.0, 1.5])
def test_focal_low_level_honours_landmarks_within_its_bound(w):
    """ECBS's A*-epsilon under random constraints and landmarks, against the brute-force
    programme: f_min is a lower bound on the optimum, the path obeys the table, meets every
    landmark and costs at most w * f_min (the optimum itself at w = 1)."""
    from helpers import random_walks

    from search.astar_epsilon import focal_astar
    from search.cat import CATFactory

    inst = random_instance("box", 6, 4, num_vertices=120).with_conflict_model("kinematic")
    rm = inst.roadmap
    rng = np.random.default_rng(2)
    dist = lambda v: rm.hop_distances_to(v).tolist()
    factory = CATFactory(inst)
    marked = 0
    for _trial in range(150):
        s, g = int(inst.starts[0]), int(rng.integers(rm.num_vertices))
        if not rm.reachable(s, g) or s == g:
            continue
        others = random_walks(inst, rng, 12)
        res = factory([None] + others[1:], 0)
        h = rm.hop_distances_to(g).tolist()
        free = space_time_astar(rm.adjacency, h, s, g, ConstraintTable((), g))
        table = random_table(rng, rm, free, g)
        ref = brute_force_single(rm.adjacency, s, g, table, table.latest + rm.num_vertices)
        r = focal_astar(rm.adjacency, h, s, g, table, w, res, dist_to=dist)
        if ref is None:
            assert r is None
            continue
        path, f_min, _ = r
        T = len(path) - 1
        assert f_min <= ref <= T <= w * f_min + 1e-9
        if w == 1.0:
            assert T == ref
        assert path[0] == s and path[-1] == g and table.may_finish_at(T)
        for t in range(1, T + 1):
            assert path[t] == path[t - 1] or rm.has_edge(path[t - 1], path[t])
            assert (path[t], t) not in table.vertex and (path[t - 1], path[t], t) not in table.motion
        assert all(path[t] == v for t, v in table.landmarks.items() if t <= T)
        marked += bool(table.landmarks)
    assert marked >= 10


def test_mdd_levels_are_the_vertices_of_optimal_paths():
    from search.mdd import is_cardinal, mdd_levels, singletons

    inst = random_instance("maze", 1, 5, num_vertices=120)
    rm = inst.roadmap
    rng = np.random.default_rng(3)
    checked = 0
    for _trial in range(60):
        s, g = (int(x) for x in rng.choice(rm.num_vertices, 2, replace=False))
        if not rm.reachable(s, g):
            continue
        h = rm.hop_distances_to(g).tolist()
        free = space_time_astar(rm.adjacency, h, s, g, ConstraintTable((), g))
        table = random_table(rng, rm, free, g)
        dist = lambda v: rm.hop_distances_to(v).tolist()
        path = space_time_astar(rm.adjacency, h, s, g, table, dist_to=dist)
        if path is None:
            continue
        T = len(path) - 1
        levels = mdd_levels(rm.adjacency, h, s, g, table, T, dist)
        # brute force: forward-reachable states that can still reach (g, T)
        fwd = brute_force_levels(rm.adjacency, s, table, T)
        back = [set() for _ in range(T + 1)]
        back[T] = {g} & fwd[T]
        for t in range(T, 0, -1):
            back[t - 1] = {
                u
                for u in fwd[t - 1]
                if any(v in back[t] and (u, v, t) not in table.motion for v in rm.adjacency[u] + [u])
            }
        assert levels == back
        assert all(path[t] in levels[t] for t in range(T + 1))
        # a constraint on a width-one level is cardinal: the optimal cost rises
        for t in range(1, T + 1):
            con = VertexConstraint(0, path[t], t)
            worse = space_time_astar(rm.adjacency, h, s, g, ConstraintTable(list(_all(table)) + [con], g), dist_to=dist)
            raised = worse is None or len(worse) - 1 > T
            assert is_cardinal(singletons(levels), con) == raised
        checked += 1
    assert checked >= 15


def _all(table):
    for v, t in table.vertex:
        yield VertexConstraint(0, v, t)
    for u, v, t in table.motion:
        yield MotionConstraint(0, u, v, t)
    for t, v in table.landmarks.items():
        yield VertexConstraint(0, v, t, positive=True)


def split_cases(model):
    """(instance, pair move table, splitter, every move, conflict of agents 0 and 1) on random
    walks over the dense roadmaps: the conflicts the splitting tests check."""
    from helpers import random_walks
    from oracle import pair_move_table

    from search.splitting import DisjointSplitter

    for seed in range(6):
        inst = dense_roadmap(seed, model=model)
        rm = inst.roadmap
        moves = pair_move_table(inst, 0, 1)  # {((u_i, v_i), (u_j, v_j)): conflict}
        det = ConflictBasedSearch(inst).detector
        sp = DisjointSplitter(inst, choose_kernels(inst))
        rng = np.random.default_rng(seed)
        all_moves = [(u, u) for u in range(rm.num_vertices)] + [tuple(e) for e in rm.edges.tolist()]
        for _ in range(20):
            paths = random_walks(inst, rng, 6)[:2] + [np.array([inst.starts[2]])]
            c = det.first_conflict(paths)
            if c is not None and {c.i, c.j} == {0, 1}:
                yield inst, moves, sp, all_moves, c


@pytest.mark.parametrize("model", ["swept", "kinematic", "graph"])
def test_disjoint_splitting_implies_only_true_conflicts(model):
    """Every constraint the positive child puts on j conflicts with i's required part for any
    completion of i's path (checked by the independent validator on the exact moves)."""
    checked = 0
    for _inst, moves, sp, all_moves, c in split_cases(model):
        (neg,), i = sp.children(c)[0]
        (pos, implied), j = sp.children(c)[1]
        assert i == c.i and j == c.j and pos.positive and not neg.positive
        key = (lambda a, b: (a, b)) if i == 0 else (lambda a, b: (b, a))
        if isinstance(pos, VertexConstraint):  # i ends one move at pos.v at pos.t and starts the next
            into = [m for m in all_moves if m[1] == pos.v]
            outof = [m for m in all_moves if m[0] == pos.v]
            for w, t in implied.vertex:
                assert t == pos.t
                assert all(moves[key(a, b)] for a in into for b in all_moves if b[1] == w)
            for a_, b_, t in implied.motion:
                side = into if t == pos.t else outof
                assert t in (pos.t, pos.t + 1)
                assert all(moves[key(a, (a_, b_))] for a in side)
        else:
            req = (pos.u, pos.v)
            for w, t in implied.vertex:
                assert t in (pos.t, pos.t - 1)
                if t == pos.t:
                    assert all(moves[key(req, b)] for b in all_moves if b[1] == w)
                else:
                    assert all(moves[key(a, b)] for a in all_moves if a[1] == pos.u for b in all_moves if b[1] == w)
            for a_, b_, t in implied.motion:
                if t == pos.t:
                    assert moves[key(req, (a_, b_))]
                elif t == pos.t + 1:
                    assert all(moves[key(a, (a_, b_))] for a in all_moves if a[0] == pos.v)
                else:
                    assert t == pos.t - 1
                    assert all(moves[key(a, (a_, b_))] for a in all_moves if a[1] == pos.u)
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("model", ["swept", "kinematic", "graph"])
def test_biclique_split_forbids_only_mutually_conflicting_sets(model):
    """Every place (or move) the biclique split forbids i at the conflict's step conflicts with
    every one it forbids j (the independent validator on the exact moves), each side holds the
    agent's own part of the conflict, and each member is reachable by the agent by then."""
    checked = grown = 0
    for inst, moves, sp, all_moves, c in split_cases(model):
        d0 = inst.roadmap.hop_distances_to(int(inst.starts[c.i]))
        d1 = inst.roadmap.hop_distances_to(int(inst.starts[c.j]))
        ((ci,), i), ((cj,), j) = sp.biclique_children(c, d0, d1)
        assert (i, j) == (c.i, c.j) and not ci.positive and not cj.positive
        key = (lambda a, b: (a, b)) if i == 0 else (lambda a, b: (b, a))
        if c.kind == "vertex":
            assert not ci.motion and not cj.motion
            va, vb = [v for v, _ in ci.vertex], [v for v, _ in cj.vertex]
            assert {t for _, t in ci.vertex + cj.vertex} == {c.t}
            assert c.to_i in va and c.to_j in vb
            assert all(d0[v] <= c.t for v in va) and all(d1[v] <= c.t for v in vb)
            # being at a and at b at the same time conflicts, whatever the moves into them
            for a in va:
                for b in vb:
                    assert all(moves[key(x, y)] for x in all_moves if x[1] == a for y in all_moves if y[1] == b)
        else:
            assert not ci.vertex and not cj.vertex
            ma, mb = [(u, v) for u, v, _ in ci.motion], [(u, v) for u, v, _ in cj.motion]
            assert {t for *_, t in ci.motion + cj.motion} == {c.t}
            assert (c.from_i, c.to_i) in ma and (c.from_j, c.to_j) in mb
            assert all(d0[u] <= c.t - 1 for u, _ in ma) and all(d1[u] <= c.t - 1 for u, _ in mb)
            assert all(moves[key(a, b)] for a in ma for b in mb)
            va, vb = ma, mb
        grown += len(va) + len(vb) > 2
        checked += 1
    assert checked >= 10
    if model != "graph":
        assert grown >= 3  # the sets do grow past the standard split's single members


@pytest.mark.parametrize("env", ["maze", "box"])
def test_low_levels_are_optimal_under_random_constraints(env):
    inst = random_instance(env, 1, 3, num_vertices=120)
    rm = inst.roadmap
    rng = np.random.default_rng(0)
    for _trial in range(80):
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
        if _trial % 2:
            cons += target_constraints(rng, rm, free, g)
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
                assert not table.blocked(path[t - 1], path[t], t)
            assert table.may_finish_at(len(path) - 1)


def test_safe_intervals():
    cons = [
        VertexConstraint(0, 5, 3),
        VertexConstraint(0, 5, 4),
        MotionConstraint(0, 5, 5, 8),
        VertexConstraint(0, 6, 0),
        MotionConstraint(0, 1, 2, 3),
    ]
    iv = safe_intervals(ConstraintTable(cons, 9))
    assert iv[5] == [(0, 2), (5, 7), (8, 1 << 60)]
    assert iv[6] == [(1, 1 << 60)] and 1 not in iv and 2 not in iv


def test_constraint_table_lookups_agree_with_its_sets():
    """The per-time lookup and the forbidden waits, merged from whole implied sets, are exactly
    those read off the flat vertex and motion sets; a repeated split shares its children."""
    for _inst, _moves, sp, _all, c in split_cases("swept"):
        kids = sp.children(c)
        assert sp.children(c) is kids  # built once
        (neg,), _ = kids[0]
        (pos, implied), j = kids[1]
        other = sp.children(dataclasses.replace(c, t=c.t + 2))[1][0][1]
        cons = [
            implied,
            other,
            dataclasses.replace(neg, agent=j),
            MotionConstraint(j, 3, 3, 1),
            VertexConstraint(j, 2, 7),
        ]
        for given in (cons, cons[:1], cons[2:]):
            table = ConstraintTable(given, 0)
            want: dict = {}
            for v, t in table.vertex:
                want.setdefault(t, (set(), set()))[0].add(v)
            for u, v, t in table.motion:
                want.setdefault(t, (set(), set()))[1].add((u, v))
            assert {t: (set(a), set(b)) for t, (a, b) in table.by_time().items()} == want
            assert set(table.waits) == {(v, t) for u, v, t in table.motion if u == v}
        return
    raise AssertionError("no conflict to split")


@pytest.mark.parametrize("model", ["swept", "graph"])
def test_cbs_with_either_low_level_is_optimal(model):
    """Space-time A* and SIPP as CBS's low level, on either core: the oracle's optimum on tiny
    instances; on Box instances that need several expansions, the paper's CBS's optimum."""
    cases = solvable_tiny_cases(model, 8)
    for seed in (13, 14, 18):
        inst = random_instance("box", 3, seed, num_vertices=250, conflict_model=model)
        cases.append((inst, cbs(inst, time_limit=600, node_limit=20000, options="paper").flowtime))
    checked = 0
    for inst, opt in cases:
        if opt is None:
            continue
        for low_level in ("astar", "sipp"):
            for core in ("compiled", "python"):
                r = ConflictBasedSearch(inst, low_level=low_level, core=core, time_limit=600, node_limit=5000).solve()
                assert r.status == "solved" and r.flowtime == opt, (low_level, core)
        checked += 1
    assert checked >= 6


def test_goal_constraint_after_arrival():
    # corridor 0-1-2-3 with a pocket 4 at vertex 1; agent 0 rests at 1, agent 1 crosses it
    xs = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [1.0, 1.0]]
    inst = line_instance(xs, [2, 0], [1, 3], radius=0.2, edges=[(0, 1), (1, 2), (2, 3), (1, 4)])
    opt = optimal_flowtime(inst)
    r = cbs(inst, time_limit=600)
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
        ref = cbs(inst, time_limit=600, node_limit=5000)
        assert ref.status == "solved"
        for psi in (ConflictCount(), DepthConflicts(), DepthRandom()):
            # an uninformed psi may dive into deep subtrees: DepthRandom gets more nodes
            limit = 20000 if isinstance(psi, DepthRandom) else 1000
            r = focal_cbs(inst, w=w, psi=psi, time_limit=600, node_limit=limit)
            assert r.status == "solved" and validate(inst, r.paths).ok, (seed, psi.name, w)
            assert r.flowtime <= w * ref.flowtime + 1e-9
            assert r.lower_bound <= ref.flowtime
        for f in (ecbs, eecbs):
            r = f(inst, w=w, time_limit=600, node_limit=5000)
            assert r.status == "solved" and validate(inst, r.paths).ok
            assert r.flowtime <= w * ref.flowtime + 1e-9 and r.lower_bound <= ref.flowtime
            if w == 1.0:
                assert r.flowtime == ref.flowtime


def test_focal_w_inf_and_box_solutions_are_valid():
    solved = 0
    for env, m, seed in (("maze", 8, 1), ("box", 3, 2), ("box", 4, 2), ("maze", 6, 2)):
        inst = random_instance(env, m, seed, num_vertices=400)
        for r in (
            focal_cbs(inst, w=math.inf, time_limit=600, node_limit=500),
            ecbs(inst, time_limit=600, node_limit=500),
            prioritized_planning(inst, time_limit=600),
        ):
            if r.status == "solved":
                solved += 1
                rep = validate(inst, r.paths)
                assert rep.ok and rep.flowtime == r.flowtime and rep.makespan == r.makespan
    assert solved >= 10


def test_unreachable_goal_is_infeasible_at_once():
    inst = line_instance([0.0, 1.0, 5.0, 6.0], [0, 2], [3, 1], edges=[(0, 1), (2, 3)])
    for f in (cbs, focal_cbs, ecbs, eecbs, prioritized_planning):
        r = f(inst, time_limit=600)
        # proved before any search: no node expanded, no low-level call
        assert r.status == "infeasible" and r.stats.nodes_expanded == 0 and r.stats.low_level_calls == 0
    # the library's door refuses it before any planner runs, naming the agent
    for planner in PLANNERS:
        with pytest.raises(InputError, match=r"goals\[0\]: agent 0's goal 3 cannot be reached"):
            plan(inst, planner)


def test_time_and_node_limits():
    inst = random_instance("maze", 14, 0, num_vertices=1000)
    # a tiny limit must end the search as a timeout, with no solution; how promptly it returns
    # is a benchmark matter (wall-clock assertions flake on a loaded machine)
    for f in (cbs, ecbs, eecbs):
        r = f(inst, time_limit=1e-3, **({} if f is cbs else {"w": 1.0}))
        assert r.status in ("timeout", "solved")
        if r.status == "timeout":
            assert r.paths is None and r.flowtime is None and r.stats.time_s >= 1e-3
    r = cbs(inst, node_limit=5, time_limit=600)
    assert r.status in ("node_limit", "solved")
    if r.status == "node_limit":
        assert r.stats.nodes_expanded == 5


def test_seeded_runs_are_deterministic():
    inst = random_instance("maze", 6, 3, num_vertices=300)
    for f in (cbs, lambda i, **k: focal_cbs(i, w=1.2, psi=DepthRandom(), seed=5, **k), ecbs):
        a, b = f(inst, time_limit=600, node_limit=3000), f(inst, time_limit=600, node_limit=3000)
        assert a.paths == b.paths and a.stats.nodes_expanded == b.stats.nodes_expanded
        assert a.stats.low_level_expansions == b.stats.low_level_expansions


def test_lru_keeps_the_most_recently_used():
    built = []
    c = LRU(2)
    get = lambda k: c.get(k, lambda: built.append(k) or k * 10)  # noqa: E731
    assert [get(1), get(2), get(1), get(3)] == [10, 20, 10, 30]  # 3 evicts 2, the least recent
    assert 1 in c and 3 in c and 2 not in c and len(c) == 2
    assert get(2) == 20 and built == [1, 2, 3, 2] and (c.hits, c.misses) == (1, 4)
    with pytest.raises(ValueError):
        LRU(0)


@pytest.mark.parametrize("options", [{}, {"split": "biclique"}])
def test_cbs_caches_do_not_change_the_tree(options):
    """MDDs and split children (disjoint or biclique) cached in one-entry LRUs (rebuilt nearly
    every time) give the same tree, node for node, as the default caches."""

    inst = random_instance("box", 6, 0, num_vertices=300)  # solved in 93 nodes
    opts = dict(time_limit=600, node_limit=300, options="icbs", **options)
    a = cbs(inst, **opts)
    b = cbs(inst, budgets=Budgets(mdd_cache=1, children_cache=1), **opts)
    assert a.stats.nodes_expanded > 5
    assert (a.status, a.paths, a.stats.nodes_expanded, a.stats.low_level_expansions) == (
        b.status,
        b.paths,
        b.stats.nodes_expanded,
        b.stats.low_level_expansions,
    )


def test_search_tree_recording():
    inst = random_instance("maze", 5, 2, num_vertices=200)
    s = ConflictBasedSearch(inst, record_tree=True, time_limit=600, node_limit=5000)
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


def test_classical_planning_does_not_import_jax():
    """A classical search uses NumPy only: importing ``search`` and solving must not import JAX
    (about 1.5 s of start-up for every command)."""
    code = (
        "import sys\n"
        "from search import plan\n"
        "from search.instance import random_instance\n"
        "r = plan(random_instance('maze', 4, 1, 200), 'cbs', time_limit=600)\n"
        "assert r.status == 'solved', r.status\n"
        "print('jax' in sys.modules, 'flax' in sys.modules)\n"
    )
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
    )
    assert out.stdout.split() == ["False", "False"]


def test_weighted_vertex_cover_is_exact_on_small_graphs():
    """Against enumeration of every x in {0..max w}^n; above the exact size, a lower bound."""
    import itertools

    from search import wdg

    rng = np.random.default_rng(0)
    for _ in range(150):
        n = int(rng.integers(2, 6))
        weights = {(i, j): int(rng.integers(0, 4)) for i in range(n) for j in range(i + 1, n) if rng.random() < 0.6}
        top = max(weights.values(), default=0)
        brute = min(
            (
                sum(x)
                for x in itertools.product(range(top + 1), repeat=n)
                if all(x[i] + x[j] >= w for (i, j), w in weights.items())
            ),
            default=0,
        )
        assert wdg.weighted_vertex_cover(weights) == brute, weights
    # a 12-cycle of weight 2 (exact optimum 12): the bound for large components never exceeds it
    ring = {(k, (k + 1) % 12) if k < 11 else (0, 11): 2 for k in range(12)}
    assert wdg.weighted_vertex_cover(ring) <= 12


def test_wdg_is_a_lower_bound_and_keeps_cbs_optimal():
    """h is admissible: on the chain from the root to the solution (nodes whose subtree holds an
    optimal solution) cost + h is at most the optimum; and WDG's CBS returns the optimum. On tiny
    instances against the joint-state oracle, on Maze and Box instances against the paper's CBS
    (no WDG, no target reasoning, standard splitting). Off that chain a node's constraints may
    exclude every optimal solution, and its cost + h may exceed the optimum."""
    checked = 0
    cases = solvable_tiny_cases("swept", 8) + solvable_tiny_cases("kinematic", 4)
    for env, m, seed in [("maze", 6, 1), ("maze", 8, 2), ("box", 3, 13), ("box", 3, 18)]:
        inst = random_instance(env, m, seed, num_vertices=250)
        ref = cbs(inst, time_limit=600, node_limit=20000, options="paper")
        assert ref.status == "solved"
        cases.append((inst, ref.flowtime))
    for inst, opt in cases:
        if opt is None:
            continue
        s = ConflictBasedSearch(inst, wdg=True, record_tree=True, time_limit=600, node_limit=5000)
        r = s.solve()
        assert r.status == "solved" and r.flowtime == opt
        for k in r.tree.chain():
            node = s.nodes[k]
            if node.h is not None:
                assert node.cost + node.h <= opt
                checked += node.h > 0
    assert checked >= 6


def test_wdg_reuse_of_ancestor_pair_solutions_is_exact():
    """A weight read off an ancestor's optimal pair of paths (``reuse``) equals the weight a fresh
    two-agent search gives at the same node, wherever that search finishes (an unfinished one
    gives a lower bound, never above the reused value): recomputed for every evaluated node of
    reusing trees, on Maze and Box."""
    from search.wdg import WeightedDependencyGraph

    reused = compared = 0
    for env, m, seed in [("maze", 8, 6), ("box", 4, 6), ("box", 5, 0)]:
        inst = random_instance(env, m, seed, num_vertices=250)
        s = ConflictBasedSearch(inst, wdg=True, record_tree=True, time_limit=600, node_limit=300)
        assert s.solve().status == "solved"
        assert s._wdg is not None
        reused += s._wdg.stats.pair_reuses
        fresh = ConflictBasedSearch(inst, wdg=True, time_limit=600)
        fresh._deadline = time.perf_counter() + 600
        fresh._wdg = WeightedDependencyGraph(fresh.subs.pair, reuse=False)
        for node in s.nodes:
            if node.h is None or node.h == math.inf:
                continue
            h, _ = fresh.subs.node_h(node)
            assert h <= node.h
            if fresh._wdg.stats.pair_cutoffs == 0:  # every weight at hand is exact
                assert h == node.h
                compared += 1
    assert reused >= 50 and compared >= 60


def test_constraint_content_ignores_the_agent_and_keys_equal_tables():
    """``content_key`` is equal for a constraint and its copy for another agent index (what the
    two-agent searches make), and for implied sets of the same members built apart; it differs
    when anything else differs. Tables of the same constraints in any order share ``content``."""
    from search.constraints import ImpliedConstraints, content_key

    a = ImpliedConstraints(3, ((4, 2), (5, 2)), ((1, 2, 2),), 2)
    b = ImpliedConstraints(3, ((4, 2), (5, 2)), ((1, 2, 2),), 2)
    assert a != b  # compared by identity as constraints...
    assert content_key(a) == content_key(b) == content_key(dataclasses.replace(a, agent=0))  # ...by content here
    assert content_key(a) != content_key(ImpliedConstraints(3, ((4, 2),), ((1, 2, 2),), 2))
    cf = ClearFrom(1, (4, 5), ((4, 5),), 3, 4)
    assert content_key(cf) == content_key(dataclasses.replace(cf, agent=0))
    assert content_key(cf) != content_key(ClearFrom(1, (4, 5), ((4, 5),), 3, 5))
    v, m = VertexConstraint(2, 7, 3), MotionConstraint(2, 7, 8, 3)
    assert content_key(v) == content_key(VertexConstraint(0, 7, 3)) != content_key(VertexConstraint(0, 7, 3, True))
    assert content_key(m) != content_key(MotionConstraint(2, 8, 7, 3))
    length = content_key(LengthConstraint(1, 5))
    assert length == content_key(LengthConstraint(0, 5)) != content_key(LengthConstraint(0, 6))
    cons = [v, m, a, cf, LengthConstraint(2, 5)]
    assert ConstraintTable(cons, 9).content() == ConstraintTable(cons[::-1], 9).content()
    assert ConstraintTable(cons, 9).content() != ConstraintTable(cons[1:], 9).content()


@pytest.mark.parametrize(
    "env, m, seed, options",
    [
        ("maze", 10, 7, {"wdg": True, "target": True, "split": "biclique"}),
        ("maze", 8, 2, {"wdg": True, "target": True}),
        ("box", 5, 0, {}),
    ],
)
def test_sipp_cache_changes_nothing_but_the_work(env, m, seed, options):
    """With the caches of SIPP's answers and of MDDs by content (``sipp_cache``, on by default,
    shared with WDG's two-agent searches) the search builds the very same tree as without them
    (MDDs decide the conflict split on), and each answer read from the cache is one low-level
    call fewer."""
    from search.constraints import content_key

    inst = random_instance(env, m, seed, num_vertices=250)
    runs = []
    for cache in (False, True):
        s = ConflictBasedSearch(
            inst, time_limit=600, node_limit=40, record_tree=True, options="icbs", sipp_cache=cache, **options
        )
        r = s.solve()
        tree = [
            (n.parent and n.parent.id, n.cost, n.lb, n.num_conflicts, n.agent, [content_key(c) for c in n.constraints])
            for n in s.nodes
        ]
        paths = [None if n.path is None else n.path.tolist() for n in s.nodes]
        runs.append((r.status, r.flowtime, r.lower_bound, tree, paths, r.stats))
    (st0, f0, lb0, t0, p0, s0), (st1, f1, lb1, t1, p1, s1) = runs
    assert (st0, f0, lb0) == (st1, f1, lb1) and t0 == t1 and p0 == p1
    assert s0.low_level_reuses == 0 and s1.low_level_reuses > 0
    assert s0.low_level_calls == s1.low_level_calls + s1.low_level_reuses
