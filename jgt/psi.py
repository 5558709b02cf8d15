"""What every learned focal heuristic shares (paper architecture, fast, linear).

psi is ``(-depth, phi)`` (``"depth-phi"``, the paper's) or phi alone (``"phi"``, ablation (a));
``phi(candidates)`` is the model's part, lower is better. ``trained_on`` is the environment of
the training data (``jgt.heuristic.load_heuristic`` sets it from the checkpoint), which callers
compare with an instance's before they use the model on it. ``as_candidates`` turns bare
solutions into what ``phi`` takes.
"""

from __future__ import annotations

import numpy as np

PSI_KINDS = ("depth-phi", "phi")


class LearnedPsi:
    """A ``search.FocalHeuristic`` whose phi comes from a trained model."""

    warm_steps = 96  # time steps compiled for by ``warm_up`` (models that compile)
    trained_on: str | None = None

    def __init__(self, psi: str, name: str):
        if psi not in PSI_KINDS:
            raise ValueError(f"psi must be 'depth-phi' or 'phi', got {psi!r}")
        self.psi = psi
        self.name = name if psi == "depth-phi" else f"{name}-phi"

    def phi(self, candidates) -> np.ndarray:
        raise NotImplementedError

    def score(self, candidates):
        phi = self.phi(candidates)
        if self.psi == "phi":
            return [(float(v),) for v in phi]
        return [(-c.depth, float(v)) for c, v in zip(candidates, phi)]


__all__ = ["PSI_KINDS", "LearnedPsi"]


def as_candidates(items, instance_or_detector) -> list:
    """``items`` as ``search.Candidate``: candidates stay; a bare solution (one vertex list per
    agent) becomes a depth-0 candidate with its conflict table computed (NumPy detector)."""
    from search.heuristics import Candidate

    out = []
    det = instance_or_detector
    for x in items:
        if isinstance(x, Candidate):
            out.append(x)
            continue
        tab = det.table(x)
        cost = sum(len(p) - 1 for p in x)
        out.append(
            Candidate(-1, 0, cost, tab.num_conflicting_pairs, x, float(cost), -1, -1, tab.earliest, tab.endpoint)
        )
    return out


def warm_horizon(instance, steps: int) -> int:
    """The time steps a warm-up compiles for: at least ``steps``, and twice the longest of the
    agents' shortest paths plus 32 (rounded up to the 16-step buckets), which covers the detours
    of a long search: compiling inside a search's clock is what the warm-up is for avoiding."""
    from search.roadmap import UNREACHABLE

    longest = 0
    for s, g in zip(instance.starts, instance.goals):
        d = int(instance.roadmap.hop_distances_to(int(g))[int(s)])
        if d < UNREACHABLE:
            longest = max(longest, d)
    need = 2 * longest + 32
    return max(steps, -(-need // 16) * 16)
