"""The vectorised detector against the independent validator and brute-force references."""

import dataclasses

import numpy as np
import pytest
from helpers import grid_instance_open, line_instance, random_walks

from search import conflicts as C
from search.conflicts import ConflictDetector
from search.instance import random_instance
from search.validate import validate


def brute_conflicts(instance, paths):
    """Every (t, i, j) in conflict according to the independent validator."""
    goal_inst = dataclasses.replace(instance, goals=np.array([p[-1] for p in paths]))
    return validate(goal_inst, paths).inter_agent


@pytest.mark.parametrize("model", ["swept", "kinematic", "graph"])
@pytest.mark.parametrize("backend", [pytest.param("jax", marks=pytest.mark.slow), "numpy"])  # jax: compiles
def test_detector_agrees_with_validator_on_random_solutions(model, backend):
    rng = np.random.default_rng(1)
    for seed in range(3):
        inst = random_instance("box" if seed % 2 else "maze", 6, seed, num_vertices=300).with_conflict_model(model)
        det = ConflictDetector.for_instance(inst, backend=backend)
        for _ in range(4):
            paths = random_walks(inst, rng, 12)
            goal_inst = dataclasses.replace(inst, goals=np.array([p[-1] for p in paths]))
            rep = validate(goal_inst, paths)
            first = det.first_conflict(paths)
            assert (first is None) == rep.ok
            got = [(c.t, c.i, c.j) for c in det.all_conflicts(paths)]
            assert got == rep.inter_agent
            table = det.table(paths)
            if first is not None:
                assert table.first_pair()[:3] == (first.i, first.j, first.t)


def test_first_conflict_matches_brute_force_order():
    rng = np.random.default_rng(7)
    inst = random_instance("maze", 5, 3, num_vertices=200)
    det = ConflictDetector.for_instance(inst, backend="jax")
    for _ in range(5):
        paths = random_walks(inst, rng, 10)
        ref = brute_conflicts(inst, paths)
        got = det.all_conflicts(paths)
        assert [(c.t, c.i, c.j) for c in got] == ref
        first = det.first_conflict(paths)
        assert (first is None and not ref) or (first.t, first.i, first.j) == ref[0]


def test_swept_but_not_kinematic():
    # Agent 0 moves right along y=0; agent 1 crosses its line behind it, later in the step.
    xs = [[0.0, 0.0], [1.0, 0.0], [0.2, 0.5], [0.2, -0.5]]
    inst = line_instance(xs, [0, 2], [1, 3], radius=0.05, edges=[(0, 1), (2, 3)])
    paths = [np.array([0, 1]), np.array([2, 3])]
    for backend in ("jax", "numpy"):
        sw = ConflictDetector.for_instance(inst, backend).first_conflict(paths)
        assert sw is not None and sw.kind == "motion" and sw.t == 1
        assert (
            ConflictDetector.for_instance(inst.with_conflict_model("kinematic"), backend).first_conflict(paths) is None
        )
    assert not validate(inst, paths).ok
    assert validate(inst.with_conflict_model("kinematic"), paths).ok


def test_endpoint_versus_motion_kind():
    inst = line_instance([0.0, 1.0, 2.0], [0, 2], [1, 1], radius=0.1)
    c = ConflictDetector.for_instance(inst, "jax").first_conflict([np.array([0, 1]), np.array([2, 1])])
    assert (c.i, c.j, c.t, c.from_i, c.from_j, c.to_i, c.to_j, c.kind) == (0, 1, 1, 0, 2, 1, 1, "vertex")
    inst = line_instance([0.0, 1.0], [0, 1], [1, 0], radius=0.1)
    c = ConflictDetector.for_instance(inst, "numpy").first_conflict([np.array([0, 1]), np.array([1, 0])])
    assert (c.t, c.kind) == (1, "motion")


@pytest.mark.parametrize("radius", [0.2, 0.3, 0.35])
def test_kinematic_equals_graph_on_grids(radius):
    rng = np.random.default_rng(int(radius * 100))
    for _trial in range(20):
        cells = rng.choice(25, size=8, replace=False)
        inst = grid_instance_open(5, 5, cells[:4].tolist(), cells[4:].tolist(), radius=radius)
        paths = random_walks(inst, rng, 8, p_move=0.7)
        dg = ConflictDetector.for_instance(inst, "numpy")
        dk = ConflictDetector.for_instance(inst.with_conflict_model("kinematic"), "jax")
        # Same first conflict and same earliest step per pair. (After two agents shared a vertex,
        # kinematic also flags the step that leaves it; graph counts that contact once.)
        assert dg.first_conflict(paths) == dk.first_conflict(paths)
        np.testing.assert_array_equal(dg.table(paths).earliest, dk.table(paths).earliest)
        np.testing.assert_array_equal(dg.table(paths).endpoint, dk.table(paths).endpoint)
        goal_inst = dataclasses.replace(inst, goals=np.array([p[-1] for p in paths]))
        assert validate(goal_inst, paths).ok == validate(goal_inst.with_conflict_model("kinematic"), paths).ok


