"""The learned focal heuristics: psi = (-depth, phi) ("Graph phi") or phi alone.

- ``LearnedHeuristic`` (the paper's architecture): graph tokens are computed once per instance
  (``reset``); every call scores all newly generated nodes of an expansion in one jitted call
  over every agent x step token.
- ``FastHeuristic`` (``jgt.fast``): each path's embedding is cached by path object (a child
  shares all but one path with its parent), so a call encodes only the new paths, then runs the
  small interaction stage on the cached embeddings and the conflict tables the search passes.

Shapes are padded to buckets (agents to a multiple of 4, time steps to a multiple of 16, batches
to powers of two, roadmap edges to a quarter octave by ``jgt.model.roadmap_graph``), so a search
compiles a few times at most; ``warm_up`` compiles them before
the planner's clock starts. ``load_heuristic`` picks the class from the checkpoint.
"""

from __future__ import annotations

import collections

import jax
import numpy as np

from jgt.linear import FEATURES, LinearHeuristic, candidates_features
from jgt.model import GraphTransformer, make_solutions, roadmap_graph
from jgt.psi import LearnedPsi, as_candidates, warm_horizon
from search.conflicts import NO_CONFLICT, round_up
from search.conflicts import bucket as _bucket

TRACE_COUNTS: collections.Counter = collections.Counter()


class LearnedHeuristic(LearnedPsi):
    def __init__(self, model: GraphTransformer, params, psi: str = "depth-phi"):
        super().__init__(psi, "gt")
        self.model = model
        self.params = params

        def tok(p, g):
            TRACE_COUNTS["tokenize", g.positions.shape, g.senders.shape] += 1
            return model.apply(p, g, method=GraphTransformer.tokenize)

        def score(p, t, s, pos):
            TRACE_COUNTS["score", s.paths.shape] += 1
            return model.apply(p, t, s, pos, method=GraphTransformer.score)

        self._tokenize = jax.jit(tok)
        self._score = jax.jit(score)
        self.tokens = None

    @classmethod
    def from_checkpoint(cls, directory: str, psi: str = "depth-phi"):
        """The heuristic for a checkpoint of either architecture (see ``load_heuristic``)."""
        return load_heuristic(directory, psi)

    def reset(self, instance, rng=None) -> None:
        self.set_roadmap(instance.roadmap.positions, instance.roadmap.edges, instance.radii)

    def set_roadmap(self, positions, edges, radii) -> None:
        """Tokenise a roadmap (vertex positions, directed edges `[E, 2]`) for agents of ``radii``."""
        g = roadmap_graph(positions, edges)
        self.tokens = self._tokenize(self.params, g)
        self.positions = g.positions
        self.radii = np.asarray(radii, np.float32)

    def _padded(self, solutions):
        # Attention costs the square of the token count, so pad tightly: agents to a multiple of 4
        # (fixed within one search), time to a multiple of 16, the batch to a power of two.
        m = round_up(max(len(s) for s in solutions), 4)
        t = round_up(max(len(p) for s in solutions for p in s), 16)
        return make_solutions(solutions, m, t, _bucket(len(solutions), 2), self.radii)

    def phi(self, solutions) -> np.ndarray:
        """`[len(solutions)]` phi of full solutions (each a list of per-agent vertex lists) or of
        ``search.Candidate`` (their paths: this model reads nothing else)."""
        solutions = [x.paths if hasattr(x, "paths") else x for x in solutions]
        s = self._padded(solutions)
        return np.asarray(self._score(self.params, self.tokens, s, self.positions))[: len(solutions)]

    def warm_up(self, instance, max_steps: int | None = None) -> None:
        """The ``FocalHeuristic`` hook a planner calls before its clock: tokenise ``instance``'s
        roadmap once (compiling for its shape) and compile scoring for its agent count and every
        time bucket up to ``max_steps`` (default ``self.warm_steps``). The search's own ``reset``
        then tokenises again, on the clock."""
        self.reset(instance)
        self.warm(instance.num_agents, warm_horizon(instance, self.warm_steps if max_steps is None else max_steps))

    def warm(self, num_agents: int, max_steps: int) -> None:
        """Compile the score call for ``num_agents`` and every time bucket up to ``max_steps``
        (after ``reset``), so that a timed search does not pay for compilation."""
        for t in range(16, round_up(max_steps, 16) + 1, 16):
            self.phi([[[0] * t] * num_agents] * 2)

    def flops(self, solutions) -> float:
        """Floating-point operations XLA counts for the call that ``phi(solutions)`` makes."""
        s = self._padded(solutions)
        cost = self._score.lower(self.params, self.tokens, s, self.positions).compile().cost_analysis()
        cost = cost[0] if isinstance(cost, (list, tuple)) else cost
        return float(cost.get("flops", float("nan"))) if cost else float("nan")


