"""The fast architecture: phi whose cost per constraint-tree child follows what changed.

A CBS child differs from its parent in one agent's path and in that agent's conflict row. So:

1. Graph tokenisation as in the paper (``jgt.model.GraphTokenizer``), once per instance.
2. A per-agent path encoder: tokens x[v_t] + TE(t) + arrival embedding along the agent's own
   path (up to its arrival), message passing between consecutive steps, then a max over time,
   plus the temporal encoding of the arrival time. It depends on that one path only, so a search
   caches it per path object: a child encodes one new path.
3. An interaction stage: a small Transformer over the M agent tokens and a global token, whose
   attention logits get a learned bias from the pair's entry of CBS's conflict table (conflict or
   not, endpoint or motion, the earliest conflicting step relative to the horizon); each agent
   token also gets an embedding of how many agents it conflicts with. Cost O(M^2 D), not
   O((M T)^2 D).
4. An MLP head on the global token (optionally, ``node_features``, fed the node's hand-made
   features of ``jgt.linear``: depth, cost, cost over the lower bound, conflict counts), plus
   (``linear_skip``) a linear term of those features: the learned linear baseline as a residual.

Properties kept from the paper's model: any number of agents, vertices and steps; invariance to
agent order (pairs and agents enter symmetrically; no positional encoding over agents) and to
vertex labels; padding (agents, steps, vertices) changes nothing (tested).

Shapes: B solutions, M agents, T steps, K paths, D width.
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp

from jgt.linear import FEATURES
from jgt.model import MLP, Graph, GraphTokenizer, ModelConfig, PathMessagePassing, Solutions, temporal_encoding

NO_CONFLICT = 2**30


def path_arrival(paths, time_mask):
    """`[..., M]` int32: the first step from which each agent stays at its goal, within the
    solution's horizon (``time_mask`` `[..., T]`)."""
    at = arrived_along(paths)  # [..., M, T]
    t = paths.shape[-1]
    first = t - jnp.sum(at, axis=-1)
    horizon = jnp.sum(time_mask, axis=-1)[..., None]
    return jnp.minimum(first, jnp.maximum(horizon - 1, 0)).astype(jnp.int32)


def arrived_along(paths):
    at_goal = paths == paths[..., -1:]
    return jnp.flip(jnp.cumprod(jnp.flip(at_goal, axis=-1), axis=-1), axis=-1).astype(bool)


class PathEncoder(nn.Module):
    """One path `[T]` (goal-padded) and its arrival step -> `[D]`."""

    config: ModelConfig

    @nn.compact
    def __call__(self, tokens, path, arrival):
        c = self.config
        d = c.d_model
        steps = jnp.arange(path.shape[0])
        valid = steps <= arrival  # the agent's own path; later steps are its goal, padding
        h = tokens[path]
        if c.temporal_encoding:
            h = h + temporal_encoding(steps, d)
        h = h + nn.Embed(2, d, name="f_a")((steps >= arrival).astype(jnp.int32))
        h = PathMessagePassing(c.path_layers, name="path_mp")(h, valid)
        pooled = jnp.max(jnp.where(valid[:, None], h, -jnp.inf), axis=0)
        pooled = pooled + nn.Dense(d, name="f_T")(temporal_encoding(arrival, d))
        return nn.LayerNorm(name="ln_path")(pooled)


class BiasedLayer(nn.Module):
    """Pre-norm encoder layer over `[L, D]` with an additive attention bias `[H, L, L]`."""

    heads: int
    ff_width: int

    @nn.compact
    def __call__(self, x, keep, bias):
        d = x.shape[-1]
        hd = d // self.heads
        h = nn.LayerNorm()(x)
        q = nn.DenseGeneral((self.heads, hd), name="q")(h)
        k = nn.DenseGeneral((self.heads, hd), name="k")(h)
        v = nn.DenseGeneral((self.heads, hd), name="v")(h)
        logits = jnp.einsum("qhd,khd->hqk", q, k) / jnp.sqrt(hd) + bias
        logits = jnp.where(keep[None, None, :], logits, -1e9)
        att = jax.nn.softmax(logits, axis=-1)
        o = jnp.einsum("hqk,khd->qhd", att, v)
        x = x + nn.DenseGeneral(d, axis=(-2, -1), name="o")(o)
        h = nn.LayerNorm()(x)
        return x + MLP((self.ff_width, d))(h)


