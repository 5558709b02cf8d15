"""The paper's hinge contrastive ranking loss."""

from __future__ import annotations

import jax.numpy as jnp


def contrastive_loss(phi, positive, depth, sample_mask, gamma: float = 0.1, equal_depth: bool = False, group=None):
    """Mean of max(0, gamma + phi(+) - phi(-)) over valid pairs, and the ranking accuracy.

    phi, positive, depth, sample_mask: `[K, S]` (K instances, S samples each). A pair (p, n) is
    valid when both are real samples of the same instance, p is positive, n is negative and
    depth(p) >= depth(n) (the paper's rule), or depth(p) == depth(n) with ``equal_depth`` (only
    siblings: the ties that psi = (-depth, phi) leaves to phi). ``group`` `[K, S]` (FOCAL labels,
    ``jgt.dataset``): where p's group is >= 0, the pair is valid instead when n is of the same
    group, whatever the depths; a group of -1 keeps the depth rule. With no valid pair the loss is
    0 (not NaN) and the accuracy is 0.
    Returns ``(loss, accuracy, num_pairs)``.
    """
    pos = positive & sample_mask
    neg = (~positive) & sample_mask
    rule = (depth[:, :, None] == depth[:, None, :]) if equal_depth else (depth[:, :, None] >= depth[:, None, :])
    if group is not None:
        gp = group[:, :, None]
        rule = jnp.where(gp >= 0, gp == group[:, None, :], rule)
    valid = pos[:, :, None] & neg[:, None, :] & rule
    diff = phi[:, :, None] - phi[:, None, :]
    hinge = jnp.maximum(0.0, gamma + diff)
    n = jnp.sum(valid)
    denom = jnp.maximum(n, 1)
    loss = jnp.sum(jnp.where(valid, hinge, 0.0)) / denom
    acc = jnp.sum(valid & (diff < 0)) / denom
    return loss, acc, n
