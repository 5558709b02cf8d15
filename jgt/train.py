"""Training the Graph Transformer with the contrastive loss: optax, data parallel, orbax.

A training batch holds K whole instances (``jgt.dataset.batches``); phi is computed per instance
(its own roadmap and its samples) and the loss pairs samples within an instance only. The train
step is jit-compiled; with several local devices the batch is sharded along K and the parameters
replicated, so XLA splits the work and sums the gradients.
"""

from __future__ import annotations

import dataclasses
import os

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from jgt.architectures import build_model, init_params
from jgt.checkpoints import (  # noqa: F401  (re-exported: the checkpoint API predates jgt.checkpoints)
    ORBAX_ERRORS,
    latest_step,
    load_model,
    restore_checkpoint,
    save_checkpoint,
)
from jgt.config import ADDED_ON_FINE_TUNE, LR_SCHEDULES, TrainConfig, make_optimizer  # noqa: F401
from jgt.loss import contrastive_loss
from jgt.model import Graph, ModelConfig, Solutions
from search.errors import InputError


def _graph(b, k=None):
    pos, s, r = b["positions"], b["senders"], b["receivers"]
    take = jax.vmap(lambda p, i: p[i])
    feat = take(pos, r) - take(pos, s)
    return Graph(
        positions=pos,
        senders=s,
        receivers=r,
        edge_features=feat,
        vertex_mask=b["vertex_mask"],
        edge_mask=b["edge_mask"],
    )


def arch_of(model) -> str:
    return getattr(getattr(model, "config", None), "arch", "linear")


def loader_options(arch: str) -> dict:
    """What ``jgt.dataset.batches`` must add for an architecture. The fast and linear models
    cost little per padded entry, so their batches are padded coarsely (vertices to 1024, edges
    to 8192, samples to 32, agents to 12, steps to a multiple of 32): a handful of shapes, so
    training compiles a handful of times instead of once per new combination."""
    if arch == "paper":
        return {}
    return {"tables": arch == "fast", "features": arch in ("linear", "fast"), "min_buckets": (1024, 8192, 32, 12, 32)}


def batch_phi(model, params, b) -> jnp.ndarray:
    """`[K, S]` phi of every sample of a loader batch (numpy or jax arrays)."""
    g = _graph(b)
    am = jnp.broadcast_to(b["agent_mask"][:, None, :], b["paths"].shape[:3])
    radii = jnp.broadcast_to(jnp.asarray(b["radii"])[:, None, :], b["paths"].shape[:3])
    s = Solutions(paths=b["paths"], agent_mask=am, time_mask=b["time_mask"], radii=radii)
    if arch_of(model) == "linear":
        return model.apply(params, b["features"])
    if model.config.arch == "fast":
        return jax.vmap(lambda gg, ss, e, p, f: model.apply(params, gg, ss, e, p, f))(
            g, s, b["earliest"], b["endpoint"], b["features"]
        )
    return jax.vmap(lambda gg, ss: model.apply(params, gg, ss))(g, s)


def has_pairs(shard, equal_depth: bool = False) -> bool:
    """Whether the shard gives the contrastive loss at least one (positive, negative) pair."""
    pos = np.asarray(shard.positive, bool)
    if not equal_depth or shard.group is not None:
        return bool(pos.any() and (~pos).any())
    d = np.asarray(shard.depth)
    return bool(set(d[pos].tolist()) & set(d[~pos].tolist()))


def overlay_params(params, src, name: str):
    """``params`` with every leaf of ``src`` put in its place; ``src`` must be a sub-tree of the
    same shapes (leaves only in ``params``, such as a new linear skip, keep their value)."""
    from flax.core import unfreeze

    out = unfreeze(params)

    def put(dst, sub, path):
        for k, v in sub.items():
            if k not in dst:
                raise InputError("--init-from", f"{name}: parameter {'/'.join(path + [k])} is not in this model")
            if isinstance(v, dict):
                put(dst[k], v, path + [k])
            else:
                if np.shape(dst[k]) != np.shape(v):
                    raise InputError("--init-from", f"{name}: parameter {'/'.join(path + [k])} has another shape")
                dst[k] = v

    put(out, unfreeze(src), [])
    return out


