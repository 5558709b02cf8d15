"""Learned move preferences for LaCAM's configuration generator.

A ``MovePreference`` (``search.lacam.guide``) scores every agent's candidate moves from a
configuration; PIBT tries them lowest first. ``LearnedPreference`` is one learned by imitation:
``MovePolicy`` scores each candidate from what it does and what the roadmap around its vertex
holds (features below), in the context of the agents around it (one attention layer over the
agents near each other), and is trained so the move an expert solution takes next scores below
every other candidate (the paper's hinge contrastive loss,
``pair_loss``; or cross-entropy, ``choice_loss``).

Features (``Features``, computed by ``features`` for a configuration and the one the search
reached it from, the same function in training and in search, so the two cannot drift apart):

- per candidate (agent i at u, candidate v: the neighbours of u in order, then the wait), `[M,
  D, F]`: the change of i's hop distance to its goal (clipped to +-3), whether it is the wait,
  the cosine between the move and the direction to the goal, the move's length over the
  roadmap's median edge, how many other agents' disks overlap i's disk at v (and whether one
  stands on v), the distance from v to the nearest other agent over the radius sum (clipped at
  4), whether v is the goal, whether v is where i just came from (its last move undone), and
  v's roadmap features (below);
- per agent, `[M, A]`: at its goal, its distance to go over the roadmap's median distance, the
  unit direction to its goal, how many agents are within 4 radius sums, whether it moved in the
  last step, and its vertex's roadmap features;
- roadmap features of a vertex: how many agents' disks overlap a disk of theirs placed there,
  the vertex's degree, whether it is the goal of an agent not yet on it, and these averaged
  over its neighbourhood once and twice (``propagate``: message passing on the roadmap with a
  fixed mean aggregation, as simplified graph convolutions do; a learned aggregation trained
  through the gathers' gradients trained about five times slower);
- ``near`` `[M, M]`: the agents whose positions are within ``NEAR`` radius sums (attention mask).

The time an agent has is its last move and its distance to go (its plan: the hop distances
down to its goal); agents carry no identifier, so the scores do not depend on their numbering.

Shapes are padded (agents and candidates to multiples of 8; in search, vertices to multiples of 256) so one
compiled function serves every configuration of a run; ``LearnedPreference.warm`` compiles it
before the clock. Per-instance work (the candidate table, the distances) runs in ``begin``, on
the clock. In search the features are computed inside that compiled call (``features_jax``);
training computes them with ``features`` (NumPy): the tests hold the two equal.
"""

from __future__ import annotations

import dataclasses
import math

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from jgt.model import MLP
from search.lacam.guide import candidate_table

F_VERT = 3  # per roadmap vertex, before propagation
HOPS = 2  # the vertex features propagated over the roadmap this many times (0, 1, ... HOPS hops)
F_ROAD = F_VERT * (HOPS + 1)
F_CAND, F_AGENT = 9 + F_ROAD, 6 + F_ROAD
NEAR = 8.0  # attention reaches agents within this many radius sums
BIG = 1e9  # the score of a padding candidate


