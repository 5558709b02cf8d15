"""The Graph Transformer: invariances, padding, temporal encoding, a reference computation, loss;
and the learned move preferences for LaCAM (jgt.moves): labels, losses, features, the pipeline."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import random_walks

from jgt.architectures import init_params
from jgt.loss import contrastive_loss
from jgt.model import (
    GraphTransformer,
    ModelConfig,
    make_graph,
    make_solutions,
    roadmap_graph,
    temporal_encoding,
)
from jgt.moves import (
    F_VERT,
    HOPS,
    Context,
    LearnedPreference,
    MovePolicy,
    choice_loss,
    expert_samples,
    features,
    features_jax,
    pad_to,
    padded,
    pair_loss,
    propagate,
)
from search.conflicts import quarter_bucket
from search.instance import random_instance
from search.kernels import compiled_available
from search.lacam.planner import lacam
from search.lacam.tables import build_tables
from search.validate import validate

CFG = ModelConfig(d_model=16, mp_layers=2, encoder_layers=2)


@pytest.fixture(scope="module")
def setup():
    inst = random_instance("maze", 4, 0, num_vertices=60)
    params = init_params(CFG, jax.random.PRNGKey(1))
    paths = random_walks(inst, np.random.default_rng(0), 6)
    return inst, params, paths


def phi(params, positions, edges, solutions, nv=None, ne=None, m=None, t=None, cfg=CFG):
    g = make_graph(positions, edges, nv, ne)
    m = m or max(len(s) for s in solutions)
    t = t or max(len(p) for s in solutions for p in s)
    return np.asarray(GraphTransformer(cfg).apply(params, g, make_solutions(solutions, m, t)))


@pytest.mark.slow
def test_invariant_to_agent_order_and_padding(setup):
    inst, params, paths = setup
    pos, e = inst.roadmap.positions, inst.roadmap.edges
    base = phi(params, pos, e, [paths])[0]
    perm = [paths[k] for k in (2, 0, 3, 1)]
    assert abs(phi(params, pos, e, [perm])[0] - base) < 1e-5
    padded = phi(params, pos, e, [paths], nv=128, ne=len(e) + 50, m=8, t=32)[0]
    assert abs(padded - base) < 1e-5
    assert np.isfinite(base)


@pytest.mark.slow
def test_roadmap_graph_pads_to_the_heuristics_buckets_without_changing_phi(setup):
    inst, params, paths = setup
    pos, e = inst.roadmap.positions, inst.roadmap.edges
    g = roadmap_graph(pos, e)
    assert g.positions.shape == (256, 2) and g.senders.shape == (1024,)  # 60 vertices, < 1024 edges
    assert int(g.edge_mask.sum()) == len(e) and int(g.vertex_mask.sum()) == len(pos)
    s = make_solutions([paths], len(paths), max(len(p) for p in paths))
    assert abs(float(GraphTransformer(CFG).apply(params, g, s)[0]) - phi(params, pos, e, [paths])[0]) < 1e-5
    big = np.zeros((4500, 2), np.int64)  # only the shape matters: 4500 edges pad to 5120, not 8192
    assert roadmap_graph(pos, big).senders.shape == (quarter_bucket(4500, 1024),) == (5120,)


@pytest.mark.slow
def test_invariant_to_vertex_relabelling(setup):
    inst, params, paths = setup
    pos, e = inst.roadmap.positions, inst.roadmap.edges
    base = phi(params, pos, e, [paths])[0]
    perm = np.random.default_rng(3).permutation(len(pos))  # new id of old vertex v is perm[v]
    inv = np.argsort(perm)
    pos2 = pos[inv]
    e2 = perm[e][np.random.default_rng(4).permutation(len(e))]
    paths2 = [perm[np.asarray(p)] for p in paths]
    assert abs(phi(params, pos2, e2, [paths2])[0] - base) < 1e-4


@pytest.mark.slow
def test_single_agent_single_step_is_finite(setup):
    inst, params, _ = setup
    v = int(inst.starts[0])
    out = phi(params, inst.roadmap.positions, inst.roadmap.edges, [[[v]]])
    assert np.isfinite(out).all()


@pytest.mark.slow
def test_temporal_encoding_sees_time_order(setup):
    inst, params, paths = setup
    pos, e = inst.roadmap.positions, inst.roadmap.edges
    p = [np.asarray(x) for x in paths]
    k = max(range(len(p)), key=lambda i: len(set(p[i].tolist())))
    rev = list(p)
    rev[k] = p[k][::-1]
    a, b = phi(params, pos, e, [p, rev])
    assert abs(a - b) > 1e-6
    cfg = ModelConfig(d_model=16, mp_layers=2, encoder_layers=2, temporal_encoding=False)
    params2 = init_params(cfg, jax.random.PRNGKey(1))
    # without temporal encoding, tokens are a set: reversing one full-length path changes nothing
    full = [np.concatenate([x, np.full(12 - len(x), x[-1])]) for x in p]
    rev = list(full)
    rev[k] = full[k][::-1]
    a, b = phi(params2, pos, e, [full, rev], cfg=cfg)
    assert abs(a - b) < 1e-5


def test_temporal_encoding_values():
    te = np.asarray(temporal_encoding(jnp.array([0, 3]), 8))
    k = np.arange(4)
    np.testing.assert_allclose(te[1, 0::2], np.sin(3 / 10000 ** (2 * k / 8)), rtol=1e-6)
    np.testing.assert_allclose(te[1, 1::2], np.cos(3 / 10000 ** (2 * k / 8)), rtol=1e-6)
    np.testing.assert_allclose(te[0], np.tile([0.0, 1.0], 4))


def _dense(p, x):
    return x @ np.asarray(p["kernel"]) + np.asarray(p["bias"])


def _mlp(p, x):
    keys = sorted(p, key=lambda s: int(s.split("_")[1]))
    for i, k in enumerate(keys):
        x = _dense(p[k], x)
        if i < len(keys) - 1:
            x = np.maximum(x, 0)
    return x


def _ln(p, x, eps=1e-6):
    mu = x.mean(-1, keepdims=True)
    var = ((x - mu) ** 2).mean(-1, keepdims=True)
    return (x - mu) / np.sqrt(var + eps) * np.asarray(p["scale"]) + np.asarray(p["bias"])


def reference_phi(params, cfg, pos, edges, paths):
    """Unbatched loops, written from the paper's equations (no padding anywhere)."""
    p = jax.tree_util.tree_map(np.asarray, params)["params"]
    tk, ag = p["tokenizer"], p["aggregator"]
    x = _dense(tk["f_x"], pos.astype(np.float64))
    y = _dense(tk["f_y"], (pos[edges[:, 1]] - pos[edges[:, 0]]).astype(np.float64))
    for k in range(cfg.mp_layers):
        new = x.copy()
        for i in range(len(pos)):
            msgs = [
                _mlp(tk[f"f_{k + 1}"], np.concatenate([x[j] - x[i], x[j], x[i], y[e]]))
                for e, (s, j) in enumerate(edges)
                if s == i
            ]
            if msgs:
                new[i] = x[i] + np.max(msgs, axis=0)
        x = new
    t_len = max(len(q) for q in paths)
    toks = []
    for q in paths:
        q = list(q) + [q[-1]] * (t_len - len(q))
        rho = np.stack([x[v] + np.asarray(temporal_encoding(jnp.array(t), cfg.d_model)) for t, v in enumerate(q)])
        tau = rho.max(axis=0)
        toks += [np.concatenate([r, tau]) for r in rho]
    seq = np.concatenate([np.asarray(ag["global_token"]), np.stack(toks)])
    for k in range(cfg.encoder_layers):
        lp = ag[f"encoder_{k}"]
        h = _ln(lp["LayerNorm_0"], seq)
        a = lp["MultiHeadDotProductAttention_0"]
        q = np.einsum("ld,dhk->lhk", h, a["query"]["kernel"]) + a["query"]["bias"]
        kk = np.einsum("ld,dhk->lhk", h, a["key"]["kernel"]) + a["key"]["bias"]
        v = np.einsum("ld,dhk->lhk", h, a["value"]["kernel"]) + a["value"]["bias"]
        logits = np.einsum("qhk,lhk->hql", q, kk) / np.sqrt(q.shape[-1])
        w = np.exp(logits - logits.max(-1, keepdims=True))
        w /= w.sum(-1, keepdims=True)
        o = np.einsum("hql,lhk->qhk", w, v)
        seq = seq + np.einsum("qhk,hkd->qd", o, a["out"]["kernel"]) + a["out"]["bias"]
        h = _ln(lp["LayerNorm_1"], seq)
        seq = seq + _mlp(lp["MLP_0"], h)
    out = _ln(ag["LayerNorm_0"], seq[0])
    return float(_mlp(ag["head"], out)[0])


