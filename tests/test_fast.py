"""The fast architecture and the learned linear baseline: incremental scoring equals scoring from
scratch on real CBS trees, invariances, padding, no compilation inside a search, learning."""

import math
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jgt import heuristic as H
from jgt.architectures import init_params
from jgt.dataset import unpad_solution
from jgt.fast import FastRanker
from jgt.heuristic import FastHeuristic
from jgt.linear import FEATURES, LinearHeuristic, candidate_features, candidates_features, reference_features
from jgt.model import ModelConfig, make_graph, make_solutions
from jgt.synthetic import synthetic_shards
from jgt.train import TrainConfig, train
from search import native
from search.cbs import ConflictBasedSearch, focal_cbs
from search.conflicts import NO_CONFLICT, ConflictDetector
from search.ecbs import ECBS
from search.heuristics import Candidate
from search.instance import random_instance
from search.validate import validate

CFG = ModelConfig(arch="fast", d_model=16, mp_layers=1, encoder_layers=2, path_layers=2, heads=2, node_features=True)


@pytest.fixture(scope="module")
def fast():
    h = FastHeuristic(FastRanker(CFG), init_params(CFG, jax.random.PRNGKey(1)))
    h.warm_steps = 48  # paths on these 300-vertex roadmaps stay shorter: fewer compilations
    return h


def full_phi(model, params, inst, sols, m_pad=None, t_pad=None, n_pad=None, feats=None):
    """phi from scratch: every path encoded, one padded batch, the table recomputed; ``feats``:
    the node features `[B, F]` (zeros if None)."""
    rm = inst.roadmap
    g = make_graph(rm.positions, rm.edges, n_pad or rm.num_vertices, rm.num_edges)
    m = len(sols[0])
    mp = m_pad or m
    tp = t_pad or max(len(p) for s in sols for p in s)
    det = ConflictDetector.for_instance(inst, backend="numpy")
    e = np.full((len(sols), mp, mp), NO_CONFLICT, np.int32)
    ep = np.zeros((len(sols), mp, mp), bool)
    for k, s in enumerate(sols):
        tab = det.table(s)
        e[k, :m, :m], ep[k, :m, :m] = tab.earliest, tab.endpoint
    s = make_solutions(sols, mp, tp)
    f = None if feats is None else jnp.asarray(np.stack(feats), jnp.float32)
    return np.asarray(model.apply(params, g, s, jnp.asarray(e), jnp.asarray(ep), f))


@pytest.mark.slow
@pytest.mark.parametrize("env,agents,seed", [("maze", 6, 3), ("box", 5, 1)])
def test_incremental_scores_equal_scores_from_scratch_on_cbs_trees(fast, env, agents, seed):
    inst = random_instance(env, agents, seed, num_vertices=300)
    # the paper's CBS: larger trees than with its improvements
    s = ConflictBasedSearch(
        inst, w=math.inf, psi=fast, record_tree=True, node_limit=40, time_limit=600, options="paper"
    )
    r = s.solve()
    assert r.stats.nodes_generated >= 3
    tree = r.tree
    # the search scored every node incrementally; score them again in the same order and compare
    fast.reset(inst)
    det = ConflictDetector.for_instance(inst, backend="numpy")
    got, want_sols, feats = [], [], []
    for n in tree.nodes:
        paths = tree.paths(n.id)
        tab = det.table(paths)
        c = Candidate(n.id, n.depth, n.cost, n.num_conflicts, paths, n.lb, n.agent, -1, tab.earliest, tab.endpoint)
        got.append(fast.phi([c])[0])
        want_sols.append(paths)
        feats.append(candidate_features(c))
    assert len({tuple(f) for f in feats}) > 1  # the node features vary across the tree
    want = full_phi(fast.model, fast.params, inst, want_sols, feats=feats)
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-5)
    # incremental: a child re-encodes only its new path (the shared ones are cached objects)
    fast.reset(inst)
    c0 = [Candidate(0, 0, 0, 0, tree.paths(0), 0, -1, -1, *_tab(det, tree.paths(0)))]
    fast.phi(c0)
    assert fast.encoded == agents
    child = list(c0[0].paths)
    child[1] = list(child[1]) + [child[1][-1]] if len(child[1]) < 2 else list(child[1])[::-1]
    fast.phi([Candidate(1, 1, 0, 0, child, 0, 1, 0, *_tab(det, child))])
    assert fast.encoded == agents + 1


def _tab(det, paths):
    t = det.table(paths)
    return t.earliest, t.endpoint


