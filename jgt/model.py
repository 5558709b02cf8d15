"""The Graph Transformer phi(G, sigma) as pure Flax (linen) functions over padded arrays.

Stage 1, graph tokenisation: linear encoders f_x (vertex positions) and f_y (edge relative
positions) to D dims, then message-passing layers x_i <- x_i + max_{(i -> j)} MLP_k([x_j - x_i,
x_j, x_i, y_ij]), the max masked over padded edges.

Stage 2, attentive aggregation: tokens rho_i^t = x[v_i^t] + TE(t) (sinusoidal, base 10000); the
agent identifier tau_i = max_t rho_i^t is concatenated to every token of agent i; a trainable
global token goes in front; a Transformer encoder with a padding mask; an MLP head on the global
token's output gives the scalar phi. Lower phi = more promising node.

Shapes: N vertices, E directed edges, B solutions, M agents, T time steps (all padded).
"""

from __future__ import annotations

import typing

import chex
import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from jgt.config import ARCHS, ModelConfig  # noqa: F401  (re-exported)
from search.conflicts import bucket, quarter_bucket, step_conflicts

# chex dataclasses are JAX pytrees; type checkers see them as the plain dataclasses they extend
if typing.TYPE_CHECKING:
    from dataclasses import dataclass as pytree_dataclass
else:
    pytree_dataclass = chex.dataclass


@pytree_dataclass(frozen=True)
class Graph:
    """A padded roadmap.

    positions: `[N, 2]` float32 vertex positions.
    senders, receivers: `[E]` int32, edge i -> j is (senders[e], receivers[e]).
    edge_features: `[E, 2]` float32 relative position of the receiver to the sender.
    vertex_mask: `[N]` bool.  edge_mask: `[E]` bool.
    """

    positions: chex.Array
    senders: chex.Array
    receivers: chex.Array
    edge_features: chex.Array
    vertex_mask: chex.Array
    edge_mask: chex.Array


@pytree_dataclass(frozen=True)
class Solutions:
    """A batch of padded solutions on one roadmap.

    paths: `[B, M, T]` int32 vertex ids, each path padded at its goal.
    agent_mask: `[B, M]` bool real agents.  time_mask: `[B, T]` bool real time steps.
    radii: `[B, M]` float32 agent radii; needed only by ``ModelConfig.conflict_features``.
    """

    paths: chex.Array
    agent_mask: chex.Array
    time_mask: chex.Array
    radii: chex.Array | None = None


def roadmap_graph(positions: np.ndarray, edges: np.ndarray) -> Graph:
    """A roadmap padded as the learned heuristics tokenise it: vertices to a power of two (at
    least 256), edges to a quarter octave (at least 1024), so tokenising costs at most 25% more
    than the unpadded roadmap and a sweep's roadmaps share a few shapes."""
    return make_graph(positions, edges, bucket(len(positions), 256), quarter_bucket(max(len(edges), 1), 1024))


def make_graph(
    positions: np.ndarray, edges: np.ndarray, num_vertices: int | None = None, num_edges: int | None = None
) -> Graph:
    """Pad a roadmap (positions `[n, 2]`, directed edges `[e, 2]`) to ``num_vertices``/``num_edges``."""
    n, e = len(positions), len(edges)
    nv, ne = num_vertices or n, num_edges or max(e, 1)
    pos = np.zeros((nv, 2), np.float32)
    pos[:n] = positions
    s = np.zeros(ne, np.int32)
    r = np.zeros(ne, np.int32)
    s[:e], r[:e] = edges[:, 0], edges[:, 1]
    feat = np.zeros((ne, 2), np.float32)
    feat[:e] = positions[edges[:, 1]] - positions[edges[:, 0]]
    vm = np.zeros(nv, bool)
    vm[:n] = True
    em = np.zeros(ne, bool)
    em[:e] = True
    return Graph(
        positions=jnp.asarray(pos),
        senders=jnp.asarray(s),
        receivers=jnp.asarray(r),
        edge_features=jnp.asarray(feat),
        vertex_mask=jnp.asarray(vm),
        edge_mask=jnp.asarray(em),
    )