def pad_to(x: int, k: int = 8) -> int:
    return max(k, -(-x // k) * k)


@dataclasses.dataclass
class Context:
    """Per instance: what ``features`` reads besides the configuration."""

    pos: np.ndarray  # [N, 2]
    cands: np.ndarray  # [N, D] candidate targets, -1 padding
    dist: np.ndarray  # [M, N] hop distances to each agent's goal
    goals: np.ndarray  # [M]
    radii: np.ndarray  # [M]
    edge: float  # the median edge length
    scale: float  # the median start-to-goal distance (at least 1)

    @staticmethod
    def of(tables) -> Context:
        cands, _ = candidate_table(tables)
        pos = np.stack([np.asarray(tables.xs), np.asarray(tables.ys)], axis=1)
        dist = np.minimum(np.asarray(tables.dist, dtype=np.float64), 1e6)
        lengths = [math.dist(pos[u], pos[v]) for u, nb in enumerate(tables.adj) for v in nb]
        d0 = [dist[a, s] for a, s in enumerate(tables.starts)]
        return Context(
            pos=pos,
            cands=cands,
            dist=dist,
            goals=np.asarray(tables.goals, dtype=np.int64),
            radii=np.asarray(tables.radii, dtype=np.float64),
            edge=float(np.median(lengths)) if lengths else 1.0,
            scale=max(1.0, float(np.median(d0)) if d0 else 1.0),
        )


@dataclasses.dataclass
class Features:
    cand: np.ndarray  # [M, D, F_CAND] float32
    valid: np.ndarray  # [M, D] bool
    agent: np.ndarray  # [M, F_AGENT] float32
    near: np.ndarray  # [M, M] bool

    def inputs(self) -> tuple:
        """The model's arguments, in ``MovePolicy``'s order."""
        return (self.cand, self.valid, self.agent, self.near)


def propagate(vert, cands):
    """``[N, F_VERT * (HOPS + 1)]``: the vertex features, then their mean over each vertex's
    candidates (its neighbours and itself, ``cands`` `[N, D]`, -1 padding) once, twice, ...:
    message passing on the roadmap with a fixed mean aggregation (NumPy or JAX arrays alike)."""
    xp = jnp if isinstance(vert, jax.Array) else np
    edge = cands >= 0
    count = xp.maximum(edge.sum(-1, keepdims=True), 1)
    out, h = [vert], vert
    for _ in range(HOPS):
        h = xp.where(edge[..., None], h[xp.maximum(cands, 0)], 0.0).sum(-2) / count
        out.append(h)
    return xp.concatenate(out, axis=-1)


def features(ctx: Context, config, previous=None) -> Features:
    """The model's inputs for ``config`` (one vertex per agent) reached from ``previous`` (the
    configuration before it; ``config`` itself when None), unpadded."""
    cfg = np.asarray(config, dtype=np.int64)
    prev = cfg if previous is None else np.asarray(previous, dtype=np.int64)
    m = len(cfg)
    c = ctx.cands[cfg]  # [M, D]
    valid = c >= 0
    v = np.where(valid, c, cfg[:, None])
    rows = np.arange(m)[:, None]
    du = ctx.dist[np.arange(m), cfg]  # [M]
    dv = ctx.dist[rows, v]  # [M, D]
    pu, pv, pg = ctx.pos[cfg], ctx.pos[v], ctx.pos[ctx.goals]
    move = pv - pu[:, None]
    to_goal = pg - pu
    mlen = np.linalg.norm(move, axis=-1)
    glen = np.linalg.norm(to_goal, axis=-1)
    cos = np.where(
        (mlen > 0) & (glen[:, None] > 0),
        np.einsum("mdk,mk->md", move, to_goal) / np.maximum(mlen * glen[:, None], 1e-12),
        0.0,
    )
    rsum = ctx.radii[:, None] + ctx.radii[None, :]  # [M, M]
    gap = np.linalg.norm(pv[:, :, None, :] - pu[None, None, :, :], axis=-1)  # [M, D, M]: v to agent b
    gap[rows, :, rows] = np.inf  # not oneself
    over = gap < rsum[:, None, :]
    on = gap < 1e-9
    nearest = np.min(gap / rsum[:, None, :], axis=-1)
    moved = prev != cfg
    cand = np.stack(
        [
            np.clip(dv - du[:, None], -3, 3),
            (v == cfg[:, None]).astype(np.float64),
            cos,
            mlen / ctx.edge,
            over.sum(-1) / 4.0,
            on.any(-1).astype(np.float64),
            np.minimum(nearest, 4.0),
            (dv == 0).astype(np.float64),
            ((v == prev[:, None]) & moved[:, None]).astype(np.float64),  # back where it came from
        ],
        axis=-1,
    )
    apart = np.linalg.norm(pu[:, None] - pu[None, :], axis=-1) / rsum  # [M, M]
    unit = np.where(glen[:, None] > 0, to_goal / np.maximum(glen[:, None], 1e-12), 0.0)
    agent = np.concatenate(
        [
            (cfg == ctx.goals).astype(np.float64)[:, None],
            (du / ctx.scale)[:, None],
            unit,
            ((apart < 4.0).sum(-1) - 1)[:, None] / 8.0,
            moved.astype(np.float64)[:, None],
        ],
        axis=1,
    )
    # per vertex: how many agents' disks overlap a disk of theirs placed there, its degree,
    # whether it is the goal of an agent not on it; propagated over the roadmap
    span = np.linalg.norm(ctx.pos[:, None, :] - pu[None, :, :], axis=-1)  # [N, M]
    crowd = (span < 2.0 * ctx.radii[None, :]).sum(-1)
    degree = (ctx.cands >= 0).sum(-1) - 1
    waiting = np.zeros(len(ctx.pos))
    np.add.at(waiting, ctx.goals[cfg != ctx.goals], 1.0)
    road = propagate(np.stack([crowd / 4.0, degree / 8.0, np.minimum(waiting, 1.0)], axis=1), ctx.cands)
    cand = np.concatenate([cand, road[v]], axis=-1)
    cand = np.where(valid[..., None], cand, 0.0)
    agent = np.concatenate([agent, road[cfg]], axis=1)
    return Features(cand.astype(np.float32), valid, agent.astype(np.float32), apart < NEAR)


def padded(f: Features, m: int, d: int) -> Features:
    """``f`` padded to ``m`` agents and ``d`` candidates (padding invalid, attending to nothing
    but itself)."""
    m0, d0 = f.valid.shape
    cand = np.zeros((m, d, F_CAND), np.float32)
    cand[:m0, :d0] = f.cand
    valid = np.zeros((m, d), bool)
    valid[:m0, :d0] = f.valid
    agent = np.zeros((m, F_AGENT), np.float32)
    agent[:m0] = f.agent
    near = np.eye(m, dtype=bool)
    near[:m0, :m0] = f.near
    return Features(cand, valid, agent, near)


def features_jax(pos, cands, dist, goals, radii, real, edge, scale, cfg, prev):
    """``padded(features(ctx, config, previous), M, D, N).inputs()`` in JAX, for one compiled
    call per configuration: ``cfg`` and ``prev`` `[M]` (padding agents anywhere, ``real``
    False), the context's arrays padded the same way (``LearnedPreference.begin``; padding
    vertices far away). The search's features; ``features`` is their reference."""
    m = cfg.shape[0]
    c = jnp.where(real[:, None], cands[cfg], -1)  # [M, D]
    valid = c >= 0
    v = jnp.where(valid, c, cfg[:, None])
    ids = jnp.arange(m)
    du = dist[ids, cfg]
    dv = dist[ids[:, None], v]
    pu, pv, pg = pos[cfg], pos[v], pos[goals]
    move = pv - pu[:, None]
    to_goal = pg - pu
    mlen = jnp.linalg.norm(move, axis=-1)
    glen = jnp.linalg.norm(to_goal, axis=-1)
    dot = jnp.einsum("mdk,mk->md", move, to_goal)
    ok = (mlen > 0) & (glen[:, None] > 0)
    cos = jnp.where(ok, dot / jnp.maximum(mlen * glen[:, None], 1e-12), 0.0)
    rsum = radii[:, None] + radii[None, :]
    gap = jnp.linalg.norm(pv[:, :, None, :] - pu[None, None, :, :], axis=-1)
    other = (ids[:, None] != ids[None, :]) & real[None, :]  # [M, M]: b is another real agent
    gap = jnp.where(other[:, None, :], gap, jnp.inf)
    over = gap < rsum[:, None, :]
    on = gap < 1e-9
    nearest = jnp.min(gap / rsum[:, None, :], axis=-1)
    moved = prev != cfg
    cand = jnp.stack(
        [
            jnp.clip(dv - du[:, None], -3, 3),
            (v == cfg[:, None]).astype(jnp.float32),
            cos,
            mlen / edge,
            over.sum(-1) / 4.0,
            on.any(-1).astype(jnp.float32),
            jnp.minimum(nearest, 4.0),
            (dv == 0).astype(jnp.float32),
            ((v == prev[:, None]) & moved[:, None]).astype(jnp.float32),
        ],
        axis=-1,
    )
    apart = jnp.linalg.norm(pu[:, None] - pu[None, :], axis=-1) / rsum
    unit = jnp.where(glen[:, None] > 0, to_goal / jnp.maximum(glen[:, None], 1e-12), 0.0)
    crowd = (jnp.where(other, apart < 4.0, False).sum(-1)) / 8.0
    agent = jnp.concatenate(
        [(cfg == goals)[:, None], (du / scale)[:, None], unit, crowd[:, None], moved[:, None]], axis=1
    )
    both = real[:, None] & real[None, :]
    near = jnp.where(both, apart < NEAR, ids[:, None] == ids[None, :])
    span = jnp.linalg.norm(pos[:, None, :] - pu[None, :, :], axis=-1)  # [N, M]
    crowd_v = jnp.sum((span < 2.0 * radii[None, :]) & real[None, :], axis=-1)
    degree = jnp.maximum((cands >= 0).sum(-1) - 1, 0)
    n = pos.shape[0]
    waiting = jnp.zeros(n).at[jnp.where(real & (cfg != goals), goals, n)].add(1.0, mode="drop")
    vert = jnp.stack([crowd_v / 4.0, degree / 8.0, jnp.minimum(waiting, 1.0)], axis=1)
    road = propagate(vert.astype(jnp.float32), cands)  # padding vertices: no candidates, no edges
    cand = jnp.concatenate([cand, road[v]], axis=-1)
    cand = jnp.where(valid[..., None], cand, 0.0)
    agent = jnp.concatenate([agent, road[cfg]], axis=1)
    agent = jnp.where(real[:, None], agent, 0.0).astype(jnp.float32)
    return cand.astype(jnp.float32), valid, agent, near


class MovePolicy(nn.Module):
    """Scores `[M, D]` (lower: tried first) of one configuration's features, or of a batch:
    each candidate from its features (its vertex's roadmap features among them), each agent from
    its features and its best candidate, one attention layer over the agents near each other,
    and a score per candidate from both."""

    width: int = 64
    heads: int = 4

    @nn.compact
    def __call__(self, cand, valid, agent, near):
        c = MLP((self.width, self.width))(cand)  # [..., M, D, H]
        pooled = jnp.max(jnp.where(valid[..., None], c, -1e4), axis=-2)  # [..., M, H]
        a = MLP((self.width, self.width))(jnp.concatenate([agent, pooled], axis=-1))
        ctx = nn.MultiHeadDotProductAttention(num_heads=self.heads, qkv_features=self.width)(
            a, a, mask=near[..., None, :, :]
        )
        a = a + ctx
        both = jnp.concatenate([c, jnp.broadcast_to(a[..., None, :], c.shape)], axis=-1)
        s = MLP((self.width, 1))(both)[..., 0]
        return jnp.where(valid, s, BIG)


def pair_loss(scores, valid, expert, mask, gamma: float = 0.1):
    """The hinge contrastive loss: the expert's move (index ``expert`` `[..., M]`) should score
    at least ``gamma`` below every other valid candidate; over agents where ``mask``.
    Returns (loss, accuracy: the expert scored lowest)."""
    s_e = jnp.take_along_axis(scores, expert[..., None], axis=-1)  # [..., M, 1]
    d = scores.shape[-1]
    other = valid & (jnp.arange(d) != expert[..., None])
    hinge = jnp.where(other, jnp.maximum(0.0, gamma + s_e - scores), 0.0)
    pairs = jnp.maximum(other.sum(-1), 1)
    per = hinge.sum(-1) / pairs
    n = jnp.maximum(mask.sum(), 1)
    best = jnp.all(jnp.where(other, s_e < scores, True), axis=-1)
    return jnp.sum(jnp.where(mask, per, 0.0)) / n, jnp.sum(mask & best) / n


def choice_loss(scores, valid, expert, mask):
    """Cross-entropy of the expert's move under softmax(-scores) over the valid candidates."""
    logits = jnp.where(valid, -scores, -1e9)
    logp = jax.nn.log_softmax(logits, axis=-1)
    nll = -jnp.take_along_axis(logp, expert[..., None], axis=-1)[..., 0]
    n = jnp.maximum(mask.sum(), 1)
    best = jnp.argmax(logits, axis=-1) == expert
    return jnp.sum(jnp.where(mask, nll, 0.0)) / n, jnp.sum(mask & best) / n


def expert_samples(tables, configs):
    """(configuration, the one before it, expert index `[M]`, mask `[M]`) for every step of a
    solution ``configs`` (the first step's "before" is itself, as at the search's root): the
    index of each agent's next vertex among its candidates; the mask leaves out agents that rest
    at their goals from there on (their move is not a choice)."""
    cands, _ = candidate_table(tables)
    goals = np.asarray(tables.goals)
    arr = np.asarray(configs, dtype=np.int64)  # [T + 1, M]
    out = []
    for t in range(len(arr) - 1):
        c, nxt = arr[t], arr[t + 1]
        row = cands[c]  # [M, D]
        hit = row == nxt[:, None]
        if not hit.any(axis=1).all():
            raise ValueError(f"step {t}: a move that is not a candidate")
        done = np.all(arr[t:] == goals[None, :], axis=0)
        out.append((c, arr[max(t - 1, 0)], hit.argmax(axis=1), ~done))
    return out


class LearnedPreference:
    """A trained ``MovePolicy`` as a ``search.lacam.guide.MovePreference``: one compiled call
    per configuration computes the features (``features_jax``) and the scores."""

    def __init__(self, params, width: int = 64, heads: int = 4):
        self.model = MovePolicy(width, heads)
        self.params = params

        def run(params, ctx, cfg, prev):
            return self.model.apply(params, *features_jax(*ctx, cfg, prev))

        self._apply = jax.jit(run)
        self.ctx: Context | None = None
        self.calls = 0
        self.seconds = 0.0

    @staticmethod
    def _arrays(ctx: Context, m: int, d: int, n: int):
        """The context's arrays padded to ``m`` agents, ``d`` candidates, ``n`` vertices."""
        m0, n0 = ctx.dist.shape
        pos = np.full((n, 2), 1e3, np.float32)
        pos[:n0] = ctx.pos
        cands = np.full((n, d), -1, np.int32)
        cands[:n0, : ctx.cands.shape[1]] = ctx.cands
        dist = np.zeros((m, n), np.float32)
        dist[:m0, :n0] = ctx.dist
        goals = np.zeros(m, np.int32)
        goals[:m0] = ctx.goals
        radii = np.ones(m, np.float32)
        radii[:m0] = ctx.radii
        real = np.zeros(m, bool)
        real[:m0] = True
        return pos, cands, dist, goals, radii, real, np.float32(ctx.edge), np.float32(ctx.scale)

    def warm(self, num_agents: int, width: int, num_vertices: int) -> None:
        """Compile for ``num_agents`` agents, candidates of up to ``width`` and roadmaps of up to
        ``num_vertices`` vertices (off the clock)."""
        m, d, n = pad_to(num_agents), pad_to(width), pad_to(num_vertices, 256)
        ctx = Context(
            pos=np.zeros((1, 2)),
            cands=np.zeros((1, 1), np.int64),
            dist=np.zeros((1, 1)),
            goals=np.zeros(1, np.int64),
            radii=np.ones(1),
            edge=1.0,
            scale=1.0,
        )
        arrays = self._arrays(ctx, m, d, n)
        jax.block_until_ready(self._apply(self.params, arrays, np.zeros(m, np.int32), np.zeros(m, np.int32)))

    def begin(self, instance, tables) -> None:
        self.ctx = Context.of(tables)
        self.m = tables.num_agents
        self.d = self.ctx.cands.shape[1]
        m, d, n = pad_to(self.m), pad_to(self.d), pad_to(len(tables.adj), 256)
        self.arrays = self._arrays(self.ctx, m, d, n)
        self.cfg = np.zeros(m, np.int32)
        self.prev = np.zeros(m, np.int32)

    def scores(self, config, previous=None) -> np.ndarray:
        import time

        t0 = time.perf_counter()
        assert self.ctx is not None, "begin() first"
        self.cfg[: self.m] = config
        self.prev[: self.m] = config if previous is None else previous
        s = np.asarray(self._apply(self.params, self.arrays, self.cfg, self.prev))
        self.calls += 1
        self.seconds += time.perf_counter() - t0
        return s[: self.m, : self.d].astype(np.float64)


__all__ = [
    "Context",
    "Features",
    "LearnedPreference",
    "MovePolicy",
    "choice_loss",
    "expert_samples",
    "features",
    "features_jax",
    "padded",
    "pair_loss",
    "propagate",
]