@pytest.mark.slow
def test_matches_unbatched_reference(setup):
    inst, params, paths = setup
    pos = inst.roadmap.positions[:20]
    e = inst.roadmap.edges
    e = e[(e[:, 0] < 20) & (e[:, 1] < 20)]
    sol = [[0, 1, 2], [5, 5, 6, 7], [9]]
    got = phi(params, pos, e, [sol], nv=32, ne=len(e) + 7, m=4, t=8)[0]
    ref = reference_phi(params, CFG, pos, e, sol)
    assert abs(got - ref) < 1e-4 * max(1.0, abs(ref))


def test_contrastive_loss_hand_computed():
    phi = jnp.array([[0.0, 0.5, 0.05, 9.0]])
    positive = jnp.array([[True, False, False, True]])
    depth = jnp.array([[2, 1, 3, 0]])
    mask = jnp.array([[True, True, True, False]])
    # valid pairs: (0, 1) only (sample 2 is deeper than 0; sample 3 is padding)
    loss, acc, n = contrastive_loss(phi, positive, depth, mask, gamma=0.1)
    assert int(n) == 1 and abs(float(loss) - max(0, 0.1 + 0.0 - 0.5)) < 1e-7 and float(acc) == 1.0
    depth = jnp.array([[3, 1, 3, 0]])  # now (0, 2) is valid too: hinge 0.1 - 0.05 = 0.05
    loss, acc, n = contrastive_loss(phi, positive, depth, mask, gamma=0.1)
    assert int(n) == 2 and abs(float(loss) - 0.05 / 2) < 1e-7 and float(acc) == 1.0
    # sibling pairs only: (0, 2) has equal depth 3; (0, 1) is dropped
    loss, acc, n = contrastive_loss(phi, positive, depth, mask, gamma=0.1, equal_depth=True)
    assert int(n) == 1 and abs(float(loss) - 0.05) < 1e-7
    # FOCAL groups: a grouped positive pairs with its own group's negatives, whatever the depths
    # (sample 2, deeper, joins; sample 1, of another group, leaves); group -1 keeps the depth rule
    group = jnp.array([[0, 1, 0, 0]])
    loss, acc, n = contrastive_loss(phi, positive, jnp.array([[2, 1, 3, 0]]), mask, gamma=0.1, group=group)
    assert int(n) == 1 and abs(float(loss) - 0.05) < 1e-7
    loss, acc, n = contrastive_loss(phi, positive, jnp.array([[2, 1, 3, 0]]), mask, gamma=0.1, group=-1 + 0 * group)
    assert int(n) == 1 and abs(float(loss) - 0.0) < 1e-7  # the depth rule: (0, 1) only
    none = contrastive_loss(phi, jnp.zeros_like(positive), depth, mask)
    assert float(none[0]) == 0.0 and int(none[2]) == 0 and np.isfinite(float(none[0]))
    g = jax.grad(lambda f: contrastive_loss(f, jnp.zeros_like(positive), depth, mask)[0])(phi)
    assert np.isfinite(np.asarray(g)).all()


