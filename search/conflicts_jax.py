"""The JAX side of ``search.conflicts``: jitted, vmapped kernels over padded arrays.

Imported on first use by ``ConflictDetector.jax``, so a search that only uses the NumPy paths
(CBS's default) never imports JAX.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from search.conflict_math import NO_CONFLICT, TRACE_COUNTS, step_conflicts


# ---------------------------------------------------------------------------------------
# Jitted kernels over padded arrays.
# ---------------------------------------------------------------------------------------
def _pair_fn(model):
    def f(pa, pb, va, vb, rsum):
        return step_conflicts(jnp, model, pa, pb, va, vb, rsum)

    return f


def _all_pairs(positions, paths, radii, agent_mask, n_steps, pair_i, pair_j, model):
    """``positions`` `[N, 2]`; ``paths`` `[M, S]` int32 (goal-padded); ``radii``, ``agent_mask``
    `[M]`; ``n_steps`` scalar: steps 1..n_steps are real; ``pair_i``, ``pair_j`` `[P]` the
    upper-triangle pairs in lexicographic order. Returns ``conflict``, ``endpoint`` `[P, S - 1]`."""
    pos = positions[paths]  # [M, S, 2]
    conflict, endpoint = jax.vmap(_pair_fn(model))(
        pos[pair_i], pos[pair_j], paths[pair_i], paths[pair_j], radii[pair_i] + radii[pair_j]
    )
    steps = jnp.arange(1, paths.shape[1])
    valid = (agent_mask[pair_i] & agent_mask[pair_j])[:, None] & (steps <= n_steps)[None, :]
    return conflict & valid, endpoint & valid


@functools.partial(jax.jit, static_argnames=("model",))
def _all_pairs_kernel(positions, paths, radii, agent_mask, n_steps, pair_i, pair_j, model):
    TRACE_COUNTS["all_pairs", model, paths.shape] += 1
    return _all_pairs(positions, paths, radii, agent_mask, n_steps, pair_i, pair_j, model)


def _earliest(conflict, endpoint):
    """`[..., T]` -> earliest conflicting step (1-based; NO_CONFLICT if none) and its endpoint flag."""
    idx = jnp.argmax(conflict, axis=-1)
    any_ = jnp.any(conflict, axis=-1)
    ep = jnp.take_along_axis(endpoint, idx[..., None], axis=-1)[..., 0]
    return jnp.where(any_, idx + 1, NO_CONFLICT).astype(jnp.int32), ep & any_


@functools.partial(jax.jit, static_argnames=("model",))
def _first_kernel(positions, paths, radii, agent_mask, n_steps, pair_i, pair_j, model):
    TRACE_COUNTS["first", model, paths.shape] += 1
    conflict, endpoint = _all_pairs(positions, paths, radii, agent_mask, n_steps, pair_i, pair_j, model)
    npairs, t = conflict.shape
    # Earliest step first, then the lexicographically smallest pair (i, j).
    key = jnp.where(conflict.T, jnp.arange(t)[:, None] * npairs + jnp.arange(npairs)[None, :], NO_CONFLICT)
    k = jnp.argmin(key.reshape(-1))
    found = key.reshape(-1)[k] < NO_CONFLICT
    step, pair = k // npairs, k % npairs
    return found, step + 1, pair, endpoint[pair, step], jnp.sum(jnp.any(conflict, axis=1))


@functools.partial(jax.jit, static_argnames=("model",))
def _table_kernel(positions, paths, radii, agent_mask, n_steps, pair_i, pair_j, model):
    TRACE_COUNTS["table", model, paths.shape] += 1
    conflict, endpoint = _all_pairs(positions, paths, radii, agent_mask, n_steps, pair_i, pair_j, model)
    return _earliest(conflict, endpoint)


@functools.partial(jax.jit, static_argnames=("model",))
def _row_kernel(positions, paths, radii, agent_mask, n_steps, k, model):
    """Agent ``k`` against every agent: `[M]` earliest step and endpoint flag. O(M * S) work."""
    TRACE_COUNTS["row", model, paths.shape] += 1
    pos = positions[paths]
    m = paths.shape[0]
    pk = jnp.broadcast_to(pos[k], pos.shape)
    vk = jnp.broadcast_to(paths[k], paths.shape)
    conflict, endpoint = jax.vmap(_pair_fn(model))(pk, pos, vk, paths, radii[k] + radii)
    steps = jnp.arange(1, paths.shape[1])
    valid = (agent_mask & agent_mask[k] & (jnp.arange(m) != k))[:, None] & (steps <= n_steps)[None, :]
    return _earliest(conflict & valid, endpoint & valid)


class DeviceKernels:
    """One detector's roadmap, radii and agent mask on the device, and the kernels bound to them.
    Every method returns host (NumPy) arrays."""

    def __init__(self, positions: np.ndarray, radii: np.ndarray, agent_bucket: int, model: str):
        self.model = model
        self.positions = jnp.asarray(positions, dtype=jnp.float32)
        r = np.zeros(agent_bucket)
        r[: len(radii)] = radii
        self.radii = jnp.asarray(r, dtype=jnp.float32)
        mask = np.zeros(agent_bucket, dtype=bool)
        mask[: len(radii)] = True
        self.mask = jnp.asarray(mask)
        iu, ju = np.triu_indices(agent_bucket, 1)
        self.pair_i, self.pair_j = jnp.asarray(iu, jnp.int32), jnp.asarray(ju, jnp.int32)

    def _args(self, v, n_steps):
        return self.positions, v, self.radii, self.mask, n_steps, self.pair_i, self.pair_j

    def first(self, v, n_steps):
        return jax.device_get(_first_kernel(*self._args(v, n_steps), model=self.model))

    def table(self, v, n_steps):
        return jax.device_get(_table_kernel(*self._args(v, n_steps), model=self.model))

    def all_pairs(self, v, n_steps):
        return jax.device_get(_all_pairs_kernel(*self._args(v, n_steps), model=self.model))

    def row(self, v, n_steps, k):
        return jax.device_get(_row_kernel(self.positions, v, self.radii, self.mask, n_steps, k, model=self.model))