def make_solutions(solutions, num_agents: int, num_steps: int, batch: int | None = None, radii=None) -> Solutions:
    """Pad solutions (each a list of per-agent vertex lists) to `[batch, num_agents, num_steps]`;
    ``radii`` (one per agent, the same for every solution) is optional."""
    b = batch or len(solutions)
    paths = np.zeros((b, num_agents, num_steps), np.int32)
    am = np.zeros((b, num_agents), bool)
    tm = np.zeros((b, num_steps), bool)
    rad = np.zeros((b, num_agents), np.float32)
    if radii is not None:
        rad[:, : len(radii)] = np.asarray(radii, np.float32)
    for k, sol in enumerate(solutions):
        length = max(len(p) for p in sol)
        for i, p in enumerate(sol):
            p = np.asarray(p)
            paths[k, i, : len(p)] = p
            paths[k, i, len(p) :] = p[-1]
        am[k, : len(sol)] = True
        tm[k, :length] = True
    return Solutions(
        paths=jnp.asarray(paths), agent_mask=jnp.asarray(am), time_mask=jnp.asarray(tm), radii=jnp.asarray(rad)
    )


def temporal_encoding(t: jnp.ndarray, d: int) -> jnp.ndarray:
    """`[..., d]`: TE(t)_{2k} = sin(t / 10000^{2k/d}), TE(t)_{2k+1} = cos(t / 10000^{2k/d})."""
    k = jnp.arange(d // 2)
    freq = 1.0 / (10000.0 ** (2 * k / d))
    ang = t[..., None].astype(jnp.float32) * freq
    return jnp.stack([jnp.sin(ang), jnp.cos(ang)], axis=-1).reshape(*t.shape, d)


def token_conflicts(positions, paths, agent_mask, radii, model: str = "swept"):
    """`[M, T]` int32: for agent i at time t, the number of other agents it conflicts with in
    step t (the motion t - 1 -> t; 0 at t = 0), by ``search.conflicts``' pair formulas.
    ``positions`` `[N, 2]`, ``paths`` `[M, T]`, ``agent_mask``/``radii`` `[M]`."""
    pos = positions[paths]
    m = paths.shape[0]
    pa = jnp.broadcast_to(pos[:, None], (m, m) + pos.shape[1:])
    pb = jnp.broadcast_to(pos[None, :], (m, m) + pos.shape[1:])
    va = jnp.broadcast_to(paths[:, None], (m, m, paths.shape[1]))
    vb = jnp.broadcast_to(paths[None, :], (m, m, paths.shape[1]))
    conflict, _ = step_conflicts(jnp, model, pa, pb, va, vb, radii[:, None] + radii[None, :])
    pair = agent_mask[:, None] & agent_mask[None, :] & ~jnp.eye(m, dtype=bool)
    count = jnp.sum(conflict & pair[..., None], axis=1).astype(jnp.int32)  # [M, T - 1]
    return jnp.concatenate([jnp.zeros((m, 1), jnp.int32), count], axis=1)


def arrived(paths):
    """`[M, T]` bool: agent i is at its goal (``paths[i, -1]``) at t and at every later step."""
    at_goal = paths == paths[:, -1:]
    return jnp.flip(jnp.cumprod(jnp.flip(at_goal, axis=1), axis=1), axis=1).astype(bool)


class MLP(nn.Module):
    widths: tuple[int, ...]

    @nn.compact
    def __call__(self, x):
        for k, w in enumerate(self.widths):
            x = nn.Dense(w)(x)
            if k < len(self.widths) - 1:
                x = nn.relu(x)
        return x


class PathMessagePassing(nn.Module):
    """``layers`` rounds of h_t <- h_t + MLP([h_{t-1} - h_t, h_{t+1} - h_t, h_t]) along the time
    axis of `[..., T, D]` tokens, over the real steps ``valid`` `[..., T]` only (a missing
    neighbour is the token itself)."""

    layers: int

    @nn.compact
    def __call__(self, h, valid):
        d = h.shape[-1]
        nxt_ok = jnp.concatenate([valid[..., 1:], jnp.zeros_like(valid[..., :1])], axis=-1) & valid
        prv_ok = jnp.concatenate([jnp.zeros_like(valid[..., :1]), valid[..., :-1]], axis=-1) & valid
        for k in range(self.layers):
            prev = jnp.concatenate([h[..., :1, :], h[..., :-1, :]], axis=-2)
            nxt = jnp.concatenate([h[..., 1:, :], h[..., -1:, :]], axis=-2)
            prev = jnp.where(prv_ok[..., None], prev, h)
            nxt = jnp.where(nxt_ok[..., None], nxt, h)
            msg = MLP((d, d), name=f"g_{k + 1}")(jnp.concatenate([prev - h, nxt - h, h], axis=-1))
            h = jnp.where(valid[..., None], h + msg, h)
        return h


class DenseParams(nn.Module):
    """The kernel `[fan_in, features]` and bias of a Dense layer (the same names and initialisers
    as ``nn.Dense``), for a layer applied in factored form."""

    fan_in: int
    features: int

    @nn.compact
    def __call__(self):
        kernel = self.param("kernel", nn.initializers.lecun_normal(), (self.fan_in, self.features))
        bias = self.param("bias", nn.initializers.zeros_init(), (self.features,))
        return kernel, bias


class EdgeMessage(nn.Module):
    """MLP([x_j - x_i, x_j, x_i, y_ij]) for every edge i -> j, with y_ij = e_ij W_y + b_y.

    Its first layer is linear in that input, so it is applied in factored form: per vertex
    x (K_0 + K_1) and x (K_2 - K_0), gathered at each edge's two ends, plus e_ij (W_y K_3) from
    the 2-d edge features. The same function as the concatenated form (up to rounding), with the
    same parameters (``Dense_0``, ``Dense_1``), at a fifth of the multiplications per edge: only
    the second layer runs at edge width."""

    @nn.compact
    def __call__(self, x, g: Graph, wy, by):
        d = x.shape[-1]
        w, b = DenseParams(4 * d, d, name="Dense_0")()
        k0, k1, k2, k3 = w[:d], w[d : 2 * d], w[2 * d : 3 * d], w[3 * d :]
        at_receiver = x @ (k0 + k1)  # [N, D]
        at_sender = x @ (k2 - k0)
        pre = at_receiver[g.receivers] + at_sender[g.senders] + g.edge_features @ (wy @ k3) + (by @ k3 + b)
        return nn.Dense(d, name="Dense_1")(nn.relu(pre))


class GraphTokenizer(nn.Module):
    """Stage 1: `[N, D]` vertex tokens."""

    config: ModelConfig

    @nn.compact
    def __call__(self, g: Graph):
        d = self.config.d_model
        x = nn.Dense(d, name="f_x")(g.positions)
        wy, by = DenseParams(g.edge_features.shape[-1], d, name="f_y")()  # y = f_y(e), folded in
        n = g.positions.shape[0]
        for k in range(self.config.mp_layers):
            msg = EdgeMessage(name=f"f_{k + 1}")(x, g, wy, by)
            msg = jnp.where(g.edge_mask[:, None], msg, -jnp.inf)
            agg = jax.ops.segment_max(msg, g.senders, num_segments=n)
            x = x + jnp.where(jnp.isfinite(agg), agg, 0.0)  # a vertex without edges gets no message
        return jnp.where(g.vertex_mask[:, None], x, 0.0)


class EncoderLayer(nn.Module):
    """Pre-norm Transformer encoder layer. ``x``: `[L, W]`; ``keep``: `[L]` bool real tokens.
    With ``first_only`` only token 0 (the global token) is updated and returned (`[1, W]`): the
    last layer's other outputs are never read, so their queries and feed-forward are skipped."""

    heads: int
    ff_width: int
    first_only: bool = False

    @nn.compact
    def __call__(self, x, keep):
        h = nn.LayerNorm()(x)
        if self.first_only:
            x, q, mask = x[:1], h[:1], keep[None, None, :]
        else:
            q, mask = h, (keep[:, None] & keep[None, :])[None]
        h = nn.MultiHeadDotProductAttention(num_heads=self.heads)(q, h, h, mask=mask)
        x = x + h
        h = nn.LayerNorm()(x)
        h = MLP((self.ff_width, x.shape[-1]))(h)
        return x + h


class Aggregator(nn.Module):
    """Stage 2 for one solution: vertex tokens `[N, D]`, paths `[M, T]` -> phi (scalar)."""

    config: ModelConfig
    first_only: bool = True  # False computes every last-layer output (the same phi; for tests)

    @nn.compact
    def __call__(self, tokens, positions, paths, agent_mask, time_mask, radii):
        c = self.config
        d = c.d_model
        m, t = paths.shape
        rho = tokens[paths]  # [M, T, D]
        if c.temporal_encoding:
            rho = rho + temporal_encoding(jnp.arange(t), d)[None]
        valid = agent_mask[:, None] & time_mask[None, :]  # [M, T]
        if c.conflict_features:
            count = token_conflicts(positions, paths, agent_mask, radii, c.conflict_model)
            rho = rho + nn.Embed(4, d, name="f_c")(jnp.minimum(count, 3))
        if c.arrival_features:
            rho = rho + nn.Embed(2, d, name="f_a")(arrived(paths).astype(jnp.int32))
        if c.path_layers:
            rho = PathMessagePassing(c.path_layers, name="path_mp")(rho, valid)
        if c.agent_identifier:
            tau = jnp.max(jnp.where(valid[..., None], rho, -jnp.inf), axis=1)  # [M, D]
            # rows with no real token (padded agents or padded samples) get 0, never -inf: the
            # gradient of a masked-out NaN would still poison the parameters
            tau = jnp.where(valid.any(axis=1)[:, None], tau, 0.0)
            rho = jnp.concatenate([rho, jnp.broadcast_to(tau[:, None], rho.shape)], axis=-1)
        width = rho.shape[-1]
        seq = rho.reshape(m * t, width)
        glob = self.param("global_token", nn.initializers.normal(0.02), (1, width))
        seq = jnp.concatenate([glob, seq], axis=0)
        keep = jnp.concatenate([jnp.ones((1,), bool), valid.reshape(-1)])
        ff = c.ff_width or 2 * d
        for k in range(c.encoder_layers):
            last = k == c.encoder_layers - 1
            seq = EncoderLayer(c.heads, ff, first_only=last and self.first_only, name=f"encoder_{k}")(seq, keep)
        out = nn.LayerNorm()(seq[0])
        return MLP((d, 1), name="head")(out)[0]


class GraphTransformer(nn.Module):
    """phi for a batch of solutions on one graph: `[B]`."""

    config: ModelConfig
    first_only: bool = True

    def setup(self):
        self.tokenizer = GraphTokenizer(self.config)
        self.aggregator = Aggregator(self.config, self.first_only)

    def __call__(self, g: Graph, s: Solutions):
        return self.score(self.tokenize(g), s, g.positions)

    def tokenize(self, g: Graph):
        return self.tokenizer(g)

    def score(self, tokens, s: Solutions, positions=None):
        """`[B]` phi from cached vertex tokens; ``positions`` `[N, 2]` only for conflict features."""
        radii = s.radii if s.radii is not None else jnp.zeros(s.agent_mask.shape, jnp.float32)
        if positions is None:
            if self.config.conflict_features:
                raise ValueError("conflict_features needs the vertex positions")
            positions = jnp.zeros((tokens.shape[0], 2), jnp.float32)
        return jax.vmap(self.aggregator, in_axes=(None, None, 0, 0, 0, 0))(
            tokens, positions, s.paths, s.agent_mask, s.time_mask, radii
        )


def init_paper_params(config: ModelConfig, rng: jax.Array, num_vertices: int = 8, num_edges: int = 8):
    """Parameters of the paper's architecture (``GraphTransformer``) for ``config``."""
    model = GraphTransformer(config)
    g = make_graph(np.zeros((2, 2), np.float32), np.array([[0, 1], [1, 0]]), num_vertices, num_edges)
    s = make_solutions([[[0, 1]]], 2, 4)
    return model.init(rng, g, s)
