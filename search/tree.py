"""The constraint tree of the CBS family: its node (``CTNode``), one walk to the root that
rebuilds a node's solution and constraints (``collect``), the record of a search's tree
(``SearchTree``) and when each node was in a focal search's FOCAL list (``FocalLog``).

A node keeps its parent, its new constraints, the replanned agent's new path and that agent's
row of the pairwise conflict table; the rest is rebuilt by ``collect``, so memory per node is
proportional to the replanned path.
"""

from __future__ import annotations

import numpy as np

from search.conflicts import ConflictTable
from search.constraints import ClearFrom, ImpliedConstraints, LengthConstraint, VertexConstraint


class CTNode:
    """A constraint-tree node. The root holds all paths and the full conflict table; every other
    node only what changed: its new constraints (one, or a positive one and those it implies),
    one agent's path, its conflict row and lower bound."""

    __slots__ = (
        "id",
        "parent",
        "depth",
        "agent",
        "constraints",
        "path",
        "row",
        "agent_lb",
        "cost",
        "lb",
        "num_conflicts",
        "conflict",
        "closed",
        "h",
        "root_paths",
        "root_table",
        "root_lbs",
        "pair",
        "extra",
    )

    # set on the root only (``ConflictBasedSearch.root``): every agent's path, the full conflict
    # table, the agents' lower bounds
    root_paths: list
    root_table: ConflictTable
    root_lbs: list

    def __init__(self, id, parent, agent, constraints, path, row, agent_lb, cost, lb, num_conflicts, conflict):
        self.id = id
        self.parent = parent
        self.depth = 0 if parent is None else parent.depth + 1
        self.agent = agent
        self.constraints = constraints
        self.path = path
        self.row = row
        self.agent_lb = agent_lb
        self.cost = cost
        self.lb = lb
        self.num_conflicts = num_conflicts
        self.conflict = conflict
        self.pair: tuple[int, int] | None = None  # the pair whose split made this node (hybrid)
        # a meta-agent's other members replanned with ``agent``: (member, path, row, lower bound)
        self.extra: tuple = ()
        self.closed = False
        self.h = None  # the high-level heuristic (WDG), computed when first popped


def _constraint_record(c) -> dict:
    out = {"agent": c.agent, "t": c.t, "positive": c.positive}
    if isinstance(c, ImpliedConstraints):
        out["vertex"], out["motion"] = [list(x) for x in c.vertex], [list(x) for x in c.motion]
    elif isinstance(c, ClearFrom):
        out["clear_vertices"], out["clear_moves"] = list(c.vertices), [list(x) for x in c.moves]
        out["vertex_from"], out["move_from"] = c.vertex_from, c.move_from
    elif isinstance(c, LengthConstraint):
        out["arrive_after"] = c.t
    elif isinstance(c, VertexConstraint):
        out["v"] = c.v
    else:
        out["u"], out["v"] = c.u, c.v
    return out


class FocalLog:
    """When each node of a recorded focal search (ECBS, EECBS, focal CBS) was in its FOCAL list.

    Picks are numbered 1, 2, ... in the order the search selects nodes (from any of its lists).
    A node pushed into FOCAL after pick ``s`` (as a child of that pick's node, or admitted when
    the bound rose before pick ``s + 1``) has ``enter = s``; the pick that closes it sets
    ``leave``. ``picks`` lists ``(pick, node id)`` for the nodes selected from FOCAL itself, the
    decisions a FOCAL order makes."""

    __slots__ = ("step", "enter", "leave", "picks", "_cache")

    def __init__(self):
        self.step = 0
        self.enter: dict[int, int] = {}
        self.leave: dict[int, int] = {}
        self.picks: list[tuple[int, int]] = []
        self._cache = None

    def add(self, node) -> None:
        self.enter.setdefault(node.id, self.step)
        self._cache = None

    def pick(self, node, from_focal: bool) -> None:
        self.step += 1
        self.leave.setdefault(node.id, self.step)
        if from_focal:
            self.picks.append((self.step, node.id))
        self._cache = None

    def members(self, step: int) -> np.ndarray:
        """Node ids in FOCAL when pick ``step`` was made (its own node included), ascending."""
        ids, enter, leave = self._arrays()
        return ids[(enter < step) & (step <= leave)]

    def _arrays(self):
        if self._cache is not None:
            return self._cache
        ids = np.fromiter(self.enter, np.int64, len(self.enter))
        enter = np.fromiter(self.enter.values(), np.int64, len(ids))
        big = np.iinfo(np.int64).max
        leave = np.array([self.leave.get(int(i), big) for i in ids], np.int64)
        order = np.argsort(ids)
        self._cache = ids[order], enter[order], leave[order]
        return self._cache


