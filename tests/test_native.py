"""The compiled low level (``search._core`` through ``search.native``) against its Python
reference: the same paths and expansion counts call for call, and whole constraint trees node for
node, under all three conflict models."""

from __future__ import annotations

import math

import numpy as np
import pytest

import search.kernels as kernels_module
from search import native
from search.astar import SearchStats, space_time_astar
from search.astar_epsilon import focal_astar
from search.cat import CATFactory, path_conflicts
from search.cbs import ConflictBasedSearch
from search.conflicts import ConflictDetector
from search.constraints import (
    ClearFrom,
    ConstraintTable,
    LengthConstraint,
    MotionConstraint,
    VertexConstraint,
)
from search.instance import random_instance
from search.mdd import mdd_levels, singletons
from search.roadmap import UNREACHABLE
from search.sipp import safe_intervals, sipp

pytestmark = pytest.mark.skipif(not native.available(), reason="search._core is not built")

MODELS = ("swept", "kinematic", "graph")


def _ints(path):
    return None if path is None else [int(v) for v in path]


def _tree(inst, core: str, **kw):
    s = ConflictBasedSearch(inst, record_tree=True, core=core, **kw)
    r = s.solve()
    nodes = [
        (n.id, -1 if n.parent is None else n.parent.id, n.agent, _ints(n.path), n.cost, n.lb, n.num_conflicts)
        for n in s.nodes
    ]
    st = r.stats
    paths = None if r.paths is None else [_ints(p) for p in r.paths]
    return r.status, r.flowtime, paths, nodes, (st.nodes_expanded, st.low_level_calls, st.low_level_expansions)


_KW = [{}, {}, {"options": "icbs"}, {"options": "icbs", "low_level": "astar"}, {"w": float("inf")}]
# (env, agents, seed, vertices) per case of _KW: geometric models on dense roadmaps, point agents
# (graph) on sparse ones, where their searches meet conflicts
_GEOMETRIC = [("maze", 10, 3, 300), ("box", 6, 2, 300), ("box", 6, 5, 300), ("maze", 12, 4, 300), ("box", 5, 7, 300)]
_GRAPH = [("maze", 10, 4, 100), ("maze", 10, 7, 60), ("maze", 10, 5, 100), ("maze", 10, 3, 100), ("maze", 10, 6, 60)]
CASES = [(model, *case, kw) for model in MODELS for case, kw in zip(_GRAPH if model == "graph" else _GEOMETRIC, _KW)]


@pytest.mark.parametrize("model, env, agents, seed, vertices, kw", CASES)
def test_same_tree(model, env, agents, seed, vertices, kw):
    inst = random_instance(env, agents, seed, vertices, conflict_model=model)
    py = _tree(inst, "python", node_limit=25, time_limit=600, **kw)
    co = _tree(inst, "compiled", node_limit=25, time_limit=600, **kw)
    assert py[4][1] > agents  # the low level ran past the root
    assert co == py


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("planner", ["ecbs", "eecbs"])
def test_same_tree_ecbs(model, planner):
    """ECBS's and EECBS's focal low level, compiled: the same tree node for node."""
    from search.planners import plan

    env, agents, seed, vertices = ("maze", 14, 4, 100) if model == "graph" else ("maze", 16, 5, 300)
    inst = random_instance(env, agents, seed, vertices, conflict_model=model)
    out = []
    for core in ("python", "compiled"):
        r = plan(inst, planner, w=1.1, node_limit=40, time_limit=600, core=core, split="disjoint")
        st = r.stats
        paths = None if r.paths is None else [_ints(p) for p in r.paths]
        out.append(
            (r.status, r.flowtime, r.lower_bound, paths, st.nodes_expanded, st.low_level_calls, st.low_level_expansions)
        )
    assert out[0][5] > agents
    assert out[1] == out[0]


