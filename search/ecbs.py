"""Enhanced CBS (ECBS(w), Barer et al. 2014): focal search at both levels.

- Low level: A*-epsilon (``search.astar_epsilon``) with FOCAL ordered by the number of conflicts
  of each transition with the other agents' current paths; it returns a path costing at most
  w * f_min and f_min, a lower bound on the agent's optimal cost.
- High level: OPEN by the node lower bound (sum of the agents' f_min), FOCAL = {cost <= w * LB}
  ordered by (conflicting agent pairs, cost). The two children are made from the node taken
  from FOCAL. The solution costs at most w times the optimum.
"""

from __future__ import annotations

import numpy as np

from search.astar_epsilon import focal_astar
from search.cbs import ConflictBasedSearch
from search.conflicts import ReservationTable, vertex_reach


class ECBS(ConflictBasedSearch):
    name = "ecbs"

    def __init__(self, instance, w: float = 1.1, **kw):
        # its focal low level already avoids conflicts; MDD-based prioritisation, bypass and
        # positive constraints assume an optimal low level
        for k in ("cat", "prioritize", "bypass", "disjoint"):
            kw.setdefault(k, False)
        super().__init__(instance, w=w, psi=None, **kw)
        rm = instance.roadmap
        self.max_edge = vertex_reach(rm)
        self._radii = np.asarray(instance.radii, dtype=np.float64)
        self._lists = (rm.positions.tolist(), np.asarray(self.max_edge).tolist())

    def low_level(self, agent, table, paths):
        full = list(paths) + [None] * (self.m - len(paths))
        res = ReservationTable(self.instance.roadmap.positions, self._radii, self.instance.conflict_model, full,
                               agent, self.max_edge, self._lists)
        r = focal_astar(self.adj, self.h(agent), int(self.instance.starts[agent]), int(self.instance.goals[agent]),
                        table, self.w, res, self.ll_stats)
        return None if r is None else (r[0], float(r[1]))

    def focal_key(self, nodes, paths_list):
        return [(n.num_conflicts, n.cost) for n in nodes]


def ecbs(instance, w: float = 1.1, **kw):
    return ECBS(instance, w=w, **kw).solve()
