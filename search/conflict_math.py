"""The conflict tests as formulas over an array module (NumPy or ``jax.numpy``): the geometry
of two agents' motions in one step, shared by the NumPy paths of ``search.conflicts`` and the
jitted kernels of ``search.conflicts_jax`` (which both import it; neither imports the other's
internals). Shape buckets for padding live here too.
"""

from __future__ import annotations

import collections
from typing import Literal

import numpy as np

EPS = 1e-6
NO_CONFLICT = np.int32(2**30)
ConflictModel = Literal["swept", "kinematic", "graph"]
ConflictKind = Literal["vertex", "motion"]  # an endpoint (both at vertices) or a motion conflict
MODELS: tuple[ConflictModel, ...] = ("swept", "kinematic", "graph")
# Below this many pair-steps the NumPy path is faster than a jitted call (see module docstring).
NUMPY_MAX_PAIR_STEPS = 768

# Incremented at trace time: one entry per compilation of each jitted function and shape.
TRACE_COUNTS: collections.Counter = collections.Counter()


def bucket(n: int, minimum: int) -> int:
    """Smallest power of two >= max(n, minimum): padded shapes come from few buckets."""
    b = minimum
    while b < n:
        b *= 2
    return b


def round_up(n: int, k: int) -> int:
    """Smallest positive multiple of ``k`` that is >= ``n`` (a tighter bucket than ``bucket``)."""
    return max(k, -(-n // k) * k)


def quarter_bucket(n: int, minimum: int) -> int:
    """``minimum`` if ``n`` fits in it, else ``n`` rounded up to a quarter of an octave: the
    smallest multiple of b / 8 that is >= n, for b the power-of-two bucket of ``n``. Four shapes
    per doubling, at most 25% padding (a power of two wastes up to 100%)."""
    b = bucket(n, minimum)
    return b if b == minimum else round_up(n, b // 8)


# ---------------------------------------------------------------------------------------
# Geometry primitives, written once for both array modules (``xp`` is numpy or jax.numpy).
# ---------------------------------------------------------------------------------------
def _dot(xp, u, v):
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]


def _cross(xp, u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def point_segment_dist2(xp, p, a, b):
    """Squared distance from points ``p`` to segments ``[a, b]`` (``[..., 2]`` each)."""
    ab = b - a
    ap = p - a
    den = _dot(xp, ab, ab)
    safe = xp.where(den > 0, den, 1.0)
    s = xp.where(den > 0, xp.clip(_dot(xp, ap, ab) / safe, 0.0, 1.0), 0.0)
    d = ap - s[..., None] * ab
    return _dot(xp, d, d)


def segment_dist2(xp, a0, a1, b0, b1):
    """Squared distance between segments ``[a0, a1]`` and ``[b0, b1]``: zero when they cross
    properly, else the least of the four endpoint-to-segment distances. Inputs are shifted so
    that ``a0`` is the origin, which keeps float32 error small for nearby segments."""
    a1, b0, b1 = a1 - a0, b0 - a0, b1 - a0
    a0 = xp.zeros_like(a1)
    d1, d2 = _cross(xp, b1 - b0, a0 - b0), _cross(xp, b1 - b0, a1 - b0)
    d3, d4 = _cross(xp, a1, b0), _cross(xp, a1, b1)
    crossing = (((d1 > 0) & (d2 < 0)) | ((d1 < 0) & (d2 > 0))) & (((d3 > 0) & (d4 < 0)) | ((d3 < 0) & (d4 > 0)))
    m = xp.minimum(
        xp.minimum(point_segment_dist2(xp, a0, b0, b1), point_segment_dist2(xp, a1, b0, b1)),
        xp.minimum(point_segment_dist2(xp, b0, a0, a1), point_segment_dist2(xp, b1, a0, a1)),
    )
    return xp.where(crossing, 0.0, m)


def kinematic_dist2(xp, a0, a1, b0, b1):
    """Squared minimum over s in [0, 1] of |(a0 + s (a1 - a0)) - (b0 + s (b1 - b0))|: the
    distance from the origin to the segment traced by the relative position."""
    d0, d1 = a0 - b0, a1 - b1
    return point_segment_dist2(xp, xp.zeros_like(d0), d0, d1)


def motion_conflicts(xp, model: str, a0, a1, b0, b1, ua, va, ub, vb, rsum):
    """Conflicts of motions ``ua -> va`` (positions ``a0 -> a1``, `[..., 2]`) and ``ub -> vb``
    (``b0 -> b1``) during one step, broadcasting over leading axes. ``rsum``: `[...]`.
    Returns ``conflict`` and ``endpoint`` (the disks at ``va`` and ``vb`` overlap), both bool."""
    if model == "graph":
        endpoint = va == vb
        swap = (ua == vb) & (ub == va) & (ua != va)
        return endpoint | swap, endpoint
    thr = rsum + EPS
    thr2 = thr * thr
    rel = a1 - b1
    endpoint = _dot(xp, rel, rel) < thr2
    if model == "swept":
        motion = segment_dist2(xp, a0, a1, b0, b1) < thr2
    elif model == "kinematic":
        motion = kinematic_dist2(xp, a0, a1, b0, b1) < thr2
    else:
        raise ValueError(f"unknown conflict model {model!r}; choose from {list(MODELS)}")
    return motion | endpoint, endpoint


def step_conflicts(xp, model: str, pa, pb, va, vb, rsum):
    """Per-step conflicts of pairs. ``pa``, ``pb``: `[..., S, 2]` positions over time; ``va``,
    ``vb``: `[..., S]` vertex ids; ``rsum``: `[...]` radius sums. Returns ``conflict`` and
    ``endpoint``, both `[..., S - 1]` bool, entry ``t - 1`` for step t."""
    return motion_conflicts(
        xp,
        model,
        pa[..., :-1, :],
        pa[..., 1:, :],
        pb[..., :-1, :],
        pb[..., 1:, :],
        va[..., :-1],
        va[..., 1:],
        vb[..., :-1],
        vb[..., 1:],
        rsum[..., None],
    )


# ---------------------------------------------------------------------------------------
# Host-side API.
# ---------------------------------------------------------------------------------------