class _Recorder:
    """Every call of the reference low level during a search, replayed on the compiled one."""

    def __init__(self, inst):
        self.ll = native.LowLevel(inst)
        self.cat_factory = CATFactory(inst)
        self.adj = inst.roadmap.adjacency
        self.sipp_calls = self.lex_calls = self.cutoffs = 0
        self.paths = self.agent = None

    def sipp(self, adj, h, s, g, table, stats=None, max_expansions=None, dist_to=None):
        for limit in (max_expansions, 3):  # also where the expansion budget runs out
            a, b = SearchStats(), SearchStats()
            p = sipp(adj, h, s, g, table, a, limit, dist_to)
            assert self.ll.sipp(s, g, table, b, limit) == p
            assert (a.calls, a.expansions) == (b.calls, b.expansions)
        self.sipp_calls += 1
        return sipp(adj, h, s, g, table, stats, max_expansions, dist_to)

    def astar(self, adj, h, s, g, table, stats=None, max_expansions=None, cat=None, dist_to=None, **kw):
        if cat is not None or table.landmarks:
            for limit in (max_expansions, 5):
                a, b = SearchStats(), SearchStats()
                p = space_time_astar(adj, h, s, g, table, a, limit, cat, dist_to, **kw)
                ncat = None if cat is None else self.ll.cat(self.paths, self.agent)
                q = self.ll.fewest_conflicts(s, g, table, ncat, b, limit, kw.get("known_cost"), kw.get("below"))
                assert q == p
                assert (a.expansions, a.cutoffs) == (b.expansions, b.cutoffs)
                self.cutoffs += b.cutoffs
            self.lex_calls += 1
        return space_time_astar(adj, h, s, g, table, stats, max_expansions, cat, dist_to, **kw)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("options", ["strongest", "icbs"])
def test_same_calls(monkeypatch, model, options):
    """Each low-level call of a reference search, on the compiled core with its budget and
    with a small one: the same path (or None), the same expansions and cut-offs."""
    inst = (
        random_instance("maze", 10, 4, 100, conflict_model=model)
        if model == "graph"
        else random_instance("box", 7, 11, 300, conflict_model=model)
    )
    rec = _Recorder(inst)
    monkeypatch.setattr(kernels_module, "sipp", rec.sipp)  # the reference kernels' searches
    monkeypatch.setattr(kernels_module, "space_time_astar", rec.astar)
    low = ConflictBasedSearch.low_level

    def spy(self, agent, table, paths):
        rec.paths, rec.agent = paths, agent
        return low(self, agent, table, paths)

    monkeypatch.setattr(ConflictBasedSearch, "low_level", spy)
    ConflictBasedSearch(inst, node_limit=12, time_limit=600, options=options, core="python").solve()
    assert rec.sipp_calls > 20 and rec.lex_calls > 0 and rec.cutoffs > 0


def _random_paths(inst, rng, m, length):
    adj = inst.roadmap.adjacency
    paths = []
    for _ in range(m):
        v = int(rng.integers(inst.roadmap.num_vertices))
        p = [v]
        for _ in range(int(rng.integers(1, length))):
            p.append(int(rng.choice(adj[p[-1]] + [p[-1]])))
        paths.append(p)
    return paths


@pytest.mark.parametrize("model", MODELS)
def test_cat_counts(model):
    """The compiled conflict-avoidance table counts what the reference tables count, for every
    move out of sampled vertices at times before, at and past the horizon, and for resting."""
    inst = random_instance("box", 8, 3, 100 if model == "graph" else 300, conflict_model=model)
    rng = np.random.default_rng(0)
    ll = native.LowLevel(inst)
    factory = CATFactory(inst)
    adj = inst.roadmap.adjacency
    checked = hits = 0
    for trial in range(6):
        paths = _random_paths(inst, rng, 8, 25)
        paths[trial % 8] = None if trial % 3 == 0 else paths[trial % 8]
        agent = int(rng.integers(8))
        ref, mine = factory(paths, agent), ll.cat(paths, agent)
        # the graph model's occupancy table, and the scan that replaces it on huge roadmaps
        scan = native._core.Cat(ll.graph, paths, agent, ll.radii, ll.model, 0)
        for _ in range(40):
            u = int(rng.integers(inst.roadmap.num_vertices))
            t = int(rng.integers(0, 30))
            moves = adj[u] + [u]
            want = ref.move_conflicts(u, moves, t)
            assert mine.move_conflicts(u, moves, t) == want == scan.move_conflicts(u, moves, t)
            assert mine.rest_conflicts(u, t) == ref.rest_conflicts(u, t) == scan.rest_conflicts(u, t)
            checked += len(moves)
            hits += sum(want)
        for p in paths:
            if p is not None:
                assert path_conflicts(mine, p) == path_conflicts(ref, p)
    assert checked > 500 and hits > 20