@pytest.mark.slow
def test_fast_model_invariances_and_padding(fast):
    inst = random_instance("maze", 5, 7, num_vertices=200)
    s = ConflictBasedSearch(inst)
    paths = s.root().root_paths
    a = full_phi(fast.model, fast.params, inst, [paths])[0]
    # agent order
    perm = [3, 0, 4, 1, 2]
    b = full_phi(fast.model, fast.params, inst, [[paths[k] for k in perm]])[0]
    # padded agents, steps and vertices
    c = full_phi(fast.model, fast.params, inst, [paths], m_pad=8, t_pad=64, n_pad=256)[0]
    assert abs(a - b) < 1e-5 and abs(a - c) < 1e-5
    # vertex relabelling: permute the roadmap and the paths with it
    rm = inst.roadmap
    rng = np.random.default_rng(0)
    new = rng.permutation(rm.num_vertices)  # old id -> new id
    pos = np.zeros_like(rm.positions)
    pos[new] = rm.positions
    from search.roadmap import Roadmap

    rm2 = Roadmap.from_edges(pos, new[rm.edges], rm.num_vertices)
    import dataclasses

    inst2 = dataclasses.replace(inst, roadmap=rm2, starts=new[inst.starts], goals=new[inst.goals])
    d = full_phi(fast.model, fast.params, inst2, [[new[np.asarray(p)] for p in paths]])[0]
    assert abs(a - d) < 1e-4


@pytest.mark.slow
def test_no_compilation_inside_searches_after_warm_up(fast):
    inst = random_instance("maze", 8, 4, num_vertices=300)
    for m in (3, 5, 8):
        sub = inst.with_agents(m)
        fast.warm_up(sub)
        before = sum(H.TRACE_COUNTS.values())
        r = focal_cbs(sub, w=math.inf, psi=fast, time_limit=600, node_limit=60)
        assert r.stats.time_warmup_s > 0
        assert sum(H.TRACE_COUNTS.values()) == before, m  # warm_up ran inside solve too: nothing new
        if r.paths is not None:
            assert validate(sub, r.paths).ok


@pytest.mark.slow
def test_warm_up_covers_the_long_paths_of_a_long_search(fast):
    """Maze 20 seed 7 grows paths to 112-128 steps within 60 nodes, past the default 96 warm
    steps: the warm-up's horizon (twice the longest shortest path plus 32) covers them."""
    from jgt.psi import warm_horizon

    inst = random_instance("maze", 20, 7)
    assert warm_horizon(inst, 96) >= 128
    fast.warm_up(inst)
    before = sum(H.TRACE_COUNTS.values())
    focal_cbs(inst, w=math.inf, psi=fast, time_limit=600, node_limit=60)
    assert sum(H.TRACE_COUNTS.values()) == before


def test_linear_ranker_learns_a_synthetic_task_and_matches_search_features(tmp_path):
    cfg = ModelConfig(arch="linear")
    res = train(
        synthetic_shards(12, 0),
        synthetic_shards(4, 1),
        str(tmp_path / "lin"),
        cfg,
        TrainConfig(steps=300, eval_every=100, checkpoint_every=300, learning_rate=0.05),
        progress=False,
    )
    assert res["best"]["accuracy"] > 0.9
    h = H.load_heuristic(str(tmp_path / "lin"))
    assert isinstance(h, LinearHeuristic)
    # the features a search passes equal the dataset's for the same node (CBS tree shards)
    inst = random_instance("maze", 5, 11, num_vertices=200)
    r = ConflictBasedSearch(inst, record_tree=True, time_limit=600, node_limit=5000).solve()
    assert r.status == "solved"
    from jgt.dataset import read_shard, samples_from_tree, write_shard

    path = write_shard(str(tmp_path), 0, inst, samples_from_tree(r.tree), {"conflict_model": "swept"})
    shard = read_shard(path)
    det = ConflictDetector.for_instance(inst, backend="numpy")
    recs = {x["id"]: x for x in r.tree.records()}
    for k, nid in enumerate(shard.node_id):
        rec = recs[int(nid)]
        sol = unpad_solution(shard.paths[k])
        tab = det.table(sol)
        c = Candidate(
            int(nid),
            rec["depth"],
            rec["cost"],
            rec["num_conflicts"],
            sol,
            rec["lower_bound"],
            rec["agent"] if rec["constraints"] else -1,
            -1,
            tab.earliest,
            tab.endpoint,
        )
        np.testing.assert_allclose(candidate_features(c), shard.node_features()[k], rtol=1e-6)