class Interaction(nn.Module):
    """Agent tokens `[M, D]` + the conflict table -> phi (scalar)."""

    config: ModelConfig

    @nn.compact
    def __call__(self, agents, agent_mask, earliest, endpoint, horizon, features=None):
        c = self.config
        d = c.d_model
        m = agents.shape[0]
        pair = agent_mask[:, None] & agent_mask[None, :] & ~jnp.eye(m, dtype=bool)
        conflict = (earliest < NO_CONFLICT) & pair
        count = jnp.sum(conflict, axis=1)
        x = agents + nn.Embed(4, d, name="f_c")(jnp.minimum(count, 3))
        rel = jnp.where(conflict, earliest / jnp.maximum(horizon, 1.0), 0.0)
        feats = jnp.stack([conflict, conflict & endpoint, rel], axis=-1).astype(jnp.float32)  # [M, M, 3]
        bias = MLP((16, c.heads), name="f_bias")(feats)  # [M, M, H]
        bias = jnp.where(pair[..., None], bias, 0.0)
        bias = jnp.pad(jnp.moveaxis(bias, -1, 0), ((0, 0), (1, 0), (1, 0)))  # the global token: no bias
        glob = self.param("global_token", nn.initializers.normal(0.02), (1, d))
        if c.node_features:  # signed log scale: depth and cost grow with the tree and the instance
            f = jnp.sign(features) * jnp.log1p(jnp.abs(features))
            glob = glob + MLP((d, d), name="f_node")(f)[None, :]
        seq = jnp.concatenate([glob, x], axis=0)
        keep = jnp.concatenate([jnp.ones((1,), bool), agent_mask])
        ff = c.ff_width or 2 * d
        for k in range(c.encoder_layers):
            seq = BiasedLayer(c.heads, ff, name=f"interaction_{k}")(seq, keep, bias)
        out = nn.LayerNorm()(seq[0])
        out = MLP((d, 1), name="head")(out)[0]
        if c.network_gate:  # starts at zero: phi is then the skip alone
            out = out * self.param("gate", nn.initializers.zeros, ())
        if c.linear_skip:  # the linear ranker on the raw features, as a residual
            zeros = nn.initializers.zeros
            out = out + nn.Dense(1, kernel_init=zeros, bias_init=zeros, name="skip")(features)[0]
        return out


class FastRanker(nn.Module):
    """phi for a batch of solutions on one graph, from the paths and their conflict tables."""

    config: ModelConfig

    def setup(self):
        self.tokenizer = GraphTokenizer(self.config)
        self.encoder = PathEncoder(self.config)
        self.interaction = Interaction(self.config)

    def __call__(self, g: Graph, s: Solutions, earliest, endpoint, features=None):
        """`[B]` phi; ``earliest``/``endpoint`` `[B, M, M]`; ``features`` `[B, F]` (``jgt.linear``;
        used when ``config.node_features``)."""
        tokens = self.tokenize(g)
        arrival = path_arrival(s.paths, s.time_mask)  # [B, M]
        b, m, t = s.paths.shape
        emb = self.encode(tokens, s.paths.reshape(b * m, t), arrival.reshape(b * m)).reshape(b, m, -1)
        horizon = jnp.sum(s.time_mask, axis=-1).astype(jnp.float32)
        return self.interact(emb, s.agent_mask, earliest, endpoint, horizon, features)

    def tokenize(self, g: Graph):
        return self.tokenizer(g)

    def encode(self, tokens, paths, arrival):
        """`[K, D]` embeddings of `[K, T]` paths with their arrival steps `[K]`."""
        return jax.vmap(self.encoder, in_axes=(None, 0, 0))(tokens, paths, arrival)

    def interact(self, emb, agent_mask, earliest, endpoint, horizon, features=None):
        """`[B]` phi from agent embeddings `[B, M, D]`, masks `[B, M]`, tables `[B, M, M]`,
        horizons `[B]` (steps in each solution), node features `[B, F]`."""
        if features is None:
            features = jnp.zeros((emb.shape[0], len(FEATURES)), jnp.float32)
        return jax.vmap(self.interaction)(emb, agent_mask, earliest, endpoint, horizon, features)


def init_fast_params(config: ModelConfig, rng: jax.Array):
    import numpy as np

    from jgt.model import make_graph, make_solutions

    g = make_graph(np.zeros((2, 2), np.float32), np.array([[0, 1], [1, 0]]), 8, 8)
    s = make_solutions([[[0, 1]]], 2, 4)
    e = jnp.full((1, 2, 2), NO_CONFLICT, jnp.int32)
    return FastRanker(config).init(rng, g, s, e, jnp.zeros((1, 2, 2), bool), jnp.zeros((1, len(FEATURES)), jnp.float32))


__all__ = ["FastRanker", "init_fast_params", "path_arrival"]