def _intervals_list(ll, iv, table=None, goal=None):
    """Every vertex's safe intervals as the compiled core holds them (from ``safe_intervals``'s
    dict, or computed from the compiled ``table``)."""
    if iv is not None:
        got = native._core.Intervals(iv, ll.n)
    else:
        got = native._core.intervals_of(ll._table(table, goal, ll.dist(goal)))
    return got.as_lists()


@pytest.mark.parametrize("model", MODELS)
def test_random_tables(model):
    """Random constraint tables (vertex, motion and wait constraints, landmarks, a length
    constraint, clear constraints) on random endpoints: SIPP and the fewest-conflicts A* agree
    with the reference, feasible or not."""
    inst = random_instance("maze", 6, 9, 300, conflict_model=model)
    rng = np.random.default_rng(1)
    rm = inst.roadmap
    adj = rm.adjacency
    ll = native.LowLevel(inst)
    factory = CATFactory(inst)
    dist: dict[int, list] = {}

    def dist_to(v):
        if v not in dist:
            dist[v] = rm.hop_distances_to(v).tolist()
        return dist[v]

    solved = mdds = 0
    for trial in range(60):
        s, g = (int(x) for x in rng.integers(rm.num_vertices, size=2))
        h = dist_to(g)
        if h[s] > 200:
            continue
        ref_path = space_time_astar(adj, h, s, g, ConstraintTable([], g))
        cons: list = []
        for _ in range(int(rng.integers(0, 12))):
            t = int(rng.integers(1, len(ref_path) + 4))
            v = ref_path[min(t, len(ref_path) - 1)]
            kind = rng.integers(4)
            if kind == 0:
                cons.append(VertexConstraint(0, v, t))
            elif kind == 1:
                u = ref_path[min(t - 1, len(ref_path) - 1)]
                cons.append(MotionConstraint(0, u, v, t))
            elif kind == 2:
                cons.append(MotionConstraint(0, v, v, t))
            else:
                nb = adj[v]
                cons.append(VertexConstraint(0, int(nb[rng.integers(len(nb))]), t))
        if trial % 4 == 1 and len(ref_path) > 3:  # a landmark on the way
            t = int(rng.integers(1, len(ref_path) - 1))
            cons.append(VertexConstraint(0, ref_path[t], t, positive=True))
        if trial % 5 == 2:
            cons.append(LengthConstraint(0, len(ref_path) + int(rng.integers(0, 4))))
        if trial % 6 == 3 and len(ref_path) > 4:
            w = ref_path[len(ref_path) // 2]
            cons.append(ClearFrom(0, (w,), (), len(ref_path) + 2, len(ref_path) + 2))
        if trial % 6 == 5 and len(ref_path) > 4:  # a vertex on the way, never safe
            w = ref_path[len(ref_path) // 3]
            cons.append(ClearFrom(0, (w,), (), 0, 0))
        table = ConstraintTable(cons, g)
        want_iv = _intervals_list(ll, safe_intervals(table))
        assert _intervals_list(ll, None, table, g) == want_iv
        a, b = SearchStats(), SearchStats()
        p = sipp(adj, h, s, g, table, a, dist_to=dist_to)
        assert ll.sipp(s, g, table, b) == p
        assert a.expansions == b.expansions
        others = _random_paths(inst, rng, 4, 20) + [None]
        cat = factory(others, 4)
        for kw in ({}, {"known_cost": None if p is None else len(p) - 1, "below": 3}):
            a, b = SearchStats(), SearchStats()
            q = space_time_astar(adj, h, s, g, table, a, 2000, cat, dist_to, **kw)
            r = ll.fewest_conflicts(s, g, table, ll.cat(others, 4), b, 2000, **kw)
            assert r == q
            assert (a.expansions, a.cutoffs) == (b.expansions, b.cutoffs)
        for w in (1.0, 1.3, float("inf")):
            a, b = SearchStats(), SearchStats()
            q = focal_astar(adj, h, s, g, table, w, cat, a, 3000, dist_to)
            assert ll.focal(s, g, table, w, ll.cat(others, 4), b, 3000) == q
            assert a.expansions == b.expansions
        cost = len(ref_path) - 1 if p is None else len(p) - 1
        for c in (cost - 1, cost, cost + 1, cost + 3):  # MDDs below, at and above the optimum
            want = singletons(mdd_levels(adj, h, s, g, table, c, dist_to))
            assert ll.mdd(s, g, table, c) == want
            mdds += bool(want) and -1 in want
        assert ll.reduced(table, g).tolist() == ConstraintTable(cons, g).reduced_distances(adj, g)
        solved += p is not None
    assert solved > 15 and mdds > 10


@pytest.mark.parametrize("model", MODELS)
def test_conflict_rows(monkeypatch, model):
    """Conflict rows, tables and their summaries from the compiled core equal the NumPy
    detector's, on random paths given as lists and as int32 arrays, with few and with many
    (agent, step) pairs past the row's screen (the scalar and the vectorised narrow phase)."""
    from search import conflicts as conflicts_module

    inst = random_instance("box", 10, 4, 100 if model == "graph" else 300, conflict_model=model)
    det = ConflictDetector.for_instance(inst, backend="numpy")
    ll = native.LowLevel(inst)
    rng = np.random.default_rng(3)
    adj = inst.roadmap.adjacency
    vectorised = [0]
    real = conflicts_module.motion_conflicts

    def spy(*a, **kw):
        vectorised[0] += 1
        return real(*a, **kw)

    monkeypatch.setattr(conflicts_module, "motion_conflicts", spy)
    conflicting = 0
    for trial in range(30):
        paths = _random_paths(inst, rng, 10, 30)
        if trial % 3 == 0:  # crowded: every agent starts beside agent 0
            for k in range(1, 10):
                v = paths[0][0]
                for _ in range(int(rng.integers(0, 3))):
                    v = int(rng.choice(adj[v]))
                paths[k] = [v] + paths[k][1:6]
        paths = [np.asarray(p, dtype=np.int32) if k % 2 else p for k, p in enumerate(paths)]
        table = det.table(paths)
        mine = ll.table(paths)
        assert np.array_equal(mine.earliest, table.earliest) and np.array_equal(mine.endpoint, table.endpoint)
        assert ll.summary(table) == (table.num_conflicting_pairs, table.first_pair())
        conflicting += table.num_conflicting_pairs
        for k in range(10):
            e, ep = det.row(paths, k)
            f, fp = ll.row(paths, k)
            assert e.dtype == f.dtype and ep.dtype == fp.dtype
            assert np.array_equal(e, f) and np.array_equal(ep, fp)
    assert conflicting > 30
    if model != "graph":
        assert vectorised[0] > 0  # some rows took the vectorised narrow phase


@pytest.mark.parametrize("model", ["swept", "kinematic"])
def test_splitter_scans(model):
    """Disjoint splitting's scans over every move on the compiled core: the same moves, in the
    same order, as the NumPy scans, for moves, waits and vertices at several radius sums."""
    from search.kernels import choose_kernels
    from search.splitting import DisjointSplitter

    inst = random_instance("box", 6, 8, 300, conflict_model=model)
    ref = DisjointSplitter(inst, choose_kernels(inst, "python"))
    mine = DisjointSplitter(inst, choose_kernels(inst, "compiled"))
    rng = np.random.default_rng(5)
    adj = inst.roadmap.adjacency
    found = 0
    for _ in range(25):
        u = int(rng.integers(inst.roadmap.num_vertices))
        v = int(rng.choice(adj[u] + [u]))
        rsum = float(rng.choice([0.2, 0.5, 1.0, 1.7]))
        want = ref._moves_conflicting(u, v, rsum)
        assert mine._moves_conflicting(u, v, rsum) == want
        assert mine._moves_near(v, rsum) == ref._moves_near(v, rsum)
        found += len(want)
    assert found > 100


def test_hop_distances():
    """The compiled breadth-first search gives the roadmap's hop distances (unreachable ones too,
    on a roadmap with walls that cut it)."""
    inst = random_instance("maze", 4, 5, 100)
    ll = native.LowLevel(inst)
    rm = inst.roadmap
    cut = 0
    for v in range(0, rm.num_vertices, 3):
        want = rm.hop_distances_to(v).tolist()
        assert ll.dist(v).tolist() == want
        cut += want.count(UNREACHABLE)
    assert cut > 0


@pytest.mark.parametrize("model", MODELS)
def test_both_kernels_answer_every_call_of_the_protocol_alike(model):
    """``search.kernels``: the reference and the compiled core, through the one interface a
    search uses, on random constraint tables and paths: the same SIPP, A* (plain and fewest
    conflicts), A*-epsilon, MDD and reserved (prioritized planning's) answers, the same CAT
    counts (as a path's conflicts), conflict rows and tables, and the same move scans."""
    from test_planners import random_table

    from search.kernels import choose_kernels

    inst = random_instance("box", 6, 8, 150 if model == "graph" else 300, conflict_model=model)
    py, co = choose_kernels(inst, "python"), choose_kernels(inst, "compiled")
    rm = inst.roadmap
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(80):
        if compared == 20:
            break
        s, g = (int(x) for x in rng.choice(rm.num_vertices, 2, replace=False))
        if not rm.reachable(s, g):
            continue
        free = space_time_astar(rm.adjacency, rm.hop_distances_to(g).tolist(), s, g, ConstraintTable((), g))
        table = random_table(rng, rm, free, g)
        paths = _random_paths(inst, rng, 6, 20)
        agent = int(rng.integers(6))
        paths[agent] = free
        answers = []
        for k in (py, co):
            a, b, c = SearchStats(), SearchStats(), SearchStats()
            path = k.sipp(s, g, table, a)
            cat = k.cat(paths, agent)
            answer = [path, (a.calls, a.expansions), k.astar(s, g, table, b), k.astar(s, g, table, b, cat)]
            lex = answer[-1]
            answer.append(None if lex is None else path_conflicts(cat, lex))
            r = k.focal(s, g, table, 1.3, cat, c)
            answer.append(None if r is None else (list(r[0]), float(r[1])))
            if path is not None:
                answer.append(k.mdd(s, g, table, len(path) - 1))
            e, p = k.row(paths, agent)
            t = k.table(paths)
            answer += [e.tolist(), p.tolist(), t.earliest.tolist(), k.summary(t)]
            answer += [k.moves_conflicting(s, free[1], 0.3), k.moves_near(g, 0.3)]
            d = SearchStats()
            answer += [k.reserved(s, g, paths, agent, d, math.inf), (d.calls, d.expansions)]
            answers.append(answer)
        assert answers[0] == answers[1]
        compared += 1
    assert compared == 20


@pytest.mark.parametrize("model", MODELS)
def test_prioritized_planning_is_the_same_on_both_cores(model):
    """PP's every low-level call through either core: the same paths (or the same failure) and the
    same expansions, on instances dense enough that agents must wait for each other."""
    from search.pp import prioritized_planning

    detours = 0
    for env, m, seed in (("maze", 20, 1), ("box", 10, 2), ("maze", 30, 3)):
        inst = random_instance(env, m, seed, 100 if model == "graph" else 300, conflict_model=model)
        a, b = (prioritized_planning(inst, core=c) for c in ("python", "compiled"))
        assert (a.status, a.paths) == (b.status, b.paths)
        assert (a.stats.low_level_calls, a.stats.low_level_expansions) == (
            b.stats.low_level_calls,
            b.stats.low_level_expansions,
        )
        rm = inst.roadmap
        free = sum(int(rm.hop_distances_to(int(g))[int(s)]) for s, g in zip(inst.starts, inst.goals))
        detours += a.paths is None or a.flowtime > free
    assert detours >= 2  # the reservations bit: agents waited, went round or found no way
