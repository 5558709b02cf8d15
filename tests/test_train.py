"""Training: it learns a synthetic ranking task, data parallel equals single device, checkpoints."""

import json
import os
import subprocess
import sys

import jax
import numpy as np
import pytest

from jgt.architectures import build_model, init_params
from jgt.model import ModelConfig
from jgt.synthetic import synthetic_shards
from jgt.train import TrainConfig, evaluate, load_model, make_eval_step, restore_checkpoint, train
from search.errors import InputError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SMALL = ModelConfig(d_model=32, mp_layers=2, encoder_layers=2)


@pytest.mark.slow
def test_learns_synthetic_ranking_above_85_percent(tmp_path):
    """Chance is 0.5; the task plateaus near 0.9 (0.82-0.88 at the evaluations of this run; the
    best validation loss at 0.88), so 0.85 leaves room for the rounding-level differences that
    change a training trajectory."""
    tr, va = synthetic_shards(400, 5, per_instance=6), synthetic_shards(40, 6)
    cfg = TrainConfig(learning_rate=2e-3, steps=300, eval_every=50, checkpoint_every=300)
    res = train(tr, va, str(tmp_path / "ck"), SMALL, cfg, progress=False)
    # the best checkpoint, restored for inference, ranks the validation pairs
    model, params, conf = load_model(str(tmp_path / "ck"))
    val = evaluate(make_eval_step(model, 0.1), params, va, cfg)
    assert val["accuracy"] > 0.85, res["history"]
    assert conf["best"]["accuracy"] == pytest.approx(val["accuracy"], abs=1e-6)
    assert conf["model"] == SMALL.to_json()


@pytest.mark.slow
def test_resume_continues_from_latest(tmp_path):
    tr, va = synthetic_shards(8, 1), synthetic_shards(4, 2)
    ck = str(tmp_path / "ck")
    train(tr, va, ck, SMALL, TrainConfig(steps=4, eval_every=2, checkpoint_every=2), progress=False)
    res = train(tr, va, ck, SMALL, TrainConfig(steps=6, eval_every=2, checkpoint_every=2), resume=True, progress=False)
    assert [h["step"] for h in res["history"]] == [2, 4, 6]  # the first run's history is kept


@pytest.mark.slow
def test_early_stopping_history_and_schedule(tmp_path):
    """With a learning rate of 0 the validation loss cannot improve after the first evaluation,
    so patience 2 stops training at the third; the history survives in the checkpoint, a resumed
    run does not train past the stop, and the cosine schedule's optimizer state restores."""
    tr, va = synthetic_shards(8, 1), synthetic_shards(4, 2)
    ck = str(tmp_path / "ck")
    cfg = TrainConfig(
        learning_rate=0.0, steps=50, eval_every=2, checkpoint_every=10, patience=2, lr_schedule="cosine", warmup_steps=3
    )
    res = train(tr, va, ck, SMALL, cfg, progress=False, log=lambda *a: None)
    assert res["stopped_early"] and [h["step"] for h in res["history"]] == [2, 4, 6]
    assert res["best"]["step"] == 2
    again = train(tr, va, ck, SMALL, cfg, resume=True, progress=False)
    assert again["stopped_early"] and [h["step"] for h in again["history"]] == [2, 4, 6]
    model, params, conf = load_model(ck)  # the schedule's optimizer state tree restores
    assert conf["train"]["lr_schedule"] == "cosine" and conf["best"]["step"] == 2