def set_linear_skip(params, model_cfg: ModelConfig, linear_ckpt: str, out_dir: str):
    """(params with the fast model's linear skip set to a linear checkpoint's weights, what to
    record of it)."""
    from flax.core import unfreeze

    if not model_cfg.linear_skip:
        raise InputError("--init-skip-from", "the model has no linear skip (--linear-skip)")
    _, lin, lin_cfg = load_model(linear_ckpt)
    arch = lin_cfg["model"].get("arch")
    if arch != "linear":
        raise InputError("--init-skip-from", f"{linear_ckpt}: not a linear model (arch {arch!r})")
    out = unfreeze(params)
    out["params"]["interaction"]["skip"] = {k: jnp.asarray(v) for k, v in unfreeze(lin)["params"]["w"].items()}
    return out, {"checkpoint": checkpoint_ref(linear_ckpt, out_dir), "best": lin_cfg.get("best")}


def same_model(saved: dict | None, model_cfg: ModelConfig) -> bool:
    """Whether a checkpoint's recorded model configuration is ``model_cfg``: a field it does not
    record (one added to ``ModelConfig`` since it was written) has its default, as when it loads."""
    if saved is None:
        return False
    try:
        return ModelConfig.from_json(saved) == model_cfg
    except TypeError:  # a field this version does not know
        return False


def checkpoint_ref(ckpt: str, out_dir: str) -> str:
    """How a checkpoint records another: a shipped name as given, a directory relative to
    ``out_dir`` (no machine's paths)."""
    if os.path.isdir(ckpt):
        return os.path.relpath(os.path.abspath(ckpt), os.path.abspath(out_dir))
    return ckpt


def ranking_loss(phi, b, gamma, equal_depth=False):
    """(loss, accuracy, pairs) of a batch's phi: the one place training and evaluation rank."""
    return contrastive_loss(phi, b["positive"], b["depth"], b["sample_mask"], gamma, equal_depth, b.get("group"))


def loss_fn(params, model, b, gamma, equal_depth=False):
    loss, acc, n = ranking_loss(batch_phi(model, params, b), b, gamma, equal_depth)
    return loss, (acc, n)


def make_train_step(model, opt, gamma: float, equal_depth: bool = False):
    @jax.jit
    def step(params, opt_state, b):
        (loss, (acc, n)), grads = jax.value_and_grad(loss_fn, has_aux=True)(params, model, b, gamma, equal_depth)
        updates, opt_state = opt.update(grads, opt_state, params)
        return optax.apply_updates(params, updates), opt_state, {"loss": loss, "accuracy": acc, "pairs": n}

    return step


# the loader keys with a sample axis (axis 1), which evaluation cuts into chunks
SAMPLE_KEYS = ("paths", "time_mask", "positive", "sample_mask", "depth", "group", "earliest", "endpoint", "features")
EVAL_CHUNK = 32  # samples per instance scored at once in evaluation


def make_eval_step(model, gamma: float, equal_depth: bool = False, chunk: int = EVAL_CHUNK):
    """Validation loss and accuracy of a loader batch. An instance's samples are scored
    ``chunk`` at a time (phi of a node does not depend on the other samples), then ranked
    together: a validation instance can hold hundreds of nodes (a focal search tree), and one
    pass over all of them would need their activations at once (18 GB on the Maze focal data)."""
    phi_of = jax.jit(lambda params, b: batch_phi(model, params, b))

    @jax.jit
    def loss_of(phi, b):
        loss, acc, n = ranking_loss(phi, b, gamma, equal_depth)
        return {"loss": loss, "accuracy": acc, "pairs": n}

    def ev(params, b):
        s = b["positive"].shape[1]
        parts = [
            phi_of(params, {k: v[:, c : c + chunk] if k in SAMPLE_KEYS else v for k, v in b.items()})
            for c in range(0, s, chunk)
        ]
        return loss_of(jnp.concatenate(parts, axis=1), b)

    return ev


