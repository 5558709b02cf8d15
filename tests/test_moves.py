"""Learned move preferences (``jgt.moves``): the expert labels, the losses' values, the features
the search computes equal to the training ones, compilation before the clock, and a learned
preference inside LaCAM giving valid solutions, the same on both cores."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jgt.moves import (
    Context,
    LearnedPreference,
    MovePolicy,
    choice_loss,
    expert_samples,
    features,
    pad_to,
    padded,
    pair_loss,
)
from search.instance import random_instance
from search.kernels import compiled_available
from search.lacam.planner import lacam
from search.lacam.tables import build_tables
from search.validate import validate


def _params(seed=0):
    model = MovePolicy(width=16, heads=2)
    f = padded(features(Context.of(build_tables(random_instance("maze", 4, 0, 200), 0)), [0, 1, 2, 3]), 8, 16)
    return model.init(jax.random.PRNGKey(seed), f.cand, f.valid, f.agent, f.near)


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
    for step, (c, e, mask) in enumerate(samples):
        nxt = configs[step + 1]
        assert [int(ctx.cands[c[a], e[a]]) for a in range(len(c))] == nxt
        for a in range(len(c)):  # masked out exactly the agents resting at their goals from here on
            assert mask[a] == any(configs[s][a] != t.goals[a] for s in range(step, horizon))
    with pytest.raises(ValueError, match="not a candidate"):
        expert_samples(t, [configs[0], [t.goals[0]] * len(configs[0])])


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


def test_search_features_equal_training_features_and_compile_once():
    """``LearnedPreference.scores`` on a configuration is the model on the features a dataset
    holds for it, padded as training pads; after ``warm`` no call compiles again."""
    params = _params()
    pref = LearnedPreference(params, width=16, heads=2)
    inst = random_instance("box", 6, 3)
    t = build_tables(inst, 0)
    pref.warm(6, Context.of(t).cands.shape[1])
    compiled = pref._apply._cache_size()
    pref.begin(inst, t)
    rng = np.random.default_rng(0)
    for _ in range(3):
        config = [int(v) for v in rng.choice(len(t.adj), 6, replace=False)]
        got = pref.scores(config)
        f = features(Context.of(t), config)
        m, d = pad_to(6), pad_to(f.valid.shape[1])
        g = padded(f, m, d)
        want = np.asarray(pref.model.apply(params, g.cand, g.valid, g.agent, g.near))[:6, : f.valid.shape[1]]
        assert got.shape == f.valid.shape and np.allclose(got, want)
        assert np.all(got[~f.valid] >= 1e8) and np.all(got[f.valid] < 1e8)
    assert pref._apply._cache_size() == compiled == 1 and pref.calls == 3


def test_a_learned_preference_inside_lacam():
    """Untrained weights: a different order of moves, still complete and valid, the same
    configurations on both cores, one call per node in a row."""
    inst = random_instance("maze", 5, 5, 200)
    runs = []
    for core in ["python"] + (["compiled"] if compiled_available("_lacam") else []):
        pref = LearnedPreference(_params(1), width=16, heads=2)
        r = lacam(inst, time_limit=120, anytime=False, core=core, prefer=pref)
        assert r.solved and validate(inst, r.paths).ok
        assert 0 < r.anytime["preference_calls"] == pref.calls
        runs.append((r.flowtime, r.anytime["nodes"], r.paths))
    assert all(x == runs[0] for x in runs)
    plain = lacam(inst, time_limit=30, anytime=False)
    assert (plain.flowtime, plain.paths) != runs[0][::2]
