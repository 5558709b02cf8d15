"""The registry of model architectures: a name -> how to build its Flax module and initialise its
parameters. It sits above the three architectures (``jgt.model``, the paper's Graph
Transformer; ``jgt.fast``, the cached per-path ranker; ``jgt.linear``, the learned linear
ranker), which know nothing of each other's construction; checkpoints and training build models
through it.

    model = build_model(config); params = init_params(config, jax.random.PRNGKey(0))
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import jax

from jgt.config import ARCHS, Arch, ModelConfig
from jgt.fast import FastRanker, init_fast_params
from jgt.linear import LinearRanker, init_linear_params
from jgt.model import GraphTransformer, init_paper_params


@dataclass(frozen=True)
class Architecture:
    """``build(config)`` -> the Flax module; ``init(config, rng)`` -> its parameters."""

    build: Callable[[ModelConfig], Any]
    init: Callable[[ModelConfig, jax.Array], Any]


REGISTRY: dict[str, Architecture] = {
    "paper": Architecture(GraphTransformer, init_paper_params),
    "fast": Architecture(FastRanker, init_fast_params),
    "linear": Architecture(lambda config: LinearRanker(), lambda config, rng: init_linear_params(rng)),
}
assert tuple(REGISTRY) == ARCHS


def architecture(name: Arch | str) -> Architecture:
    if name not in REGISTRY:
        raise ValueError(f"unknown arch {name!r}; choose from {list(REGISTRY)}")
    return REGISTRY[name]


def build_model(config: ModelConfig):
    """The Flax module for ``config.arch``."""
    return architecture(config.arch).build(config)


def init_params(config: ModelConfig, rng: jax.Array):
    """Initial parameters for ``config.arch``, initialised under one compilation (run op by op, a
    fast model's initialisation compiled some hundred small kernels: 14 s against 4 s)."""
    return _init_compiled(config, rng)


@functools.partial(jax.jit, static_argnums=0)
def _init_compiled(config: ModelConfig, rng: jax.Array):
    return architecture(config.arch).init(config, rng)


__all__ = ["REGISTRY", "Architecture", "architecture", "build_model", "init_params"]