@pytest.mark.slow
def test_last_layer_global_token_only_is_exact(setup):
    inst, params, paths = setup
    g = make_graph(inst.roadmap.positions, inst.roadmap.edges)
    s = make_solutions([paths, paths[::-1]], 6, 16)
    fast = GraphTransformer(CFG).apply(params, g, s)
    full = GraphTransformer(CFG, first_only=False).apply(params, g, s)
    np.testing.assert_allclose(np.asarray(fast), np.asarray(full), rtol=1e-5, atol=1e-6)


@pytest.mark.slow
def test_token_conflicts_match_the_validator():
    import dataclasses

    from jgt.model import token_conflicts
    from search.validate import validate

    inst = random_instance("box", 6, 2, num_vertices=300)
    paths = random_walks(inst, np.random.default_rng(5), 12)
    inst = dataclasses.replace(inst, goals=np.array([p[-1] for p in paths]))
    t = max(len(p) for p in paths)
    s = make_solutions([paths], 8, t, radii=inst.radii)
    got = np.asarray(
        token_conflicts(
            jnp.asarray(inst.roadmap.positions, jnp.float32),
            s.paths[0],
            s.agent_mask[0],
            s.radii[0],
            inst.conflict_model,
        )
    )
    want = np.zeros((8, t), int)
    report = validate(inst, paths, max_errors=10**6)
    for step, i, j in report.inter_agent:
        want[i, step] += 1
        want[j, step] += 1
    assert report.inter_agent, "the fixture should have conflicts"
    np.testing.assert_array_equal(got, want)