@pytest.mark.slow
def test_linear_skip_adds_the_linear_ranker_to_the_fast_model(tmp_path):
    """A fast model fine-tuned with ``linear_skip`` from a model without one starts as that model
    (the skip at zero), with ``init_skip_from`` as that model plus the linear ranker, and with the
    network gate as well as the linear ranker alone, to float tolerance (the gate then moves when
    trained); the wrong sources are refused."""
    import dataclasses

    from jgt.checkpoints import save_checkpoint
    from jgt.config import make_optimizer
    from jgt.dataset import batches
    from jgt.train import batch_phi, load_model, loader_options, overlay_params
    from search.errors import InputError

    tr, va = synthetic_shards(6, 0), synthetic_shards(3, 1)
    # two source checkpoints with random (non-zero) parameters, written without training
    for name, cfg, seed in (("src", CFG, 5), ("lin", ModelConfig(arch="linear"), 6)):
        p = init_params(cfg, jax.random.PRNGKey(seed))
        opt = make_optimizer(TrainConfig()).init(p)
        save_checkpoint(str(tmp_path / name), 0, p, opt, {"model": cfg.to_json(), "best": {"step": 0}}, best=True)
    skip = dataclasses.replace(CFG, linear_skip=True)
    frozen = TrainConfig(learning_rate=0.0, weight_decay=0.0, steps=2, eval_every=2, checkpoint_every=2)
    src, lin = str(tmp_path / "src"), str(tmp_path / "lin")
    train(tr, va, str(tmp_path / "both"), skip, frozen, progress=False, init_from=src, init_skip_from=lin)
    b = next(batches(va, np.random.default_rng(0), 3, 32, **loader_options("fast")))

    def score(model, params):
        return np.asarray(jax.jit(lambda p: batch_phi(model, p, b))(params))

    phi = {k: score(*load_model(str(tmp_path / k))[:2]) for k in ("src", "lin", "both")}
    # the skip added without a linear source: the source model's parameters, the skip at zero
    phi["zero"] = score(
        FastRanker(skip), overlay_params(init_params(skip, jax.random.PRNGKey(3)), load_model(src)[1], src)
    )
    keep = b["sample_mask"]
    assert np.abs(phi["lin"][keep]).max() > 1e-3  # the linear ranker is not zero
    np.testing.assert_allclose(phi["zero"][keep], phi["src"][keep], atol=1e-5)
    np.testing.assert_allclose(phi["both"][keep], phi["src"][keep] + phi["lin"][keep], atol=1e-4)
    assert load_model(str(tmp_path / "both"))[2]["init_skip_from"]["checkpoint"] == os.path.join("..", "lin")
    # with the network gate (at zero) as well, the fine-tune starts exactly at the linear ranker
    gated = dataclasses.replace(skip, network_gate=True)
    train(tr, va, str(tmp_path / "gated"), gated, frozen, progress=False, init_from=src, init_skip_from=lin)
    phi["gated"] = score(*load_model(str(tmp_path / "gated"))[:2])
    np.testing.assert_allclose(phi["gated"][keep], phi["lin"][keep], atol=1e-5)
    # and the gate lets the network in: a step with a learning rate moves phi off the linear ranker
    moving = dataclasses.replace(frozen, learning_rate=0.05)
    train(tr, va, str(tmp_path / "moved"), gated, moving, progress=False, init_from=src, init_skip_from=lin)
    gate = load_model(str(tmp_path / "moved"))[1]["params"]["interaction"]["gate"]
    assert abs(float(gate)) > 1e-3
    with pytest.raises(InputError, match="no linear skip"):
        train(tr, va, str(tmp_path / "x"), CFG, frozen, progress=False, init_from=src, init_skip_from=lin)
    with pytest.raises(InputError, match="not a linear model"):
        train(tr, va, str(tmp_path / "y"), skip, frozen, progress=False, init_from=src, init_skip_from=src)
    with pytest.raises(InputError, match="differs"):  # a skip cannot be taken away
        train(tr, va, str(tmp_path / "w"), CFG, frozen, progress=False, init_from=str(tmp_path / "both"))


