"""Seeded benchmark instance classes beyond the paper's environments.

- ``random_grid``: MovingAI-format random grids (``.map`` and ``.scen`` text), e.g. 32 x 32 with
  20% blocked cells, the usual classical MAPF benchmark; solved with ``graph`` conflicts.
- ``dense_roadmap``: tiny random roadmaps in the unit square whose agents' disks overlap on
  neighbouring vertices (the hard case for vertex/motion constraints; small enough for an
  exhaustive joint-state oracle).
"""

from __future__ import annotations

import numpy as np

from search.conflicts import ConflictModel
from search.errors import InputError
from search.instance import Instance, random_agents
from search.roadmap import Roadmap
from search.workspace import Workspace


def random_grid(width: int, height: int, obstacle_fraction: float, num_agents: int, seed: int) -> tuple[str, str]:
    """(map text, scen text) of a random grid in MovingAI format: ``round(fraction * cells)`` blocked
    cells drawn uniformly, redrawn until the free cells form one 4-connected component; agents'
    starts (and goals) pairwise distinct."""
    if not 0 <= obstacle_fraction < 1:
        raise InputError("obstacle_fraction", f"must be in [0, 1), got {obstacle_fraction}")
    rng = np.random.default_rng(seed)
    cells = width * height
    k = int(round(obstacle_fraction * cells))
    if cells - k < 2 * num_agents:
        raise InputError("agents", f"{num_agents} agents do not fit on {cells - k} free cells")
    for _ in range(1000):
        flat = np.zeros(cells, dtype=bool)
        flat[rng.choice(cells, k, replace=False)] = True
        blocked = flat.reshape(height, width)
        if _connected(~blocked):
            break
    else:
        raise InputError("obstacle_fraction", "no connected grid found in 1000 draws")
    free_r, free_c = np.nonzero(~blocked)
    order = rng.permutation(len(free_r))
    s_idx, g_idx = order[:num_agents], rng.permutation(len(free_r))[:num_agents]
    lines = ["type octile", f"height {height}", f"width {width}", "map"]
    lines += ["".join("@" if b else "." for b in row) for row in blocked]
    scen = ["version 1"]
    for a in range(num_agents):
        sx, sy = int(free_c[s_idx[a]]), int(free_r[s_idx[a]])
        gx, gy = int(free_c[g_idx[a]]), int(free_r[g_idx[a]])
        scen.append(f"0\trandom-{width}-{height}-{seed}.map\t{width}\t{height}\t{sx}\t{sy}\t{gx}\t{gy}\t0")
    return "\n".join(lines) + "\n", "\n".join(scen) + "\n"


def _connected(free: np.ndarray) -> bool:
    from scipy.ndimage import label

    _, n = label(free)
    return n == 1


def write_random_grid(
    directory: str, width: int, height: int, obstacle_fraction: float, num_agents: int, seed: int
) -> tuple[str, str]:
    """Write ``random-W-H-SEED.map`` and ``.scen`` into ``directory``; returns both paths."""
    import os

    from search.instance import write_text_atomic

    m, s = random_grid(width, height, obstacle_fraction, num_agents, seed)
    base = os.path.join(directory, f"random-{width}-{height}-{seed}")
    write_text_atomic(base + ".map", m)
    write_text_atomic(base + ".scen", s)
    return base + ".map", base + ".scen"


def dense_roadmap(
    seed: int,
    num_agents: int = 3,
    num_vertices: int = 9,
    min_separation: float = 0.12,
    k: int = 3,
    radius: float = 0.09,
    model: ConflictModel = "swept",
) -> Instance:
    """Random roadmap in the unit square: vertices at least ``min_separation`` apart (rejection
    sampling), each joined both ways to its ``k`` nearest neighbours, redrawn until connected;
    agents of ``radius`` (> min_separation / 2, so neighbouring disks overlap) with starts and
    goals drawn as for the paper's instances."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    for _ in range(1000):
        pts: list[np.ndarray] = []
        while len(pts) < num_vertices:
            p = rng.uniform(0, 1, 2)
            if all(np.hypot(*(p - q)) >= min_separation for q in pts):
                pts.append(p)
        pos = np.array(pts)
        _, nn = cKDTree(pos).query(pos, k + 1)
        e = {(u, int(v)) for u in range(num_vertices) for v in nn[u, 1:]}
        e |= {(v, u) for u, v in e}
        rm = Roadmap.from_edges(pos, sorted(e), num_vertices)
        if len(set(rm.components.tolist())) != 1:
            continue
        try:
            s, g = random_agents(rm, radius, num_agents, rng)
        except InputError:
            continue
        inst = Instance(
            rm,
            Workspace((-0.5, -0.5, 1.5, 1.5)),
            s,
            g,
            np.full(num_agents, radius),
            model,
            {"generator": "dense_roadmap", "seed": seed},
        )
        return inst.check()
    raise InputError("dense_roadmap", "no instance found in 1000 draws")


__all__ = ["dense_roadmap", "random_grid", "write_random_grid"]