@pytest.mark.slow
def test_conflict_features_invariant_and_sensitive(setup):
    inst, _, paths = setup
    cfg = ModelConfig(d_model=16, mp_layers=1, encoder_layers=1, conflict_features=True)
    params = init_params(cfg, jax.random.PRNGKey(2))
    pos, e = inst.roadmap.positions, inst.roadmap.edges
    g = make_graph(pos, e)
    model = GraphTransformer(cfg)
    perm = [paths[k] for k in (2, 0, 3, 1)]
    radii = inst.radii
    a, b = np.asarray(model.apply(params, g, make_solutions([paths, perm], 4, 16, radii=radii)))
    assert abs(a - b) < 1e-5
    # the same paths with agents so large that every pair conflicts: the features change phi
    c = np.asarray(model.apply(params, g, make_solutions([paths], 4, 16, radii=np.full(4, 5.0))))[0]
    assert abs(a - c) > 1e-6


@pytest.mark.slow
def test_arrival_flags_and_features():
    from jgt.model import arrived

    paths = jnp.array([[3, 4, 5, 5, 5], [7, 7, 8, 7, 7], [2, 2, 2, 2, 2]])
    np.testing.assert_array_equal(np.asarray(arrived(paths)), [[0, 0, 1, 1, 1], [0, 0, 0, 1, 1], [1, 1, 1, 1, 1]])
    inst = random_instance("maze", 2, 0, num_vertices=60)
    g = make_graph(inst.roadmap.positions, inst.roadmap.edges)
    u, v = (int(x) for x in inst.roadmap.edges[0])
    # the same multiset of tokens, arriving at v at t = 2 or at t = 1: without temporal encoding
    # and agent identifier only the arrival features can tell them apart
    sols = make_solutions([[[v, u, v]], [[u, v, v]]], 1, 3)
    for on in (False, True):
        cfg = ModelConfig(
            d_model=16,
            mp_layers=1,
            encoder_layers=1,
            temporal_encoding=False,
            agent_identifier=False,
            arrival_features=on,
        )
        a, b = np.asarray(GraphTransformer(cfg).apply(init_params(cfg, jax.random.PRNGKey(3)), g, sols))
        assert (abs(a - b) > 1e-6) == on


# ---- learned move preferences for LaCAM (jgt.moves) ----------------------------------------


def _move_params(seed=0):
    model = MovePolicy(width=16, heads=2)
    f = padded(features(Context.of(build_tables(random_instance("maze", 4, 0, 200), 0)), [0, 1, 2, 3]), 8, 16)
    return model.init(jax.random.PRNGKey(seed), *f.inputs())


