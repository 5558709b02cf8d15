"""The learned focal heuristics: the paper's Graph Transformer, the fast cached architecture and
a learned linear baseline (``load_heuristic`` picks the class from a checkpoint or a shipped
model's name); training in ``jgt.train``, data in ``jgt.dataset``, the architectures' registry
in ``jgt.architectures``.

The configurations import without JAX; the heuristics load JAX and Flax on first use (so that a
classical solve that imports ``jgt`` stays free of them). Type checkers see every name through
the ``TYPE_CHECKING`` imports below.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from jgt.config import ARCHS, Arch, ModelConfig, TrainConfig

if TYPE_CHECKING:
    from jgt.heuristic import FastHeuristic, LearnedHeuristic, load_heuristic
    from jgt.linear import LinearHeuristic

__all__ = [
    "ARCHS",
    "Arch",
    "FastHeuristic",
    "LearnedHeuristic",
    "LinearHeuristic",
    "ModelConfig",
    "TrainConfig",
    "load_heuristic",
]


def __getattr__(name: str) -> Any:
    if name in ("FastHeuristic", "LearnedHeuristic", "load_heuristic"):
        from jgt import heuristic

        return getattr(heuristic, name)
    if name == "LinearHeuristic":
        from jgt import linear

        return linear.LinearHeuristic
    raise AttributeError(f"module 'jgt' has no attribute {name!r}")