def data_parallel(batch: dict, mesh: Mesh | None):
    """Place a loader batch on the devices, sharded along its instance axis."""
    if mesh is None:
        return {k: jnp.asarray(v) for k, v in batch.items()}
    sh = NamedSharding(mesh, PartitionSpec("data"))
    return {k: jax.device_put(v, sh) for k, v in batch.items()}


def device_mesh() -> Mesh | None:
    devs = jax.local_devices()
    return Mesh(np.array(devs), ("data",)) if len(devs) > 1 else None


def replicate(tree, mesh: Mesh | None):
    if mesh is None:
        return tree
    return jax.device_put(tree, NamedSharding(mesh, PartitionSpec()))


def evaluate(ev, params, shards, cfg: TrainConfig, mesh=None, arch: str = "paper") -> dict:
    """Pair-weighted validation loss and ranking accuracy over whole instances."""
    from jgt.dataset import batches

    tot_l = tot_a = tot_n = 0.0
    rng = np.random.default_rng(0)
    for b in batches(shards, rng, cfg.instances_per_batch, 10**6, **loader_options(arch)):
        m = jax.device_get(ev(params, data_parallel(b, mesh)))
        n = float(m["pairs"])
        tot_l += float(m["loss"]) * n
        tot_a += float(m["accuracy"]) * n
        tot_n += n
    return {"loss": tot_l / max(tot_n, 1), "accuracy": tot_a / max(tot_n, 1), "pairs": tot_n}


