"""A synthetic ranking task on real roadmaps, to check training end to end without CBS data.

Each instance is a small Maze roadmap with random-walk solutions of its agents. A negative is a
positive solution in which one agent is made to shadow another (same vertices at the same times,
so the two collide); positives never share a vertex at a time. The model has to rank the
collision-free solutions lower.
"""

from __future__ import annotations

import numpy as np

from jgt.dataset import Shard
from search.instance import random_instance


def synthetic_shards(
    count: int, seed: int, agents: int = 3, steps: int = 6, per_instance: int = 4, vertices: int = 80
) -> list[Shard]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        inst = random_instance("maze", agents, int(rng.integers(1 << 30)), num_vertices=vertices)
        rm = inst.roadmap
        sols, labels = [], []
        for _ in range(per_instance):
            while True:  # positives never put two agents on one vertex at the same time
                walk = np.empty((agents, steps), np.int32)
                for i in range(agents):
                    v = int(inst.starts[i])
                    for t in range(steps):
                        walk[i, t] = v
                        nb = rm.neighbors(v)
                        v = int(nb[rng.integers(len(nb))]) if len(nb) and rng.random() < 0.8 else v
                if all(len(set(walk[:, t].tolist())) == agents for t in range(steps)):
                    break
            sols.append(walk)
            labels.append(True)
            bad = walk.copy()
            i, j = rng.choice(agents, 2, replace=False)
            bad[j] = bad[i]
            sols.append(bad)
            labels.append(False)
        out.append(
            Shard(
                index=k,
                positions=rm.positions,
                indptr=rm.indptr.astype(np.int32),
                indices=rm.indices.astype(np.int32),
                starts=inst.starts,
                goals=inst.goals,
                radii=inst.radii,
                paths=np.stack(sols),
                positive=np.array(labels),
                depth=np.zeros(len(sols), np.int32),
                cost=np.zeros(len(sols), np.int32),
                node_id=np.arange(len(sols), dtype=np.int32),
                parent_id=np.full(len(sols), -1, np.int32),
                meta={"synthetic": True},
            )
        )
    return out
