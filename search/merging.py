"""Meta-agents (MA-CBS, merge and restart) for one constraint-tree search.

Two agents (or an agent and a meta-agent) split on more than ``bound`` times are merged into one
meta-agent of at most ``max_size`` agents, and the search restarts from a new root
(``Restart``). A meta-agent is planned by CBS on its members alone first (at most ``cbs_nodes``
nodes: cheap where they are easy together), then by the joint search (``search.joint``, complete);
a joint search past ``joint_nodes`` nodes splits the meta-agent again for good (``JointBudget``),
so plain CBS stays complete and optimal. Conflicts inside a meta-agent are masked: its joint
search keeps its members apart.
"""

from __future__ import annotations

import time

import numpy as np

from search.conflicts import NO_CONFLICT, Conflict, ConflictTable
from search.constraints import ConstraintTable
from search.joint import MAX_NODES, JointBudget, JointStats
from search.tree import CTNode, arrival


class Restart(Exception):
    """Merge and restart: the search starts again from a root where ``members`` are one
    meta-agent."""

    def __init__(self, members: tuple[int, ...]):
        super().__init__(members)
        self.members = members


class MetaAgents:
    """Each agent's group (its meta-agent's members, sorted; itself alone at first), the splits
    counted between groups, and the members' joint planning, for ``search`` (a
    ``search.cbs.ConflictBasedSearch``: its low level, sub-searches, statistics and tree)."""

    def __init__(self, search, bound: int, max_size: int = 3, cbs_nodes: int = 128, joint_nodes: int = MAX_NODES):
        self.search = search
        self.bound = bound  # merge past this many splits between two groups (0: never)
        self.max_size = max_size  # the joint search grows as degree^size
        self.cbs_nodes = cbs_nodes
        self.joint_nodes = joint_nodes
        self.group: list[tuple[int, ...]] = [(a,) for a in range(search.m)]
        self._split_counts: dict[tuple, int] = {}
        self._no_merge: set[tuple[int, ...]] = set()  # meta-agents whose joint search ran out
        self.stats = JointStats()

    def masked(self, table: ConflictTable) -> ConflictTable:
        """``table`` without the pairs inside a meta-agent."""
        groups = [g for g in set(self.group) if len(g) > 1]
        if not groups:
            return table
        e, p = table.earliest.copy(), table.endpoint.copy()
        for g in groups:
            idx = np.array(g)
            e[np.ix_(idx, idx)] = NO_CONFLICT
            p[np.ix_(idx, idx)] = False
        return ConflictTable(e, p)

    def row(self, paths, a: int) -> tuple[np.ndarray, np.ndarray]:
        """Agent ``a``'s conflict row, without the other members of its meta-agent."""
        e, p = self.search.kernels.row(paths, a)
        group = self.group[a]
        if len(group) > 1:
            e, p = e.copy(), p.copy()
            for b in group:
                if b != a:
                    e[b], p[b] = NO_CONFLICT, False
        return e, p

    def plan(self, group: tuple[int, ...], tables: dict[int, ConstraintTable], paths) -> dict | None:
        """A meta-agent's optimal joint paths under its members' tables, each member's own
        optimum under its table as its lower bound: {member: (path, lower bound)}, or None when
        no joint plan exists."""
        s = self.search
        t, before = time.perf_counter(), s.stats.time_low_level_s
        try:
            inst = s.instance
            lbs, alone = {}, {}
            for b in group:
                alone[b] = s._sipp(int(inst.starts[b]), int(inst.goals[b]), tables[b])
                if alone[b] is None:
                    return None
                lbs[b] = float(arrival(alone[b]))
            if self.cbs_nodes:  # CBS on the members alone first
                cons = {b: list(tables[b].source) for b in group}
                first = [alone[b] for b in group]
                solved, value, _, found = s.subs.run(group, cons, self.cbs_nodes, first)
                if solved:
                    if value == float("inf"):
                        return None
                    return {b: (found[k], lbs[b]) for k, b in enumerate(group)}
            cats = None
            if s.options.cat and s.m > len(group):
                others = [None if k in group else p for k, p in enumerate(paths)]
                cats = [s.kernels.cat(others, b) for b in group]
            radii = [float(r) for r in inst.radii]
            try:
                out = s.kernels.joint(
                    [int(inst.starts[b]) for b in group],
                    [int(inst.goals[b]) for b in group],
                    [tables[b] for b in group],
                    [radii[b] for b in group],
                    cats,
                    self.stats,
                    s._check_deadline,
                    self.joint_nodes,
                )
            except JointBudget:
                raise JointBudget(group) from None
            if out is None:
                return None
            return {b: (out[k], lbs[b]) for k, b in enumerate(group)}
        finally:  # the two-agent search's share included once
            s.stats.time_low_level_s = before + time.perf_counter() - t

    def child(self, node: CTNode, a: int, new_cons, cons, paths, lbs, table: ConflictTable):
        """The child of ``node`` that replans ``a``'s meta-agent under its members' constraints
        and ``new_cons``: (child, its paths, its conflict table), or None."""
        s = self.search
        group = self.group[a]
        goals = s.instance.goals
        tables = {
            b: ConstraintTable(cons.get(b, []) + [c for c in new_cons if c.agent == b], int(goals[b])) for b in group
        }
        joint = self.plan(group, tables, paths)
        if joint is None:
            return None
        new_paths = list(paths)
        for b in group:
            new_paths[b] = np.asarray(joint[b][0], dtype=np.int32)
        t = time.perf_counter()
        rows = {b: self.row(new_paths, b) for b in group}
        child_table = table
        for b in group:
            child_table = child_table.with_row(b, *rows[b])
        s.stats.time_conflicts_s += time.perf_counter() - t
        cost = node.cost + sum(arrival(new_paths[b]) - arrival(paths[b]) for b in group)
        lb = node.lb + sum(joint[b][1] - lbs[b] for b in group)
        child = s._new_node(node, a, new_cons, new_paths[a], rows[a], joint[a][1], cost, lb, child_table, new_paths)
        child.extra = tuple((b, new_paths[b], rows[b], joint[b][1]) for b in group if b != a)
        return child, new_paths, child_table

    def count_split(self, c: Conflict) -> None:
        """Count a split between two groups; past ``bound`` splits, when the two together stay
        within ``max_size`` agents, merge them and restart."""
        gi, gj = self.group[c.i], self.group[c.j]
        key = (gi, gj) if gi < gj else (gj, gi)
        n = self._split_counts.get(key, 0) + 1
        self._split_counts[key] = n
        if n > self.bound and len(gi) + len(gj) <= self.max_size:
            members = tuple(sorted(gi + gj))
            if not any(set(bad) <= set(members) for bad in self._no_merge):
                raise Restart(members)

    def unmerge(self, members: tuple[int, ...]) -> None:
        """Back to single agents for ``members`` (a joint search ran out of nodes), never merged
        again."""
        for b in members:
            self.group[b] = (b,)
        self._no_merge.add(members)
        self.search.stats.unmerges += 1
        self._restarted()

    def merge(self, members: tuple[int, ...]) -> None:
        for b in members:
            self.group[b] = members
        self.search.stats.merges += 1
        self._restarted()

    def _restarted(self) -> None:
        if self.search.record_tree:
            self.search.nodes = []  # the tree recorded is the last restart's


__all__ = ["MetaAgents", "Restart"]