def train(
    train_shards,
    val_shards,
    out_dir: str,
    model_cfg: ModelConfig,
    cfg: TrainConfig,
    data_config: dict | None = None,
    resume: bool = False,
    progress: bool = True,
    log=print,
    init_from: str | None = None,
    init_skip_from: str | None = None,
) -> dict:
    """Train, checkpointing every ``checkpoint_every`` steps and at the best validation loss.
    ``init_from``: a checkpoint (directory or shipped name) whose parameters are the starting
    point instead of a random initialisation (fine-tuning; its model configuration must be
    ``model_cfg``, or differ only in ``linear_skip`` or ``network_gate`` being added; the optimizer
    starts afresh).
    ``init_skip_from``: a linear checkpoint (``arch="linear"``) whose weights start the fast
    model's linear skip. Both ignored when resuming."""
    from tqdm import tqdm

    from jgt.dataset import batches

    if not train_shards:
        raise InputError("data", "no training instances")
    # an instance without a valid pair (solved at the root, or one agent) adds nothing to the
    # loss but costs a full forward pass: leave it out (on the Box data, 63% of the instances)
    train_shards = [s for s in train_shards if has_pairs(s, cfg.equal_depth_pairs)]
    val_shards = [s for s in val_shards or [] if has_pairs(s, cfg.equal_depth_pairs)]
    if not train_shards:
        raise InputError(
            "data",
            "no valid training pairs (no instance has a positive and a negative"
            + (" at the same depth)" if cfg.equal_depth_pairs else ")"),
        )
    model = build_model(model_cfg)
    opt = make_optimizer(cfg)
    mesh = device_mesh()
    if mesh is not None and cfg.instances_per_batch % len(jax.local_devices()):
        raise InputError("instances_per_batch", f"must be a multiple of the {len(jax.local_devices())} devices")
    params = init_params(model_cfg, jax.random.PRNGKey(cfg.seed))
    full_cfg = {"model": model_cfg.to_json(), "train": cfg.to_json(), "data": data_config or {}}
    if init_from is not None:
        _, src_params, src_cfg = load_model(init_from)
        src_model = ModelConfig.from_json(src_cfg["model"])
        # the changes allowed: a linear skip and a network gate added (each starts at zero)
        added = {k: getattr(model_cfg, k) for k in ADDED_ON_FINE_TUNE}
        if dataclasses.replace(src_model, **added) != model_cfg or any(
            getattr(src_model, k) and not v for k, v in added.items()
        ):
            raise InputError("--init-from", f"{init_from}: its model configuration differs from this run's")
        params = overlay_params(params, src_params, init_from)
        full_cfg["init_from"] = {"checkpoint": checkpoint_ref(init_from, out_dir), "best": src_cfg.get("best")}
    if init_skip_from is not None:
        params, full_cfg["init_skip_from"] = set_linear_skip(params, model_cfg, init_skip_from, out_dir)
    opt_state = opt.init(params)
    start = 0
    best = {"loss": float("inf")}
    history = []
    if resume and latest_step(out_dir) is not None:
        params, opt_state, start, old = restore_checkpoint(out_dir, params, opt_state)
        if not same_model(old.get("model"), model_cfg):
            raise InputError("--resume", "the checkpoint's model configuration differs")
        best = old.get("best", best)
        history = [r for r in old.get("history", []) if r["step"] <= start]
        if old.get("stopped_early"):
            return {"history": history, "best": best, "params": params, "stopped_early": True}
    params, opt_state = replicate(params, mesh), replicate(opt_state, mesh)
    step_fn = make_train_step(model, opt, cfg.gamma, cfg.equal_depth_pairs)
    ev = make_eval_step(model, cfg.gamma, cfg.equal_depth_pairs)
    rng = np.random.default_rng([cfg.seed, start])
    it = iter(())
    bar = tqdm(total=cfg.steps, initial=start, disable=not progress, desc="train", dynamic_ncols=True)
    step = start
    window: list[dict] = []  # (loss, accuracy, pairs) of the steps since the last evaluation
    stale = 0  # evaluations since the best one
    stopped = False
    while step < cfg.steps and not stopped:
        b = next(it, None)
        if b is None:
            it = batches(train_shards, rng, cfg.instances_per_batch, cfg.max_samples, **loader_options(model_cfg.arch))
            continue
        params, opt_state, m = step_fn(params, opt_state, data_parallel(b, mesh))
        step += 1
        bar.update(1)
        window.append(m)
        if step % cfg.eval_every == 0 or step == cfg.steps:
            val = evaluate(ev, params, val_shards, cfg, mesh, model_cfg.arch) if val_shards else None
            w = jax.device_get(window)
            n = sum(float(x["pairs"]) for x in w) or 1.0
            rec = {
                "step": step,
                "train_loss": sum(float(x["loss"]) * float(x["pairs"]) for x in w) / n,
                "train_accuracy": sum(float(x["accuracy"]) * float(x["pairs"]) for x in w) / n,
            }
            window = []
            if val:
                rec.update(val_loss=val["loss"], val_accuracy=val["accuracy"])
                bar.set_postfix(val_loss=f"{val['loss']:.4f}", val_acc=f"{val['accuracy']:.3f}")
                if val["loss"] < best["loss"]:
                    best = {"loss": val["loss"], "accuracy": val["accuracy"], "step": step}
                    stale = 0
                    save_checkpoint(out_dir, step, params, opt_state, {**full_cfg, "best": best}, best=True)
                else:
                    stale += 1
                    stopped = cfg.patience > 0 and stale >= cfg.patience
            history.append(rec)
        if step % cfg.checkpoint_every == 0 or step == cfg.steps or stopped:
            save_checkpoint(
                out_dir,
                step,
                params,
                opt_state,
                {**full_cfg, "best": best, "history": history, "stopped_early": stopped},
            )
    bar.close()
    if stopped:
        log(
            f"early stop at step {step}: no better validation loss in {cfg.patience} evaluations "
            f"(best {best['loss']:.4f} at step {best.get('step')})"
        )
    return {"history": history, "best": best, "params": params, "stopped_early": stopped}