def enable_compilation_cache() -> str | None:
    """JAX's persistent compilation cache, so that a second process compiling the same shapes
    reads them from disk: ``$JAX_COMPILATION_CACHE_DIR`` if set, else ``$JGT_CACHE/jax``
    (``~/.cache/jgt/jax``). Returns the folder (None where it cannot be made)."""
    import os

    chosen = getattr(jax.config, "jax_compilation_cache_dir", None)
    if chosen:  # the user's (or an earlier call's) choice stands
        return chosen
    root = os.environ.get("JGT_CACHE") or os.path.expanduser("~/.cache/jgt")
    path = os.path.join(root, "jax")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
    return path


def load_heuristic(directory: str, psi: str = "depth-phi"):
    """The focal heuristic of a checkpoint directory or shipped model name, by its architecture
    (with JAX's persistent compilation cache on, ``enable_compilation_cache``)."""
    from jgt.checkpoints import load_model

    enable_compilation_cache()

    model, params, config = load_model(directory)
    arch = config["model"].get("arch", "paper")
    h: FastHeuristic | LearnedHeuristic | LinearHeuristic
    if arch == "fast":
        h = FastHeuristic(model, params, psi)
    elif arch == "linear":
        h = LinearHeuristic(params, psi)
    else:
        h = LearnedHeuristic(model, params, psi)
    h.trained_on = (config.get("data") or {}).get("env")  # the environment of its training data
    return h


_CACHE: dict = {}


def cached_heuristic(directory: str, psi: str = "depth-phi"):
    """``load_heuristic``, loaded once per process for each (checkpoint, psi): what a worker
    that solves many instances with the same model calls (its jit caches then stay warm)."""
    key = (directory, psi)
    if key not in _CACHE:
        _CACHE[key] = load_heuristic(directory, psi)
    return _CACHE[key]


def _arrival(path) -> int:
    """First step from which ``path`` stays at its last vertex (as ``jgt.fast.path_arrival``)."""
    k = len(path) - 1
    g = path[-1]
    while k > 0 and path[k - 1] == g:
        k -= 1
    return k