class SearchTree:
    """The recorded constraint tree: every generated node, and the solution node if found; for a
    focal search, also its ``FocalLog`` (``focal``)."""

    def __init__(self, nodes: list[CTNode], num_agents: int, focal: FocalLog | None = None):
        self.nodes = nodes
        self.num_agents = num_agents
        self.solution_id: int | None = None
        self.focal = focal

    def paths(self, node_id: int) -> list[list[int]]:
        return [[int(v) for v in p] for p in collect(self.nodes[node_id], self.num_agents)[0]]

    def chain(self, node_id: int | None = None) -> list[int]:
        """Node ids from the root to ``node_id`` (default: the solution)."""
        if node_id is None:
            if self.solution_id is None:
                raise ValueError("the search found no solution: give a node id")
            node_id = self.solution_id
        n = self.nodes[node_id]
        out = []
        while n is not None:
            out.append(n.id)
            n = n.parent
        return out[::-1]

    def records(self) -> list[dict]:
        """One dict per node: id, parent, depth, cost, lower bound, conflicts, replanned agent, new
        constraints (none for a bypass node, which only adopts a better path), and the replanned
        path (unchanged paths are shared with the parent)."""
        out = []
        for n in self.nodes:
            out.append(
                {
                    "id": n.id,
                    "parent": None if n.parent is None else n.parent.id,
                    "depth": n.depth,
                    "cost": n.cost,
                    "lower_bound": n.lb,
                    "num_conflicts": n.num_conflicts,
                    "agent": n.agent,
                    "constraints": [_constraint_record(c) for c in n.constraints or ()],
                    "path": None if n.path is None else [int(v) for v in n.path],
                }
            )
        return out


def arrival(path) -> int:
    """A low-level path's arrival time (its paths never end with a wait at the goal)."""
    return len(path) - 1


def collect(node: CTNode, m: int):
    """One walk to the root: the node's paths, the conflict rows to apply (oldest first), each
    agent's constraints and lower bound, the root, and per agent the node holding its MDD cache
    (the deepest one that changed its path or constraints)."""
    paths: list = [None] * m
    lbs: list = [None] * m
    owners: list = [None] * m
    rows = []
    cons: dict[int, list] = {}
    n = node
    while n.parent is not None:
        a = n.agent
        if paths[a] is None:
            paths[a] = n.path
            lbs[a] = n.agent_lb
            rows.append((a, n.row[0], n.row[1]))
        if owners[a] is None:
            owners[a] = n
        for b, path, row, lb in n.extra:  # the rest of a meta-agent, replanned with a
            if paths[b] is None:
                paths[b] = path
                lbs[b] = lb
                rows.append((b, row[0], row[1]))
            if owners[b] is None:
                owners[b] = n
        for c in n.constraints:
            cons.setdefault(c.agent, []).append(c)
            if owners[c.agent] is None:
                owners[c.agent] = n
        n = n.parent
    for c in n.constraints:  # the root's: constraints given to the whole search
        cons.setdefault(c.agent, []).append(c)
    for k in range(m):
        if paths[k] is None:
            paths[k] = n.root_paths[k]
            lbs[k] = n.root_lbs[k]
        if owners[k] is None:
            owners[k] = n
    rows.reverse()
    return paths, rows, cons, lbs, n, owners


__all__ = ["CTNode", "FocalLog", "SearchTree", "arrival", "collect"]
