"""The learned focal heuristics: the paper's Graph Transformer, the fast cached architecture and
a learned linear baseline (``load_heuristic`` picks the class from a checkpoint or a shipped
model's name); training in ``jgt.train``, data in ``jgt.dataset``.

Names are imported on first use (JAX and Flax load only when a model does)."""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "FastHeuristic": "jgt.heuristic",
    "LearnedHeuristic": "jgt.heuristic",
    "load_heuristic": "jgt.heuristic",
    "LinearHeuristic": "jgt.linear",
    "ARCHS": "jgt.config",
    "ModelConfig": "jgt.config",
    "TrainConfig": "jgt.config",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'jgt' has no attribute {name!r}")