def test_expert_labels_are_the_next_moves():
    inst = random_instance("maze", 8, 2, 300)
    r = lacam(inst, time_limit=5, anytime=False)
    assert r.solved
    t = build_tables(inst, 0)
    horizon = max(len(p) for p in r.paths)
    configs = [[p[min(s, len(p) - 1)] for p in r.paths] for s in range(horizon)]
    ctx = Context.of(t)
    samples = expert_samples(t, configs)
    assert len(samples) == horizon - 1
    for step, (c, prev, e, mask) in enumerate(samples):
        nxt = configs[step + 1]
        assert list(prev) == configs[max(step - 1, 0)]
        assert [int(ctx.cands[c[a], e[a]]) for a in range(len(c))] == nxt
        for a in range(len(c)):  # masked out exactly the agents resting at their goals from here on
            assert mask[a] == any(configs[s][a] != t.goals[a] for s in range(step, horizon))
    with pytest.raises(ValueError, match="not a candidate"):
        expert_samples(t, [configs[0], [t.goals[0]] * len(configs[0])])


def test_roadmap_propagation_is_the_neighbourhood_mean_in_numpy_and_jax():
    """On the path 0 - 1 - 2 (each vertex's candidates: its neighbours, then itself), one hop
    averages a vertex with its neighbours, the next averages those averages."""
    cands = np.array([[1, 0, -1], [0, 2, 1], [1, 2, -1]])
    vert = np.array([[6.0], [0.0], [3.0]])
    hop1 = np.array([3.0, 3.0, 1.5])  # (0 + 6) / 2, (6 + 3 + 0) / 3, (0 + 3) / 2
    hop2 = np.array([3.0, 2.5, 2.25])
    want = np.stack([vert[:, 0], hop1, hop2], axis=1)[:, : HOPS + 1]
    np.testing.assert_allclose(propagate(vert, cands), want)
    got = propagate(jnp.asarray(vert, jnp.float32), jnp.asarray(cands))
    np.testing.assert_allclose(np.asarray(got), want, rtol=1e-6)
    assert F_VERT == 3


@pytest.mark.slow
def test_losses_exact_values():
    scores = jnp.array([[[0.0, 0.05, 1.0, 9.0]]])  # one config, one agent, four candidates
    valid = jnp.array([[[True, True, True, False]]])
    expert = jnp.array([[0]])
    mask = jnp.array([[True]])
    loss, acc = pair_loss(scores, valid, expert, mask, gamma=0.1)
    # pairs (0, 1): max(0, 0.1 + 0 - 0.05) = 0.05; (0, 2): 0; the invalid one does not count
    assert float(loss) == pytest.approx(0.025) and float(acc) == 1.0
    loss, acc = pair_loss(scores, valid, jnp.array([[2]]), mask, gamma=0.1)
    assert float(loss) == pytest.approx((1.1 + 1.05) / 2) and float(acc) == 0.0
    nll, acc = choice_loss(scores, valid, expert, mask)
    z = np.exp([0.0, -0.05, -1.0])
    assert float(nll) == pytest.approx(-np.log(z[0] / z.sum()), rel=1e-5) and float(acc) == 1.0
    none, _ = pair_loss(scores, valid, expert, jnp.array([[False]]))
    assert float(none) == 0.0


@pytest.mark.slow
def test_search_features_equal_training_features_and_compile_once():
    """``LearnedPreference.scores`` on a configuration is the model on the features a dataset
    holds for it (the compiled features equal the NumPy ones training uses), padded as training
    pads; after ``warm`` no call compiles again."""
    params = _move_params()
    pref = LearnedPreference(params, width=16, heads=2)
    inst = random_instance("box", 6, 3)
    t = build_tables(inst, 0)
    pref.warm(6, Context.of(t).cands.shape[1], len(t.adj))
    compiled = pref._apply._cache_size()
    pref.begin(inst, t)
    rng = np.random.default_rng(0)
    ctx = Context.of(t)
    for _ in range(3):
        config = [int(v) for v in rng.choice(len(t.adj), 6, replace=False)]
        # the configuration before: each agent on one of its candidates (some waited, some moved)
        previous = [int(ctx.cands[v, rng.integers(0, len(t.adj[v]) + 1)]) for v in config]
        got = pref.scores(config, previous)
        f = features(ctx, config, previous)
        assert f.cand[..., 8].any() and f.agent[:, 5].any()  # back where it came from; moved
        assert f.cand[..., 9].any() and f.cand[..., 9 + F_VERT].any()  # crowds, here and a hop on
        g = padded(f, pad_to(6), pad_to(f.valid.shape[1]))
        want = np.asarray(pref.model.apply(params, *g.inputs()))[:6, : f.valid.shape[1]]
        assert got.shape == f.valid.shape and np.allclose(got, want, atol=1e-4)
        jf = features_jax(*pref.arrays, pref.cfg, pref.prev)  # the search's features against training's
        for x, y in zip(jf, g.inputs(), strict=True):
            assert x.shape == y.shape and np.allclose(np.asarray(x), y, atol=1e-5)
        assert np.all(got[~f.valid] >= 1e8) and np.all(got[f.valid] < 1e8)
    assert pref._apply._cache_size() == compiled == 1 and pref.calls == 3