@pytest.mark.parametrize("planner", ["ecbs", "eecbs"])
def test_focal_labels_features_equal_what_ecbs_passes_its_focal_order(tmp_path, planner):
    """Features of FOCAL labels (``jgt.dataset.focal_samples_from_tree``, stored and read back)
    equal those of the candidates ECBS / EECBS passed to their FOCAL order for the same nodes,
    lower bound (below the cost in these trees) and replanned agent included."""
    from jgt.dataset import focal_samples_from_tree, read_shard, write_shard
    from search.ecbs import ECBS, EECBS

    class Recorder:
        """ECBS's own FOCAL order (conflicting pairs, cost), keeping every candidate's features."""

        name = "recorder"

        def __init__(self):
            self.seen = {}

        def warm_up(self, instance):
            pass

        def reset(self, instance, rng):
            pass

        def score(self, candidates):
            for c in candidates:
                self.seen[c.node_id] = candidate_features(c)
            return [(c.num_conflicts, c.cost) for c in candidates]

    cls = ECBS if planner == "ecbs" else EECBS
    compared = slack = 0
    for seed in range(12):
        inst = random_instance("maze", 14, seed, num_vertices=200)
        rec = Recorder()
        r = cls(inst, w=1.1, psi=rec, record_tree=True, node_limit=400, time_limit=600).solve()
        if r.status != "solved":
            continue
        samples = focal_samples_from_tree(r.tree)
        if not len(samples["positive"]):
            continue
        shard = read_shard(write_shard(str(tmp_path), seed, inst, samples, {"conflict_model": "swept"}))
        feats = shard.node_features()
        for k, nid in enumerate(shard.node_id):
            np.testing.assert_allclose(feats[k], rec.seen[int(nid)], rtol=1e-6)
            compared += 1
        slack += int((shard.lower_bound < shard.cost).sum())
    assert compared >= 20 and slack >= 1


@pytest.mark.skipif(not native.available(), reason="search._core is not built")
def test_compiled_node_features_equal_the_numpy_reference_bit_for_bit():
    """``candidates_features`` (one compiled pass per conflict table) against
    ``reference_features`` (NumPy), on the tables of a real ECBS tree and on edge cases: no
    conflict, the root's agent -1, a conflict at step 0, every pair in conflict."""
    inst = random_instance("maze", 12, 4, num_vertices=300)
    r = ECBS(inst, w=1.1, record_tree=True, node_limit=40).solve()
    det = ConflictDetector.for_instance(inst, backend="numpy")
    rng = np.random.default_rng(0)
    cands = []
    for n in r.tree.nodes:
        tab = det.table(r.tree.paths(n.id))
        agent = -1 if n.parent is None else int(rng.integers(0, 12))
        cands.append(
            Candidate(
                n.id,
                n.depth,
                int(n.cost),
                0,
                r.tree.paths(n.id),
                float(n.cost) - 2.5,
                agent,
                -1,
                tab.earliest,
                tab.endpoint,
            )
        )
    m = 5
    paths = [[0, 1, 2], [3, 4], [5], [6, 7, 8, 9], [1]]
    none = np.full((m, m), NO_CONFLICT, np.int32)
    full = np.zeros((m, m), np.int32)
    np.fill_diagonal(full, NO_CONFLICT)
    some = none.copy()
    some[1, 3] = some[3, 1] = 2
    ends = np.zeros((m, m), bool)
    ends[1, 3] = ends[3, 1] = True
    for e, ep, agent in (
        (none, ends & False, -1),
        (full, ~ends, 0),
        (some, ends, 3),
        (some, ends, -1),
        (full, ends, 4),
    ):
        cands.append(Candidate(0, 3, 11, 0, paths, 9.0, agent, -1, e, ep))
    assert len(cands) > 20
    tree_cands, edge = cands[:-5], cands[-5:]
    for batch in (tree_cands[:1], tree_cands[:2], tree_cands, edge):
        got = candidates_features(batch)
        want = reference_features(batch)
        assert got.dtype == np.float32 and got.shape == (len(batch), len(FEATURES))
        np.testing.assert_array_equal(got, want)
        for c, row in zip(batch, got):  # a node's features do not depend on its batch
            np.testing.assert_array_equal(candidate_features(c), row)
    # the edge cases, by hand: pairs, agents, mine, first, endpoint pairs (per agent where so defined)
    f = candidates_features(cands[-5:])
    assert f[0, 3] == 0 and f[0, 4] == 0 and f[0, 5] == 0 and f[0, 6] == 1.0 and f[0, 7] == 0
    assert (
        f[1, 3] == np.float32(10 / 5)
        and f[1, 4] == 1.0
        and f[1, 5] == 4
        and f[1, 6] == 0.0
        and f[1, 7] == np.float32(9 / 5)
    )
    assert (
        f[2, 3] == np.float32(1 / 5) and f[2, 4] == np.float32(2 / 5) and f[2, 5] == 1 and f[2, 7] == np.float32(1 / 5)
    )
    assert f[2, 6] == np.float32(2 / 4) and f[3, 5] == 0 and f[4, 7] == np.float32(1 / 5)
    assert f[2, 2] == np.float32((11 - 9.0) / 5) and f[2, 8] == np.float32(3 / 4)
