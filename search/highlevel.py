"""The high-level loops of the CBS family over a search's constraint tree (functions of the
search, ``self`` a ``search.cbs.ConflictBasedSearch``, installed as its methods).

- ``best_first``: optimal CBS, OPEN by f = cost (+ WDG's h); the solution is optimal.
- ``focal``: focal CBS and ECBS, OPEN by the lower bound and FOCAL = {cost <= w * LB} by psi
  (or ECBS's own order); the solution costs at most w times the optimum.

``take`` is their shared step (EECBS's loop in ``search.ecbs`` uses it too): record the pick,
stop at a solution or a limit, else close the node and expand it.
"""

from __future__ import annotations

import heapq
import math

from search.result import INFEASIBLE, NODE_LIMIT, SOLVED
from search.tree import FocalLog

INF = math.inf


def take(self, node, log, from_focal: bool):
    """The step every loop makes with the node it picked: ``(status, children, their paths,
    their tables)``, status SOLVED (``node`` is a solution) or NODE_LIMIT (the search's limit
    reached) or None (``node`` expanded; its children, possibly none, returned)."""
    if log is not None:
        log.pick(node, from_focal)
    if node.conflict is None:
        return SOLVED, [], [], []
    if self._limits():
        return NODE_LIMIT, [], [], []
    node.closed = True
    children, child_paths, child_tables = self.expand(node)
    return None, children, child_paths, child_tables


def best_first(self, root):
    """Best-first on f = cost (+ h with ``wdg``, computed when a node is first popped; a
    child's f starts at max(its cost, its parent's f), both lower bounds)."""
    self._final_lb = float(root.cost)
    heap = [(root.cost, root.num_conflicts, 0, root.id, root)]
    deep = int(self.options.deeper)
    while heap:
        f, _, _, _, node = heapq.heappop(heap)
        gathered = None
        if self._wdg is not None and node.h is None and node.conflict is not None:
            self._check_deadline()
            node.h, gathered = self.subs.node_h(node)
            if node.h == INF:  # a pair of agents has no solution under these constraints
                continue
            # WDG's h adds to the sum of the agents' own optima (the node's cost, but for a
            # meta-agent's members, whose joint paths may cost more)
            fh = max(node.cost, node.lb + node.h)
            if fh > f:
                heapq.heappush(heap, (fh, node.num_conflicts, -node.depth * deep, node.id, node))
                continue
        self._final_lb = float(f)
        if node.conflict is None:
            return SOLVED, node
        if self._limits():
            return NODE_LIMIT, None
        children, _, _ = self.expand(node, gathered)
        for c in children:
            heapq.heappush(heap, (max(c.cost, f), c.num_conflicts, -c.depth * deep, c.id, c))
    return INFEASIBLE, None


def focal(self, root):
    """Focal search. A child that is conflict-free and within the bound when generated is
    returned at once (its cost <= w * LB <= w * optimum). With w = inf, every
    ``Budgets.best_first_every``-th expansion takes the OPEN node of lowest lower bound instead of
    the FOCAL choice: the nodes below the optimum are finite, so the search is complete
    (a pure depth-first order need not be on an infinite constraint tree)."""
    w = self.w
    interleave = self.budgets.best_first_every if w == INF else 0
    log = self._focal_log = FocalLog() if self.record_tree else None
    open_heap = [(root.lb, root.cost, root.id, root)]
    pending: list = []  # in OPEN but not (yet) in FOCAL, by cost
    focal = [(self.focal_key([root], [root.root_paths], [root.root_table])[0], root.cost, root.id, root)]
    if log is not None:
        log.add(root)
    lb = root.lb
    while True:
        while open_heap and open_heap[0][3].closed:
            heapq.heappop(open_heap)
        if not open_heap:
            return INFEASIBLE, None
        if open_heap[0][0] > lb:
            lb = open_heap[0][0]
            bound = w * lb
            while pending and pending[0][0] <= bound:
                _, _, n, key = heapq.heappop(pending)
                heapq.heappush(focal, (key, n.cost, n.id, n))
                if log is not None:
                    log.add(n)
        self._final_lb = lb
        while focal and focal[0][3].closed:
            heapq.heappop(focal)
        from_focal = bool(focal) and not (interleave and self.stats.nodes_expanded % interleave == interleave - 1)
        node = heapq.heappop(focal)[3] if from_focal else open_heap[0][3]
        status, children, child_paths, child_tables = take(self, node, log, from_focal)
        if status is not None:
            return status, node if status == SOLVED else None
        if not children:
            continue
        bound = w * lb
        for c in children:
            if c.conflict is None and c.cost <= bound:
                return SOLVED, c
        keys = self.focal_key(children, child_paths, child_tables)
        for c, key in zip(children, keys):
            heapq.heappush(open_heap, (c.lb, c.cost, c.id, c))
            if c.cost <= bound:
                heapq.heappush(focal, (key, c.cost, c.id, c))
                if log is not None:
                    log.add(c)
            else:
                heapq.heappush(pending, (c.cost, c.id, c, key))