@pytest.mark.slow
def test_the_shipped_move_preference_inside_lacam():
    """The shipped model loads by name and, compiled before the search, orders the moves: a
    solution that validates, the same configurations on both cores, one call per node in a row,
    and a different order from PIBT's own (another solution or another search)."""
    from experiments.moves import load_preference

    inst = random_instance("maze", 12, 5, 300)
    runs = []
    for core in ["python"] + (["compiled"] if compiled_available("_lacam") else []):
        pref, config = load_preference("lacam-moves")
        assert config["kind"] == "move-preference"
        t = build_tables(inst, 0)
        pref.warm(12, 1 + max(len(a) for a in t.adj), len(t.adj))
        compiled = pref._apply._cache_size()
        r = lacam(inst, time_limit=120, anytime=False, core=core, prefer=pref)
        assert r.solved and validate(inst, r.paths).ok
        assert 0 < r.anytime["preference_calls"] == pref.calls
        assert pref._apply._cache_size() == compiled  # nothing compiled on the clock
        runs.append((r.flowtime, r.anytime["nodes"], r.paths))
    assert all(x == runs[0] for x in runs)
    plain = lacam(inst, time_limit=30, anytime=False)
    assert (plain.flowtime, plain.anytime["nodes"], plain.paths) != runs[0]


def test_the_dagger_move_preference_loads_by_name():
    """The DAgger round's model (``lacam-moves-dagger``) loads by name as a move preference of
    the shipped model's shape, with parameters of its own."""
    import jax

    from experiments.moves import load_preference

    first, c1 = load_preference("lacam-moves")
    dagger, c2 = load_preference("lacam-moves-dagger")
    assert c2["kind"] == "move-preference" and (c2["width"], c2["heads"]) == (c1["width"], c1["heads"])
    assert c2["samples"]["train"] > c1["samples"]["train"]  # the on-policy states added
    a, b = jax.tree_util.tree_leaves(first.params), jax.tree_util.tree_leaves(dagger.params)
    assert [x.shape for x in a] == [x.shape for x in b] and any(bool((x != y).any()) for x, y in zip(a, b))


