"""Searches on sub-instances of a constraint-tree search: two-agent CBS for the weights of
WDG's heuristic (``search.wdg``), and CBS on a meta-agent's members alone (``search.merging``).

Each runs under the constraints the members have at the node asked about, with the parent's
options less those that do not apply to it (no WDG, no merging, no ranker; the conflict-avoidance
tie-break only with ``wdg_pair_cat``; bicliques for a pair that ran out of nodes before, with
``adaptive`` splitting), within the parent's deadline. They share the parent's SIPP and MDD
caches, and per set of agents their sub-instance, low level, splitter and detector.
"""

from __future__ import annotations

import dataclasses
import math
import time

from search.result import INFEASIBLE, NODE_LIMIT, SOLVED, TIMEOUT
from search.tree import CTNode, collect


class Deadline(Exception):
    """The search's time limit passed (inside a sub-search or a joint search)."""


class SubSearches:
    """The sub-searches of ``search``; ``make`` builds one (``search.cbs.ConflictBasedSearch``)."""

    def __init__(self, search, make):
        self.search = search
        self.make = make
        # (i, j) or a meta-agent's members -> (their instance alone, its parts)
        self._parts: dict[tuple[int, ...], tuple] = {}

    def node_h(self, node: CTNode) -> tuple[float, tuple]:
        """WDG's h for ``node`` and what it gathered (``collect`` and the conflict table), which
        ``expand`` reuses when the node is expanded at once."""
        s = self.search
        assert s._wdg is not None
        t = time.perf_counter()
        try:
            gathered = collect(node, s.m)
            paths, rows, cons, lbs, root, owners = gathered
            table = root.root_table.with_rows(rows)
            ancestors, n = set(), node
            while n is not None:
                ancestors.add(n.id)
                n = n.parent
            h = s._wdg(table.earliest, paths, cons, owners, ancestors, lbs)
            s.stats.pair_reuses = s._wdg.stats.pair_reuses
            return h, (gathered, table)
        finally:
            s.stats.time_heuristic_s += time.perf_counter() - t

    def own_optima(self, i: int, j: int, paths):
        """The two agents' paths as a two-agent search's root (each its own optimum), or None
        (the search plans them): a meta-agent member's path is jointly optimal, not its own."""
        group = self.search.meta.group
        return [paths[i], paths[j]] if len(group[i]) == len(group[j]) == 1 else None

    def pair(self, i: int, j: int, cons: dict, paths, node_limit: int) -> tuple:
        """Two-agent CBS for agents i and j under their constraints here (WDG's weights): (solved,
        its optimum or a proven lower bound (inf when no solution exists), nodes expanded, the
        optimal pair of paths when solved)."""
        return self.run((i, j), cons, node_limit, self.own_optima(i, j, paths))

    def run(self, agents: tuple[int, ...], cons: dict, node_limit: int, initial=None) -> tuple:
        """CBS for ``agents`` alone under their constraints here, as ``pair`` answers;
        ``initial``: their own optimal paths, or None (the search plans them)."""
        parent = self.search
        opts = parent.options
        pair = len(agents) == 2
        i, j = agents[0], agents[1]
        ctx = self._parts.get(agents)
        sub = ctx[0] if ctx is not None else parent.instance.with_agent_subset(list(agents))
        given = {
            k: [dataclasses.replace(c, agent=k) for c in cons.get(a, [])] for k, a in enumerate(agents) if a in cons
        }
        adaptive = opts.split == "adaptive"
        pair_split = "biclique" if pair and (i, j) in parent._hard else ("disjoint" if adaptive else opts.split)
        s = self.make(
            sub,
            time_limit=max(parent._deadline - time.perf_counter(), 1e-6),
            node_limit=node_limit,
            options=opts.replace(
                cat=opts.cat and opts.wdg_pair_cat,
                wdg=False,
                deeper=False,
                split=pair_split,
                merge=0,
                conflict_ranker="",
            ),
            initial_constraints=given,
            initial_paths=initial,
            budgets=parent.budgets,
            _parts=None if ctx is None else ctx[1],
        )
        if ctx is None:
            self._parts[agents] = (sub, (s.kernels, s._splitter, s.detector, parent._h))
            s._h = parent._h
        # keyed by start and goal: one cache of each for every search
        s._sipp_cache, s.choice.by_content = parent._sipp_cache, parent.choice.by_content
        r = s.solve()
        st, sub_st = parent.stats, s.stats
        st.pair_searches += 1
        st.low_level_reuses += sub_st.low_level_reuses
        st.time_low_level_s += sub_st.time_low_level_s
        st.time_conflicts_s += sub_st.time_conflicts_s
        parent.ll_stats.calls += s.ll_stats.calls
        parent.ll_stats.expansions += s.ll_stats.expansions
        if r.status == TIMEOUT:
            raise Deadline
        if adaptive and pair and r.status == NODE_LIMIT:
            parent._hard.add((i, j))  # a plateau of equal-cost nodes, most likely
        if r.status == SOLVED:
            assert r.flowtime is not None
            return True, float(r.flowtime), sub_st.nodes_expanded, r.paths
        if r.status == INFEASIBLE:
            return True, math.inf, sub_st.nodes_expanded, None
        return False, s._final_lb, sub_st.nodes_expanded, None


__all__ = ["Deadline", "SubSearches"]