def test_backends_agree_and_tie_break_is_lexicographic():
    rng = np.random.default_rng(3)
    inst = random_instance("maze", 12, 5, num_vertices=150)
    dj = ConflictDetector.for_instance(inst, "jax")
    dn = ConflictDetector.for_instance(inst, "numpy")
    for _ in range(10):
        paths = random_walks(inst, rng, 15)
        a, b = dj.first_conflict(paths), dn.first_conflict(paths)
        assert a == b
        ta, tb = dj.table(paths), dn.table(paths)
        np.testing.assert_array_equal(ta.earliest, tb.earliest)
        np.testing.assert_array_equal(ta.endpoint, tb.endpoint)
        if a is not None:
            # no conflict is earlier, and none at the same step has a smaller pair
            for c in dj.all_conflicts(paths):
                assert (c.t, c.i, c.j) >= (a.t, a.i, a.j)


@pytest.mark.parametrize("backend", [pytest.param("jax", marks=pytest.mark.slow), "numpy"])
def test_incremental_update_equals_full_recomputation(backend):
    rng = np.random.default_rng(11)
    inst = random_instance("maze", 10, 2, num_vertices=200)
    det = ConflictDetector.for_instance(inst, backend)
    paths = random_walks(inst, rng, 20)
    table = det.table(paths)
    for _ in range(8):
        k = int(rng.integers(inst.num_agents))
        paths[k] = random_walks(inst, rng, 30)[k]  # possibly longer than before: a new bucket
        table = det.update(table, paths, k)
        full = det.table(paths)
        np.testing.assert_array_equal(table.earliest, full.earliest)
        np.testing.assert_array_equal(table.endpoint, full.endpoint)
        assert det.first_from_table(table, paths) == det.first_conflict(paths)
        assert table.num_conflicting_pairs == det.count_conflicting_pairs(paths)


def test_compiles_once_per_bucket():
    rng = np.random.default_rng(5)
    inst = random_instance("maze", 9, 4, num_vertices=200, conflict_model="kinematic")
    det = ConflictDetector.for_instance(inst, "jax")
    before = sum(v for k, v in C.TRACE_COUNTS.items() if k[1] == "kinematic")
    lengths = set()
    for _ in range(40):
        paths = random_walks(inst, rng, int(rng.integers(2, 15)))  # up to 14 steps: buckets 8, 16
        lengths.add(max(len(p) for p in paths))
        det.first_conflict(paths)
        det.row(paths, int(rng.integers(9)))
    after = sum(v for k, v in C.TRACE_COUNTS.items() if k[1] == "kinematic")
    assert len(lengths) > 5
    assert after - before <= 4  # two kernels x two step buckets


@pytest.mark.slow
def test_padding_agents_and_steps_do_not_change_results():
    rng = np.random.default_rng(9)
    inst = random_instance("box", 5, 1, num_vertices=300)
    det = ConflictDetector.for_instance(inst, "jax")
    for _ in range(5):
        paths = random_walks(inst, rng, 10)
        longer = [np.concatenate([p, np.full(7, p[-1])]) for p in paths]
        assert det.first_conflict(paths) == det.first_conflict(longer)
        np.testing.assert_array_equal(det.table(paths).earliest, det.table(longer).earliest)


@pytest.mark.parametrize("env,model", [("maze", "swept"), ("box", "swept"), ("box", "kinematic"), ("maze", "graph")])
def test_reservation_table_counts_match_exhaustive_check(env, model):
    """Broad phase + pruned narrow phase against the plain vectorised test over every agent."""
    from search.conflicts import ReservationTable, motion_conflicts, vertex_reach

    rng = np.random.default_rng(2)
    inst = random_instance(env, 8, 3, num_vertices=300).with_conflict_model(model)
    rm = inst.roadmap
    paths = random_walks(inst, rng, 15)
    from search.cat import CATFactory

    tables = [ReservationTable(rm.positions, inst.radii, model, paths, 0, vertex_reach(rm)), CATFactory(inst)(paths, 0)]
    others = [k for k in range(1, 8)]
    horizon = max(len(paths[k]) for k in others) - 1
    at = lambda p, t: p[min(t, len(p) - 1)]
    hits = 0
    for _ in range(300):
        t = int(rng.integers(1, horizon + 4))
        # candidate moves from a vertex near some other agent, so that conflicts occur
        k0 = others[int(rng.integers(len(others)))]
        u = int(at(paths[k0], t - 1)) if rng.random() < 0.7 else int(rng.integers(rm.num_vertices))
        vs = list(rm.neighbors(u)) + [u]
        got = [res.move_conflicts(u, vs, t) for res in tables]  # plain, cached (or GraphCAT)
        pos = rm.positions
        for c, v in enumerate(vs):
            want = 0
            for k in others:
                a, b = int(at(paths[k], t - 1)), int(at(paths[k], t))
                conf, _ = motion_conflicts(
                    np, model, pos[u], pos[v], pos[a], pos[b], u, v, a, b, inst.radii[0] + inst.radii[k]
                )
                want += int(conf)
            assert got[0][c] == want and got[1][c] == want
            hits += want
    assert hits > 20
