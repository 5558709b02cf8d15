"""The learned focal heuristics: the paper's Graph Transformer, the fast cached architecture and
a learned linear baseline (``load_heuristic`` picks the class from a checkpoint or a shipped
model's name); training in ``jgt.train``, data in ``jgt.dataset``."""

from jgt.heuristic import FastHeuristic, LearnedHeuristic, load_heuristic
from jgt.linear import LinearHeuristic
from jgt.model import ARCHS, ModelConfig

__all__ = ["ARCHS", "FastHeuristic", "LearnedHeuristic", "LinearHeuristic", "ModelConfig", "load_heuristic"]