@pytest.mark.slow
def test_init_from_starts_at_the_checkpoints_parameters(tmp_path):
    """Fine-tuning starts from the source checkpoint's parameters (a learning rate of 0 keeps
    them), records where it started, and refuses a checkpoint of another model configuration."""
    tr, va = synthetic_shards(8, 1), synthetic_shards(4, 2)
    src = str(tmp_path / "src")
    train(tr, va, src, SMALL, TrainConfig(steps=4, eval_every=2, checkpoint_every=2), progress=False)
    _, p_src, _ = load_model(src)
    frozen = TrainConfig(learning_rate=0.0, weight_decay=0.0, steps=2, eval_every=2, checkpoint_every=2)
    train(tr, va, str(tmp_path / "ft"), SMALL, frozen, progress=False, init_from=src)
    _, p_ft, conf = load_model(str(tmp_path / "ft"))
    for x, y in zip(jax.tree_util.tree_leaves(p_src), jax.tree_util.tree_leaves(p_ft)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    assert conf["init_from"]["checkpoint"] == os.path.join("..", "src")  # relative to the new checkpoint
    assert conf["init_from"]["best"]["step"] in (2, 4)
    start = init_params(SMALL, jax.random.PRNGKey(0))  # where the same run starts without it
    assert any(
        not np.array_equal(np.asarray(x), np.asarray(y))
        for x, y in zip(jax.tree_util.tree_leaves(p_src), jax.tree_util.tree_leaves(start))
    )
    other = ModelConfig(d_model=16, mp_layers=2, encoder_layers=2)
    with pytest.raises(InputError, match="model configuration differs"):
        train(tr, va, str(tmp_path / "bad"), other, frozen, progress=False, init_from=src)


@pytest.mark.slow
def test_checkpoint_errors_are_clear(tmp_path):
    with pytest.raises(InputError, match="no such checkpoint"):
        load_model(str(tmp_path / "missing"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no checkpoint"):
        load_model(str(tmp_path / "empty"))
    tr, va = synthetic_shards(4, 1), synthetic_shards(2, 2)
    ck = tmp_path / "ck"
    train(tr, va, str(ck), SMALL, TrainConfig(steps=2, eval_every=2, checkpoint_every=2), progress=False)
    # mismatched: restoring with another model size fails with a message naming the checkpoint
    from jgt.architectures import init_params

    other = init_params(ModelConfig(d_model=16, mp_layers=2, encoder_layers=2), jax.random.PRNGKey(0))
    with pytest.raises(InputError, match="mismatched"):
        restore_checkpoint(str(ck), other)
    # corrupt: damage every array file of the latest checkpoint
    for root, _, files in os.walk(ck):
        for f in files:
            p = os.path.join(root, f)
            if "state" in root and os.path.getsize(p) > 0:
                with open(p, "r+b") as fh:
                    fh.write(b"\x00garbage\x00" * 4)
    with pytest.raises(InputError):
        load_model(str(ck))


DP_SCRIPT = r"""
import os, sys, json
sys.path.insert(0, {root!r})
import jax, numpy as np
from jgt.architectures import init_params
from jgt.model import ModelConfig, GraphTransformer
from jgt.synthetic import synthetic_shards
from jgt.dataset import batches
from jgt.train import TrainConfig, make_optimizer, make_train_step, data_parallel, device_mesh, replicate
cfg = ModelConfig(d_model=16, mp_layers=1, encoder_layers=1)
tc = TrainConfig()
model = GraphTransformer(cfg)
# SGD: the update is linear in the gradient, so reduction-order rounding stays at float level
# (Adam divides by sqrt(v), which turns rounding noise of near-zero gradients into lr-size steps)
import optax
opt = optax.sgd(0.1)
params = init_params(cfg, jax.random.PRNGKey(0))
state = opt.init(params)
b = next(batches(synthetic_shards(4, 3), np.random.default_rng(0), 4, 8))
mesh = device_mesh() if {parallel} else None
step = make_train_step(model, opt, 0.1)
p, s, m = step(replicate(params, mesh), replicate(state, mesh), data_parallel(b, mesh))
leaves = [np.asarray(x).ravel().tolist() for x in jax.tree_util.tree_leaves(p)]
out = {{"devices": len(jax.local_devices()), "sharded": mesh is not None, "loss": float(m["loss"])}}
print(json.dumps({{**out, "leaves": leaves}}))
"""


def run_dp(parallel: bool):
    flags = f"{os.environ.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count=2".strip()
    env = {**os.environ, "XLA_FLAGS": flags}
    out = subprocess.run(
        [sys.executable, "-c", DP_SCRIPT.format(root=ROOT, parallel=parallel)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_data_parallel_step_equals_single_device():
    a, b = run_dp(False), run_dp(True)
    assert b["devices"] == 2 and b["sharded"] and not a["sharded"]
    assert abs(a["loss"] - b["loss"]) < 1e-6
    for x, y in zip(a["leaves"], b["leaves"]):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)


@pytest.mark.slow
def test_train_cli_bad_input(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "experiments.train", "--data", str(tmp_path / "nope"), "--out", str(tmp_path / "ck")],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "manifest" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "experiments.train",
            "--data",
            "d",
            "--out",
            "o",
            "--init-from",
            "maze",
            "--d-model",
            "32",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "--d-model" in r.stderr and "checkpoint's" in r.stderr


def test_checkpoint_error_groups_are_translated():
    """Orbax may raise a group of errors (arrays restored concurrently) instead of the first one,
    depending on timing: a group of readable-file errors is a bad checkpoint too."""
    from jgt.checkpoints import _first_message, _unreadable

    group = ExceptionGroup("restore", [ValueError("Requested shape: (16,) is not compatible"), KeyError("k")])
    assert _unreadable(group) and _first_message(group) == "Requested shape: (16,) is not compatible"
    assert _unreadable(ExceptionGroup("outer", [group, OSError("truncated")]))
    assert not _unreadable(ExceptionGroup("bug", [ValueError("x"), ZeroDivisionError()]))
    assert not _unreadable(ZeroDivisionError())


@pytest.mark.slow
@pytest.mark.parametrize("arch", ["paper", "fast"])
def test_evaluation_in_sample_chunks_equals_one_pass(arch):
    """Evaluation scores an instance's samples a chunk at a time (memory), then ranks them
    together: the loss, accuracy and pair count are those of one pass over every sample."""
    cfg = SMALL if arch == "paper" else ModelConfig(arch="fast", d_model=16, mp_layers=1, encoder_layers=1, heads=2)
    model = build_model(cfg)
    params = init_params(cfg, jax.random.PRNGKey(3))
    va = synthetic_shards(5, 8, per_instance=40)
    tc = TrainConfig(instances_per_batch=2)
    whole = evaluate(make_eval_step(model, 0.1, chunk=10**6), params, va, tc, arch=arch)
    chunked = evaluate(make_eval_step(model, 0.1, chunk=8), params, va, tc, arch=arch)
    assert whole["pairs"] == chunked["pairs"] > 0
    assert chunked["loss"] == pytest.approx(whole["loss"], rel=1e-5)
    assert chunked["accuracy"] == pytest.approx(whole["accuracy"], abs=1e-6)


def test_resume_accepts_a_checkpoint_written_before_a_model_field_existed():
    """A run checkpointed before a ``ModelConfig`` field was added (its metadata lacks the key)
    resumes: the missing field has its default, as when the checkpoint loads; another value or an
    unknown field is a different model."""
    import dataclasses

    from jgt.train import same_model

    cfg = ModelConfig(arch="fast", node_features=True)
    old = {k: v for k, v in cfg.to_json().items() if k != "network_gate"}
    assert same_model(old, cfg) and same_model(cfg.to_json(), cfg)
    assert not same_model(old, dataclasses.replace(cfg, network_gate=True))
    assert not same_model({**cfg.to_json(), "a_field_from_the_future": 1}, cfg)
    assert not same_model(None, cfg)


def _tiny_dataset(directory, env: str, seeds) -> None:
    """A dataset folder of CBS trees on tiny instances (one shard per seed), with its manifest."""
    from jgt.dataset import samples_from_tree, write_manifest, write_shard
    from search.cbs import ConflictBasedSearch
    from search.instance import random_instance

    os.makedirs(directory)
    for k, seed in enumerate(seeds):
        inst = random_instance(env, 4, seed, num_vertices=120)
        r = ConflictBasedSearch(inst, record_tree=True, node_limit=200).solve()
        assert r.status == "solved"
        write_shard(str(directory), k, inst, samples_from_tree(r.tree), {"conflict_model": inst.conflict_model})
    write_manifest(str(directory), {"env": env, "instances": len(seeds)})


def test_train_pools_several_dataset_folders(tmp_path, capsys):
    """``--data A B`` trains on both folders (each split by instance on its own) and the
    checkpoint records both; folders of different environments are refused in one line."""
    from experiments.train import main

    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    _tiny_dataset(a, "maze", range(10))
    _tiny_dataset(b, "maze", range(10, 20))
    _tiny_dataset(c, "box", range(2))
    args = ["--arch", "linear", "--steps", "2", "--eval-every", "1", "--checkpoint-every", "2"]
    assert main(["--data", str(a), str(b), "--out", str(tmp_path / "ab"), *args]) == 0
    _, _, cfg = load_model(str(tmp_path / "ab"))
    assert [p["dir"] for p in cfg["data"]["pooled"]] == [os.path.relpath(d, tmp_path / "ab") for d in (a, b)]
    assert cfg["data"]["env"] == "maze"
    assert main(["--data", str(a), "--out", str(tmp_path / "a-only"), *args]) == 0
    assert "pooled" not in load_model(str(tmp_path / "a-only"))[2]["data"]
    assert main(["--data", str(a), str(c), "--out", str(tmp_path / "ac"), *args]) == 2
    assert "different environments" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "ac")
