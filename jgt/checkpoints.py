"""Checkpoint I/O (orbax): save, find, restore and load models for inference. Loading a model
imports neither the training loop nor the data pipeline."""

from __future__ import annotations

import os

import jax

from jgt.architectures import build_model, init_params
from jgt.config import ModelConfig, TrainConfig, make_optimizer
from search.errors import InputError

# what orbax and tensorstore raise for missing, truncated or mismatched files; for a shard whose
# bytes are damaged, orbax raises a bare ``Exception`` (that type exactly; a subclass such as
# ZeroDivisionError is a bug, and stays a traceback)
ORBAX_ERRORS = (ValueError, KeyError, TypeError, OSError, RuntimeError, AttributeError, IndexError)


def _unreadable(exc: BaseException) -> bool:
    """Is ``exc`` one of those, or a group of them? (Restoring many arrays concurrently, orbax
    may raise an ExceptionGroup instead of the first error, depending on timing.)"""
    if isinstance(exc, BaseExceptionGroup):
        return all(_unreadable(e) for e in exc.exceptions)
    return type(exc) is Exception or isinstance(exc, ORBAX_ERRORS)


def _first_message(exc: BaseException) -> str:
    while isinstance(exc, BaseExceptionGroup) and exc.exceptions:
        exc = exc.exceptions[0]
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _manager(directory: str, create: bool, keep: int = 3):
    import orbax.checkpoint as ocp

    directory = os.path.abspath(directory)
    opts = ocp.CheckpointManagerOptions(max_to_keep=keep, create=create, enable_async_checkpointing=False)
    return ocp.CheckpointManager(directory, options=opts, item_names=("state", "config"))


def save_checkpoint(directory: str, step: int, params, opt_state, config: dict, best: bool = False):
    """Save {params, opt_state, step} and the JSON configuration under ``directory`` (``best/``
    holds the best validation score)."""
    import orbax.checkpoint as ocp

    target = os.path.join(directory, "best") if best else directory
    with _manager(target, True, keep=1 if best else 3) as mngr:
        state = {"params": params, "opt_state": opt_state, "step": step}
        mngr.save(
            step,
            args=ocp.args.Composite(state=ocp.args.StandardSave(state), config=ocp.args.JsonSave(config)),
            force=True,
        )
        mngr.wait_until_finished()


def latest_step(directory: str) -> int | None:
    if not os.path.isdir(directory):
        return None
    with _manager(directory, False) as mngr:
        return mngr.latest_step()


def checkpoint_config(directory: str) -> dict:
    """The JSON configuration saved with the latest checkpoint in ``directory``."""
    import orbax.checkpoint as ocp

    if not os.path.isdir(directory):
        raise InputError("checkpoint", f"{directory}: no such checkpoint directory")
    try:
        with _manager(directory, False) as mngr:
            step = mngr.latest_step()
            if step is None:
                raise InputError("checkpoint", f"{directory}: no checkpoint in it")
            config = mngr.restore(step, args=ocp.args.Composite(config=ocp.args.JsonRestore()))["config"]
    except InputError:
        raise
    except Exception as exc:
        if not _unreadable(exc):
            raise
        raise InputError("checkpoint", f"{directory}: unreadable configuration ({_first_message(exc)[:200]})") from None
    if not isinstance(config, dict):
        raise InputError("checkpoint", f"{directory}: the configuration is not an object")
    return config


def restore_checkpoint(directory: str, params_like, opt_state_like=None, step: int | None = None):
    """Returns (params, opt_state or None, step, config). Clear errors for missing or corrupt
    checkpoints."""
    import orbax.checkpoint as ocp

    if not os.path.isdir(directory):
        raise InputError("checkpoint", f"{directory}: no such checkpoint directory")
    # the whole block: the manager may re-raise a background thread's error when it closes
    try:
        with _manager(directory, False) as mngr:
            step = mngr.latest_step() if step is None else step
            if step is None:
                raise InputError("checkpoint", f"{directory}: no checkpoint in it")
            config = mngr.restore(step, args=ocp.args.Composite(config=ocp.args.JsonRestore()))["config"]
            if opt_state_like is None:
                opt_state_like = make_optimizer(TrainConfig()).init(params_like)
            abstract = {"params": params_like, "opt_state": opt_state_like, "step": 0}
            abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, abstract)
            state = mngr.restore(step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract)))["state"]
    except InputError:
        raise
    except Exception as exc:
        if not _unreadable(exc):
            raise
        msg = _first_message(exc)
        raise InputError("checkpoint", f"{directory}: unreadable or mismatched checkpoint ({msg[:200]})") from None
    return state["params"], state.get("opt_state"), int(state["step"]), config


def load_model(directory: str):
    """(model, params, config) for inference from ``directory`` (its ``best/`` if present) or
    from a shipped model's name (``jgt.pretrained``)."""
    from jgt.pretrained import resolve

    if not isinstance(directory, (str, os.PathLike)):
        kind = type(directory).__name__
        raise InputError("checkpoint", f"a shipped model's name or a folder, not {kind} {directory!r}")
    directory = resolve(os.fspath(directory))
    best = os.path.join(directory, "best")
    src = best if os.path.isdir(best) else directory
    if not os.path.isdir(src):
        raise InputError("checkpoint", f"{directory}: no such checkpoint directory")
    import orbax.checkpoint as ocp

    with _manager(src, False) as mngr:
        step = mngr.latest_step()
        if step is None:
            raise InputError("checkpoint", f"{directory}: no checkpoint in it")
        try:
            config = mngr.restore(step, args=ocp.args.Composite(config=ocp.args.JsonRestore()))["config"]
        except Exception as exc:
            if not _unreadable(exc):
                raise
            raise InputError(
                "checkpoint", f"{directory}: unreadable configuration ({_first_message(exc)[:200]})"
            ) from None
    if not isinstance(config, dict) or not isinstance(config.get("model"), dict):
        raise InputError("checkpoint", f"{directory}: configuration has no 'model' entry")
    try:
        mcfg = ModelConfig.from_json(config["model"])
    except TypeError as exc:
        raise InputError("checkpoint", f"{directory}: model configuration does not match this code ({exc})") from None
    # the parameters' shapes only (jax.eval_shape): initialising for real runs the model op by op,
    # which cost 10-15 s per load of a fast model on this CPU
    if not isinstance(config.get("train"), (dict, type(None))):
        raise InputError("checkpoint", f"{directory}: configuration's 'train' is not a mapping")
    like = jax.eval_shape(lambda: init_params(mcfg, jax.random.PRNGKey(0)))
    opt_like = jax.eval_shape(make_optimizer(TrainConfig.from_json(config.get("train"))).init, like)
    params, _, _, _ = restore_checkpoint(src, like, opt_like, step)
    return build_model(mcfg), params, config
