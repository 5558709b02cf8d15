"""Enhanced CBS (ECBS(w), Barer et al. 2014): focal search at both levels.

- Low level: A*-epsilon (``search.astar_epsilon``) with FOCAL ordered by the number of conflicts
  of each transition with the other agents' current paths; it returns a path costing at most
  w * f_min and f_min, a lower bound on the agent's optimal cost.
- High level: OPEN by the node lower bound (sum of the agents' f_min), FOCAL = {cost <= w * LB}
  ordered by (conflicting agent pairs, cost), or by a focal heuristic psi when one is given
  (``search.heuristics.FocalHeuristic``, learned or hand-made). The two children are made from
  the node taken from FOCAL. The solution costs at most w times the optimum.
"""

from __future__ import annotations

import heapq

from search.cbs import ConflictBasedSearch, FocalLog
from search.heuristics import FocalHeuristic
from search.highlevel import take
from search.registry import default_w
from search.result import INFEASIBLE, SOLVED


class ECBS(ConflictBasedSearch):
    name = "ecbs"

    def __init__(self, instance, w: float | None = None, psi: FocalHeuristic | None = None, **kw):
        """``psi``: a focal heuristic that orders the high level's FOCAL list in place of its
        own order (conflicting pairs, then cost); the bound is the same either way."""
        # its options default to the ``ecbs`` preset (search.options): the focal low level
        # already avoids conflicts; MDD-based prioritisation, bypass and target reasoning's
        # constraints assume the optimal low level; disjoint splitting's landmarks are honoured
        super().__init__(instance, w=default_w(self.name) if w is None else w, psi=psi, **kw)
        self.psi = psi
        self.uses_psi = psi is not None

    def low_level(self, agent, table, paths):
        s, g = int(self.instance.starts[agent]), int(self.instance.goals[agent])
        k = self.kernels
        r = k.focal(s, g, table, self.w, k.cat(paths, agent), self.ll_stats)
        return None if r is None else (r[0], float(r[1]))

    def focal_key(self, nodes, paths_list, tables):
        if self.psi is not None:
            return self.score(nodes, paths_list, tables)
        return [(n.num_conflicts, n.cost) for n in nodes]


def ecbs(instance, w: float | None = None, **kw):
    """ECBS(w) (default w: its ``search.registry`` declaration's)."""
    return ECBS(instance.check(), w=w, **kw).solve()


class EECBS(ECBS):
    """Explicit Estimation CBS (Li, Ruml, Koenig, AAAI 2021): ECBS's low level, and a high level
    that runs explicit estimation search over three orders of the open nodes.

    - CLEANUP by lower bound ``lb`` (sum of the agents' f_min): the guarantee;
    - OPEN by f-hat = cost + h-hat, an inadmissible estimate of the solution cost below a node;
    - FOCAL = {f-hat <= w * min f-hat} by (conflicting pairs, cost): the distance to a solution
      (or by a focal heuristic psi, as for ECBS).

    Each step takes FOCAL's best if its cost is within w * LB, else OPEN's best if within w * LB,
    else CLEANUP's best (which raises LB). h-hat is learned online: after every expansion, the
    one-step errors of the child with fewest conflicts, e_h = cost(child) - cost(parent) and
    e_d = conflicts(child) - (conflicts(parent) - 1), are averaged; then d-hat = conflicts /
    (1 - mean e_d) and h-hat = mean e_h * d-hat. A selected node costs at most w * LB, so the
    solution costs at most w times the optimum.
    """

    name = "eecbs"
    MAX_DISTANCE_ERROR = 1 - 1e-3

    def _f_hat(self, node) -> float:
        if self._learn_n == 0 or node.num_conflicts == 0:
            return float(node.cost)
        e_d = min(self._sum_ed / self._learn_n, self.MAX_DISTANCE_ERROR)
        e_h = max(self._sum_eh / self._learn_n, 0.0)
        return node.cost + e_h * node.num_conflicts / (1 - e_d)

    def _focal(self, root):
        w = self.w
        self._sum_eh = self._sum_ed = 0.0
        self._learn_n = 0
        cleanup = [(root.lb, root.id, root)]
        f0 = self._f_hat(root)
        open_ = [(f0, root.id, root)]
        focal = [(self.focal_key([root], [root.root_paths], [root.root_table])[0], root.cost, root.id, root)]
        pending = []  # open nodes not yet in FOCAL, by f-hat
        f_min = f0
        log = self._focal_log = FocalLog() if self.record_tree else None
        if log is not None:
            log.add(root)

        def top(heap, k):
            while heap and heap[0][k].closed:
                heapq.heappop(heap)
            return heap[0][k] if heap else None

        while True:
            best_lb = top(cleanup, 2)
            if best_lb is None:
                return INFEASIBLE, None
            best_f = top(open_, 2)
            if open_[0][0] > f_min:  # FOCAL's threshold rose: admit the nodes now within it
                f_min = open_[0][0]
                while pending and pending[0][0] <= w * f_min:
                    _, _, n, key = heapq.heappop(pending)
                    if not n.closed:
                        heapq.heappush(focal, (key, n.cost, n.id, n))
                        if log is not None:
                            log.add(n)
            best_d = top(focal, 3)
            lb = best_lb.lb
            self._final_lb = lb
            from_focal = best_d is not None and best_d.cost <= w * lb
            if from_focal:
                node = best_d
                self.stats.eecbs_focal += 1
            elif best_f.cost <= w * lb:
                node = best_f
                self.stats.eecbs_open += 1
            else:
                node = best_lb
                self.stats.eecbs_cleanup += 1
            status, children, child_paths, child_tables = take(self, node, log, from_focal)
            if status is not None:
                return status, node if status == SOLVED else None
            if not children:
                continue
            keys = self.focal_key(children, child_paths, child_tables)
            c = min(children, key=lambda n: (n.num_conflicts, n.cost))
            self._sum_eh += c.cost - node.cost
            self._sum_ed += c.num_conflicts - (node.num_conflicts - 1)
            self._learn_n += 1
            for c, key in zip(children, keys):
                f = self._f_hat(c)
                heapq.heappush(cleanup, (c.lb, c.id, c))
                heapq.heappush(open_, (f, c.id, c))
                if f <= w * f_min:
                    heapq.heappush(focal, (key, c.cost, c.id, c))
                    if log is not None:
                        log.add(c)
                else:
                    heapq.heappush(pending, (f, c.id, c, key))


def eecbs(instance, w: float | None = None, **kw):
    """EECBS(w) (default w: its ``search.registry`` declaration's)."""
    return EECBS(instance.check(), w=w, **kw).solve()