@pytest.mark.slow
def test_the_study_pipeline_runs_and_resumes(tmp_path, capsys):
    """``experiments.moves``: solutions kept per instance and resumed, a model trained on them
    with its held-out agreement recorded, and the three orders run side by side."""
    from experiments import moves
    from jgt.checkpoints import checkpoint_config

    data, ckpt, out = tmp_path / "data", tmp_path / "ckpt", tmp_path / "eval.json"
    common = ["--env", "maze", "--agents", "6", "--time-limit", "0.5", "--vertices", "300", "--out", str(data)]
    assert moves.main(["data", "--instances", "2", *common]) == 0
    first = (data / "0.npz").read_bytes()
    assert moves.main(["data", "--instances", "3", *common, "--resume"]) == 0
    assert (data / "0.npz").read_bytes() == first and (data / "2.npz").exists()
    z = np.load(data / "1.npz")
    assert z["configs"].shape[1] == 6 and int(z["flowtime"]) >= int(z["lower_bound"])
    assert moves.main(["train", "--data", str(data), "--out", str(ckpt), "--steps", "20", "--width", "16"]) == 0
    cfg = checkpoint_config(str(ckpt))
    assert cfg["kind"] == "move-preference" and cfg["instances"] == {"train": 2, "held_out": 1}
    assert 0.0 <= cfg["held_out_top1"]["learned"] <= 1.0 and 0.0 < cfg["held_out_top1"]["pibt_order"] <= 1.0
    args = ["eval", "--checkpoint", str(ckpt), "--env", "maze", "--agents", "6", "--instances", "1"]
    assert moves.main([*args, "--time-limit", "5", "--json", str(out)]) == 0
    runs = json.loads(out.read_text())["runs"]
    assert sorted(r["guide"] for r in runs) == ["congestion", "distance", "learned"]
    assert all(r["solved"] for r in runs) and runs[-1]["learned_calls"] > 0
    # a second instance in its own file (--first), joined with the first by the summary
    assert (
        moves.main([*args[:-2], "--instances", "2", "--first", "1", "--time-limit", "5", "--json", str(out) + "2"]) == 0
    )
    assert {r["k"] for r in json.loads((tmp_path / "eval.json2").read_text())["runs"]} == {1}
    summary = tmp_path / "summary.json"
    assert moves.main(["summary", str(out), str(out) + "2", "--checkpoint", str(ckpt), "--json", str(summary)]) == 0
    (cell,) = json.loads(summary.read_text())["cells"]
    assert cell["n"] == 2 and len(cell["runs"]) == 6 and cell["guides"]["learned"]["solved"] == 2
    assert 0 < cell["guides"]["learned"]["learned_share"] <= 1 and cell["guides"]["distance"]["learned_share"] == 0
    for pair in cell["pairs"].values():  # 1 cell, 3 pairs, 2 limits: 6 tests
        assert pair["limit"]["bonferroni_p"] == min(1.0, 6 * pair["limit"]["mcnemar_p"])
    # anytime: the incumbent at the limit, never above the first solution; a cell of its own
    assert moves.main([*args, "--time-limit", "5", "--json", str(out), "--resume", "--anytime"]) == 2
    assert "another cell" in capsys.readouterr().err  # the first-solution file is not resumed as anytime
    assert moves.main([*args, "--time-limit", "1", "--json", str(tmp_path / "any.json"), "--anytime"]) == 0
    runs = json.loads((tmp_path / "any.json").read_text())["runs"]
    assert all(r["solved"] and r["lower_bound"] <= r["final_flowtime"] <= r["flowtime"] for r in runs)
    files = [str(out), str(tmp_path / "any.json")]
    assert moves.main(["summary", *files, "--json", str(summary)]) == 0
    cells = json.loads(summary.read_text())["cells"]
    assert [c["anytime"] for c in cells] == [False, True] and "final" not in cells[0]["pairs"]["learned/distance"]
    final = cells[1]["pairs"]["learned/distance"]["final"]
    assert final["both_solved"] == 1 and final["bonferroni_p"] == min(1.0, 6 * final["wilcoxon_p"])
    dag = tmp_path / "dagger"
    on_policy = ["data", "--instances", "1", *common[:-1], str(dag), "--dagger", str(ckpt), "--states", "2"]
    on_policy[on_policy.index("0.5")] = "4"  # the learned run, then two relabelled states
    assert moves.main(on_policy) == 0
    labelled = sorted(p.name for p in dag.iterdir())
    assert labelled == ["0.d0.npz", "0.d1.npz"] or labelled == ["0.dskip"]
    if labelled != ["0.dskip"]:
        start = np.load(dag / "0.d1.npz")["configs"][0]
        assert not np.array_equal(start, np.load(dag / "0.d0.npz")["configs"][0])  # a later state
        both = ["train", "--data", str(data), str(dag), "--out", str(tmp_path / "c2"), "--steps", "5", "--width", "16"]
        assert moves.main(both) == 0
    assert moves.main(["train", "--data", str(tmp_path / "none"), "--out", str(ckpt)]) == 2
    assert "no solutions" in capsys.readouterr().err