class FastHeuristic(LearnedPsi):
    """psi from ``jgt.fast.FastRanker``, with path embeddings cached across the search."""

    def __init__(self, model, params, psi: str = "depth-phi"):
        from jgt.fast import FastRanker

        super().__init__(psi, "gt")
        self.model, self.params = model, params

        def tok(p, g):
            TRACE_COUNTS["fast-tokenize", g.positions.shape, g.senders.shape] += 1
            return model.apply(p, g, method=FastRanker.tokenize)

        def enc(p, tokens, paths, arrival):
            TRACE_COUNTS["fast-encode", paths.shape] += 1
            return model.apply(p, tokens, paths, arrival, method=FastRanker.encode)

        def inter(p, emb, mask, earliest, endpoint, horizon, features):
            TRACE_COUNTS["fast-interact", emb.shape] += 1
            return model.apply(p, emb, mask, earliest, endpoint, horizon, features, method=FastRanker.interact)

        self._tokenize, self._encode, self._interact = jax.jit(tok), jax.jit(enc), jax.jit(inter)
        self.tokens = None
        self._cache: dict = {}
        self.encoded = 0  # paths encoded since reset (a counter for tests and benchmarks)

    def reset(self, instance, rng=None) -> None:
        from search.conflicts import ConflictDetector

        self._detector = ConflictDetector.for_instance(instance, backend="numpy")
        rm = instance.roadmap
        g = roadmap_graph(rm.positions, rm.edges)
        self.tokens = self._tokenize(self.params, g)
        self._cache = {}
        self.encoded = 0
        self._root_batch = instance.num_agents

    def warm_up(self, instance, max_steps: int | None = None) -> None:
        """Compile tokenisation, path encoding (a batch of 2 and the root's batch of every agent)
        and the interaction (batches 2, 4) for every time bucket up to ``max_steps``."""
        self.reset(instance)
        m = instance.num_agents
        top = round_up(warm_horizon(instance, self.warm_steps if max_steps is None else max_steps), 16)
        for t in range(16, top + 1, 16):
            for k in sorted({2, 4, _bucket(m, 2)}):  # a child's new paths (and a bypass's); the root's m
                self._encode(self.params, self.tokens, np.zeros((k, t), np.int32), np.zeros(k, np.int32))
        mb = round_up(m, 4)
        for b in (2, 4):
            self._interact(
                self.params,
                np.zeros((b, mb, self.model.config.d_model), np.float32),
                np.ones((b, mb), bool),
                np.full((b, mb, mb), NO_CONFLICT, np.int32),
                np.zeros((b, mb, mb), bool),
                np.ones(b, np.float32),
                np.zeros((b, len(FEATURES)), np.float32),
            )

    ENCODE_CHUNK = 4  # new paths per encode call beyond the root's: batches of 2 or 4 only

    def _embed_new(self, paths: dict) -> None:
        items = list(paths.items())
        if self.ENCODE_CHUNK < len(items) < self._root_batch:  # chained bypasses: rare
            for k in range(0, len(items), self.ENCODE_CHUNK):
                self._embed_new(dict(items[k : k + self.ENCODE_CHUNK]))
            return
        k = _bucket(len(items), 2)
        t = round_up(max(len(p) for _, p in items), 16)
        arr = np.zeros((k, t), np.int32)
        arrival = np.zeros(k, np.int32)
        for r, (_, p) in enumerate(items):
            arr[r, : len(p)] = p
            arr[r, len(p) :] = p[-1]
            arrival[r] = _arrival(p)
        emb = np.asarray(self._encode(self.params, self.tokens, arr, arrival))
        for r, (key, p) in enumerate(items):
            self._cache[key] = (p, emb[r])  # the path object is kept alive, so its id stays unique
        self.encoded += len(items)

    def phi(self, candidates) -> np.ndarray:
        """`[len(candidates)]` phi of candidates or of bare solutions (see ``as_candidates``)."""
        candidates = as_candidates(candidates, self._detector)
        new: dict[int, list] = {}
        for c in candidates:
            for p in c.paths:
                if id(p) not in self._cache:
                    new.setdefault(id(p), p)
        if new:
            self._embed_new(new)
        n = len(candidates)
        m = len(candidates[0].paths)
        b, mb = _bucket(n, 2), round_up(m, 4)
        emb = np.zeros((b, mb, self.model.config.d_model), np.float32)
        mask = np.zeros((b, mb), bool)
        earliest = np.full((b, mb, mb), NO_CONFLICT, np.int32)
        endpoint = np.zeros((b, mb, mb), bool)
        horizon = np.ones(b, np.float32)
        feats = np.zeros((b, len(FEATURES)), np.float32)
        with_features = self.model.config.node_features
        for r, c in enumerate(candidates):
            emb[r, :m] = [self._cache[id(p)][1] for p in c.paths]
            mask[r, :m] = True
            earliest[r, :m, :m] = c.earliest
            endpoint[r, :m, :m] = c.endpoint
            horizon[r] = max(len(p) for p in c.paths)
        if with_features:
            feats[:n] = candidates_features(candidates)
        return np.asarray(self._interact(self.params, emb, mask, earliest, endpoint, horizon, feats))[:n]
