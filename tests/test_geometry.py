"""Segment distances against independent references (shapely, brute-force sampling)."""

import math

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from search import conflicts as C

coord = st.floats(-2, 2, allow_nan=False, allow_infinity=False, width=32)
pt = st.tuples(coord, coord)


def seg_shape(a, b):
    return shapely.Point(a) if a == b else shapely.LineString([a, b])


def sampled_segment_distance(a0, a1, b0, b1, n=101):
    s = np.linspace(0, 1, n)
    pa = np.asarray(a0) + s[:, None] * (np.asarray(a1) - np.asarray(a0))
    pb = np.asarray(b0) + s[:, None] * (np.asarray(b1) - np.asarray(b0))
    return np.sqrt(((pa[:, None] - pb[None]) ** 2).sum(-1)).min()


def sampled_kinematic_distance(a0, a1, b0, b1, n=2001):
    s = np.linspace(0, 1, n)[:, None]
    d = (np.asarray(a0) + s * (np.subtract(a1, a0))) - (np.asarray(b0) + s * (np.subtract(b1, b0)))
    return np.sqrt((d**2).sum(-1)).min()


def seg_np(a0, a1, b0, b1):
    f = lambda p: np.asarray(p, dtype=np.float64)
    return math.sqrt(float(C.segment_dist2(np, f(a0), f(a1), f(b0), f(b1))))


def kin_np(a0, a1, b0, b1):
    f = lambda p: np.asarray(p, dtype=np.float64)
    return math.sqrt(float(C.kinematic_dist2(np, f(a0), f(a1), f(b0), f(b1))))


@settings(max_examples=300, deadline=None)
@given(pt, pt, pt, pt)
def test_segment_distance_matches_shapely_and_sampling(a0, a1, b0, b1):
    d = seg_np(a0, a1, b0, b1)
    exact = seg_shape(a0, a1).distance(seg_shape(b0, b1))
    assert abs(d - exact) <= 1e-9 * (1 + exact) + 1e-12
    # Sampling only overestimates, by at most half the sampling step of both segments.
    h = (math.dist(a0, a1) + math.dist(b0, b1)) / 100
    sampled = sampled_segment_distance(a0, a1, b0, b1)
    assert d <= sampled + 1e-9
    assert sampled <= d + h + 1e-9


@settings(max_examples=300, deadline=None)
@given(pt, pt, pt, pt)
def test_kinematic_distance_matches_sampling(a0, a1, b0, b1):
    d = kin_np(a0, a1, b0, b1)
    sampled = sampled_kinematic_distance(a0, a1, b0, b1)
    h = (math.dist(a0, a1) + math.dist(b0, b1)) / 2000
    assert d <= sampled + 1e-9
    assert sampled <= d + h + 1e-9
    # Moving together can only be farther apart than the closest points of the two segments.
    assert d >= seg_np(a0, a1, b0, b1) - 1e-9


def test_special_cases_exact():
    # parallel, overlapping collinear, zero-length, touching at an end, crossing
    assert seg_np((0, 0), (1, 0), (0, 1), (1, 1)) == 1.0
    assert seg_np((0, 0), (2, 0), (1, 0), (3, 0)) == 0.0
    assert seg_np((0, 0), (0, 0), (3, 4), (3, 4)) == 5.0
    assert seg_np((0, 0), (0, 0), (-1, 1), (1, 1)) == 1.0
    assert seg_np((0, 0), (1, 0), (1, 0), (1, 1)) == 0.0
    assert seg_np((0, 0), (1, 1), (0, 1), (1, 0)) == 0.0
    assert seg_np((0, 0), (1, 0), (2, 0), (3, 0)) == 1.0
    # kinematic: head-on swap meets in the middle; parallel same-speed keeps the distance
    assert kin_np((0, 0), (1, 0), (1, 0), (0, 0)) == 0.0
    assert kin_np((0, 0), (1, 0), (0, 1), (1, 1)) == 1.0
    assert abs(kin_np((0, 0), (1, 0), (1, 0), (1, 1)) - math.sqrt(0.5)) < 1e-12


def test_jax_and_numpy_primitives_agree():
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, size=(4, 10_000, 2))
    import jax.numpy as jnp

    for f in (C.segment_dist2, C.kinematic_dist2):
        ref = f(np, *x)
        got = np.asarray(f(jnp, *[jnp.asarray(v, jnp.float32) for v in x]))
        assert np.max(np.abs(np.sqrt(got) - np.sqrt(ref))) < 2e-6
