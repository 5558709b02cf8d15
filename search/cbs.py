"""Conflict-Based Search and focal CBS (the paper's Algorithm 1, i.e. BCBS(w, 1)).

Constraint-tree nodes are stored persistently (``search.tree``): a node keeps its parent, the
new constraints, the replanned agent's new path and that agent's conflict row; the rest is
rebuilt by one walk to the root when it is expanded. The low level is ``search.kernels``'s,
chosen once when the search is built.

Low level: SIPP by default (landmarks by segments), then, with ``cat`` and when SIPP's path has
conflicts, the search for fewer among paths of SIPP's cost (space-time, states with as many
conflicts as SIPP's path pruned, bounded by ``Budgets.cat_budget``); or space-time A*
throughout (``low_level="astar"``: exact lexicographic (cost, conflicts), the reference). Both
return cost-optimal paths under the node's constraints (tested against each other and a
brute-force search).

- CBS: best-first on cost (flowtime = sum of arrival times); ties by fewer conflicting pairs,
  then generation order. Optimal.
- Focal CBS: OPEN by cost, FOCAL = {cost <= w * LB} ordered by a pluggable focal heuristic psi
  (``search.heuristics``), where LB is the lowest cost in OPEN. When LB rises, the nodes whose
  cost now fits join FOCAL from a cost-ordered waiting heap, nothing is rebuilt. The returned
  solution costs at most w times the optimum; w = inf puts all of OPEN in FOCAL.

Conflicts: the earliest one (``search.conflicts``); vertex constraints for endpoint overlaps,
motion constraints otherwise; only the constrained agent is replanned, and only its conflict row
is recomputed (O(M T)). The root's table and each child's row come from ``search.conflicts``
with the NumPy backend by default (a row is screened by bounding circles first; at the sizes of
a search this beats a jitted call, and nothing is compiled inside the clock);
``detector_backend="jax"`` or ``"auto"`` use the vmapped kernels.

How the options work:

- ``cat``: the low level breaks ties among cost-optimal paths by fewest conflicts with the
  other agents' current paths (``search.cat``); ``prioritize``: cardinal, then
  semi-cardinal conflicts first (ICBS; MDDs from ``search.mdd``), else the earliest;
  ``bypass``: a child that keeps the cost and has fewer conflicting pairs gives its path to
  the parent instead of branching (ICBS).
- ``split``: ``standard``; ``disjoint`` (a positive and a negative constraint,
  ``search.splitting``); ``biclique`` (i avoids a set of places or moves, j a set each of
  which conflicts with every one of i's); ``hybrid`` (disjoint, except that a pair already
  split on ``Budgets.hybrid_after`` times on a node's branch gets bicliques); ``adaptive`` (disjoint,
  except for the pairs one of whose WDG two-agent searches ran out of nodes, which get
  bicliques there and in their own two-agent searches: a pair that fills its search limit
  most likely makes a plateau of equal-cost nodes). Every split is sound and complete, so
  the search stays optimal.
- ``target``: target reasoning (CBSH2-RTC): a conflict with an agent a resting at its goal
  from t is split into "a arrives after t" and "the other agent avoids everything that
  conflicts with a at its goal, for good from t" (``search.constraints.LengthConstraint``,
  ``ClearFrom``); it takes precedence over ``split`` for the conflicts it applies to.
- ``wdg``: the weighted-dependency-graph heuristic (CBSH2; ``search.wdg``): OPEN by cost + h,
  h computed when a node is first taken from OPEN; optimal CBS only. Its two-agent searches
  skip the conflict-avoidance tie-break unless ``wdg_pair_cat`` (1.5x to 12x the CT nodes
  in 60 s on the Maze 12 timeouts with it) and answer a pair from an ancestor's optimal pair
  of paths where they still fit unless not ``wdg_reuse``.
- ``deeper``: nodes of equal f and equal conflicting pairs leave OPEN deepest first, which
  reaches a solution sooner once the lower bound stands at the optimum over a plateau.
- ``sipp_cache``: SIPP's answers and the MDDs kept by (start, goal, the constraints'
  content), shared with WDG's two-agent searches; the tree is the same without it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np

from search import highlevel
from search.astar import SearchStats
from search.cat import path_conflicts
from search.choice import ConflictChoice, ConflictLabels
from search.conflicts import Conflict, ConflictDetector, ConflictTable
from search.constraints import ConstraintTable
from search.errors import InputError
from search.heuristics import Candidate, DepthConflicts, FocalHeuristic
from search.joint import JointBudget
from search.kernels import choose_kernels
from search.lru import LRU
from search.merging import MetaAgents, Restart
from search.options import CBSOptions, resolve
from search.result import INFEASIBLE, SOLVED, TIMEOUT, PlanResult, Stats
from search.selection import load_ranker
from search.splitting import DisjointSplitter, standard_constraints
from search.subsearch import Deadline, SubSearches
from search.tree import CTNode, FocalLog, SearchTree, arrival, collect
from search.wdg import WeightedDependencyGraph

INF = math.inf
# the options (``search.options.CBSOptions``; the low levels, SIPP and space-time A*, both
# cost-optimal under the same constraints) and their presets are declared in search.options


@dataclasses.dataclass(frozen=True)
class Budgets:
    """The search's sizes and budgets, given as ``ConflictBasedSearch(..., budgets=Budgets(...))``
    (its sub-searches take the same). None is a ``CBSOptions`` field: whatever their values, CBS
    stays optimal and the bounded searches within their bound."""

    # SIPP low level with ``cat``: the search for the fewest conflicts among the cost-optimal
    # paths stops after this many expansions and keeps SIPP's path (optimal, not least-conflict)
    cat_budget: int = 2000
    sipp_cache: int = 30_000  # SIPP's paths kept by (start, goal, constraints)
    mdd_cache: int = 4096  # MDDs kept (least recently used dropped): memory stays bounded
    children_cache: int = 2048  # disjoint and biclique splits' children kept (search.splitting)
    hybrid_after: int = 8  # with ``hybrid``: splits of one pair on a node's branch before bicliques
    best_first_every: int = 8  # focal search at w = inf: every n-th expansion takes OPEN's best
    pair_node_limit: int = 64  # WDG's two-agent searches stop after this many CT nodes


DEFAULT_BUDGETS = Budgets()


class ConflictBasedSearch:
    """CBS (``w=None``) or focal CBS (``w`` in [1, inf]) with focal heuristic ``psi``, run with
    the options of ``search.options.CBSOptions`` (how each works: this module's docstring).
    ``initial_constraints`` (agent -> constraints) bind every node of the search, and
    ``initial_paths`` (optimal under them) replace the root's low-level calls: the two-agent
    searches of ``wdg`` use both."""

    name = "cbs"
    uses_psi = True  # FOCAL ordered by psi (ECBS and EECBS have their own order)

    def __init__(
        self,
        instance,
        w: float | None = None,
        psi: FocalHeuristic | None = None,
        time_limit: float = 60.0,
        node_limit: int | None = None,
        record_tree: bool = False,
        seed: int = 0,
        options: CBSOptions | str | None = None,
        initial_constraints: dict[int, list] | None = None,
        initial_paths: list | None = None,
        labels: ConflictLabels | None = None,
        budgets: Budgets = DEFAULT_BUDGETS,
        _parts: tuple | None = None,
        **changes,
    ):
        """``options``: a ``search.options.CBSOptions`` or a preset's name (default: the preset of
        optimal CBS, ``strongest``, or of focal CBS, ``icbs``); ``changes``: fields of it to
        replace, ``ConflictBasedSearch(inst, wdg=False)``. ``labels``: collect each split node's
        conflict features and oracle scores there (``search.choice.ConflictLabels``, for training
        a conflict ranker); ``budgets``: the search's sizes and budgets (``Budgets``)."""
        if w is not None and not (w >= 1):
            raise ValueError(f"w must be in [1, inf], got {w}")
        opts = resolve(self._planner_name(w), options, **changes)
        self.options = opts
        self.budgets = budgets
        self.instance = instance
        self.w = w
        self.psi = psi if psi is not None else (DepthConflicts() if w is not None else None)
        self.time_limit = time_limit
        self.node_limit = node_limit
        self.record_tree = record_tree
        self._focal_log: FocalLog | None = None  # set by a recorded focal search
        self.seed = seed
        self._hard: set[tuple[int, int]] = set()  # the pairs split on bicliques (adaptive)
        self._h: dict[int, list[int]] = {}  # hop distances to a vertex
        if _parts is not None:  # shared with an earlier search on the same instance
            self.kernels, self._splitter, self.detector, self._h = _parts
        else:
            self.detector = ConflictDetector.for_instance(instance, backend=opts.detector_backend)
            # the low level, chosen once (search.kernels): the reference or the compiled core
            self.kernels = choose_kernels(instance, opts.core, self.detector, self.dist_to)
            splits = opts.split != "standard" or opts.target
            self._splitter = DisjointSplitter(instance, self.kernels, budgets.children_cache) if splits else None
        self.m = instance.num_agents
        self.adj = instance.roadmap.adjacency
        self._initial = initial_constraints or {}
        self._initial_paths = initial_paths
        # two-agent searches for WDG's weights and a meta-agent's CBS, on sub-instances
        self.subs = SubSearches(self, ConflictBasedSearch)
        self._wdg = (
            WeightedDependencyGraph(self.subs.pair, opts.wdg_reuse, budgets.pair_node_limit) if opts.wdg else None
        )
        self._pair_cat = opts.wdg_pair_cat
        # its collaborators: conflict choice (ICBS's rule or a ranker; labelling) and meta-agents
        ranker = load_ranker(opts.conflict_ranker) if opts.conflict_ranker else None
        self.choice = ConflictChoice(self, ranker, labels, mdd_cache=budgets.mdd_cache)
        self.meta = MetaAgents(self, opts.merge)
        self.ll_stats = SearchStats()
        self.stats = Stats()
        self._sipp_cache: LRU | None = LRU(budgets.sipp_cache) if opts.sipp_cache else None
        self._next_id = 0
        self.nodes: list[CTNode] = []
        self._final_lb: float | None = None  # the lower bound the loop proved (search.highlevel)

    def _planner_name(self, w) -> str:
        """Which planner's options apply (``search.options``): subclasses name their own."""
        return self.name if self.name != "cbs" else ("cbs" if w is None else "focal")

    def dist_to(self, v: int) -> list[int]:
        """Hop distances to vertex ``v`` (cached)."""
        if v not in self._h:
            self._h[v] = self.instance.roadmap.hop_distances_to(v).tolist()
        return self._h[v]

    def h(self, agent: int) -> list[int]:
        return self.dist_to(int(self.instance.goals[agent]))

    def low_level(self, agent: int, table: ConstraintTable, paths: Sequence):
        """(path, lower bound) for ``agent`` under ``table``, or None. ``paths``: the other
        agents' current paths (for the conflict-avoidance table)."""
        s, g = int(self.instance.starts[agent]), int(self.instance.goals[agent])
        k = self.kernels
        cat = k.cat(paths, agent) if self.options.cat and self.m > 1 else None
        if self.options.low_level == "astar":
            path = k.astar(s, g, table, self.ll_stats, cat)
        else:
            path = self._fewer_conflicts(
                self._sipp(s, g, table),
                cat,
                lambda cost, have: k.astar(s, g, table, self.ll_stats, cat, self.budgets.cat_budget, cost, have),
            )
        return None if path is None else (path, float(arrival(path)))

    def _fewer_conflicts(self, path, cat, search):
        """SIPP's ``path``, or one of its cost with fewer conflicts with the other agents' paths:
        ``search(cost, have)`` looks for one below ``have`` conflicts (None when it finds none or
        runs out of its budget)."""
        if path is None or cat is None:
            return path
        have = path_conflicts(cat, path)
        if have > 0:
            cut = self.ll_stats.cutoffs
            fewer = search(arrival(path), have)
            if fewer is not None:
                path = fewer
            self.stats.cat_cutoffs += self.ll_stats.cutoffs - cut
        return path

    def _sipp(self, s: int, g: int, table: ConstraintTable):
        """SIPP's path from ``s`` to ``g`` under ``table``, or None: a pure function of the
        endpoints and of the constraints' content, so it is kept (``Budgets.sipp_cache`` entries, least
        recently used dropped) and shared with the two-agent searches of ``wdg``, which meet the
        same constraint sets again and again. The search is the same with or without it."""

        def search():
            return self.kernels.sipp(s, g, table, self.ll_stats)

        if self._sipp_cache is None:
            return search()
        key = (s, g, table.content())
        cache = self._sipp_cache
        hits = cache.hits
        path = cache.get(key, search)
        self.stats.low_level_reuses += cache.hits - hits
        return path

    def _timed_low_level(self, agent, table, paths):
        t = time.perf_counter()
        try:
            return self.low_level(agent, table, paths)
        finally:
            self.stats.time_low_level_s += time.perf_counter() - t

    def _new_node(self, parent, agent, constraints, path, row, agent_lb, cost, lb, table: ConflictTable, paths):
        """A node, not yet part of the tree (``_commit`` gives it an id and records it)."""
        t = time.perf_counter()
        num, fp = self.kernels.summary(table)
        conflict = None if fp is None else self.detector._conflict(paths, *fp)
        self.stats.time_conflicts_s += time.perf_counter() - t
        return CTNode(-1, parent, agent, constraints, path, row, agent_lb, cost, lb, num, conflict)

    def _commit(self, node: CTNode) -> CTNode:
        node.id = self._next_id
        self._next_id += 1
        self.stats.nodes_generated += 1  # nodes of the tree (children a bypass discards are not)
        if self.record_tree:
            self.nodes.append(node)
        return node

    def root(self) -> CTNode | None:
        paths: list = [None] * self.m
        lbs: list = [None] * self.m
        for a in range(self.m):
            if paths[a] is not None:  # planned with its meta-agent
                continue
            group = self.meta.group[a]
            if self._initial_paths is not None:
                r = (self._initial_paths[a], float(arrival(self._initial_paths[a])))
            elif len(group) > 1:
                tables = {b: ConstraintTable(self._initial.get(b, ()), int(self.instance.goals[b])) for b in group}
                joint = self.meta.plan(group, tables, paths)
                if joint is None:
                    return None
                for b in group:
                    paths[b], lbs[b] = joint[b]
                continue
            else:
                r = self._timed_low_level(
                    a, ConstraintTable(self._initial.get(a, ()), int(self.instance.goals[a])), paths
                )
            if r is None:
                return None
            paths[a] = r[0]
            lbs[a] = r[1]
        t = time.perf_counter()
        table = self.meta.masked(self.kernels.table(paths))
        self.stats.time_conflicts_s += time.perf_counter() - t
        cost = sum(arrival(p) for p in paths)
        given = tuple(c for a in sorted(self._initial) for c in self._initial[a])
        node = self._commit(self._new_node(None, -1, given, None, None, None, cost, float(sum(lbs)), table, paths))
        node.root_paths, node.root_table, node.root_lbs = paths, table, lbs
        return node

    def split(self, c: Conflict, paths, node: CTNode | None = None) -> list[tuple[tuple, int]]:
        """``(new constraints, replanned agent)`` per child (``node``: the node split, whose
        branch ``hybrid`` counts)."""
        if self.options.target and self._splitter is not None:
            goals = self.instance.goals
            kids = self._splitter.target_children(c, arrival(paths[c.i]), arrival(paths[c.j]), goals[c.i], goals[c.j])
            if kids is not None:
                return kids
        mode, pair = self.options.split, (min(c.i, c.j), max(c.i, c.j))
        if mode == "hybrid":
            n, times = node, 0
            while n is not None and times < self.budgets.hybrid_after:
                times += n.pair == pair
                n = n.parent
            mode = "biclique" if times >= self.budgets.hybrid_after else "disjoint"
        elif mode == "adaptive":
            mode = "biclique" if pair in self._hard else "disjoint"
        if mode == "biclique" and self._splitter is not None:
            s_i, s_j = int(self.instance.starts[c.i]), int(self.instance.starts[c.j])
            return self._splitter.biclique_children(c, self.dist_to(s_i), self.dist_to(s_j))
        if mode == "disjoint" and self._splitter is not None:
            return self._splitter.children(c)
        return [((con,), con.agent) for con in standard_constraints(c)]

    def _children(self, node: CTNode, conflict: Conflict, paths, cons, lbs, table: ConflictTable):
        """The children that splitting ``node`` on ``conflict`` makes (not yet in the tree), their
        full solutions and conflict tables, and how many children the split asked for (those
        whose agent has no path under the new constraints are left out)."""
        children, child_paths, child_tables = [], [], []
        pair = (min(conflict.i, conflict.j), max(conflict.i, conflict.j))
        splits = self.split(conflict, paths, node)
        for new_cons, a in splits:
            self._check_deadline()
            if len(self.meta.group[a]) > 1:
                made = self.meta.child(node, a, new_cons, cons, paths, lbs, table)
                if made is not None:
                    made[0].pair = pair
                    children.append(made[0])
                    child_paths.append(made[1])
                    child_tables.append(made[2])
                continue
            ct = ConstraintTable(cons.get(a, []) + [c for c in new_cons if c.agent == a], int(self.instance.goals[a]))
            r = self._timed_low_level(a, ct, paths)
            if r is None:
                continue
            path, alb = r
            path = np.asarray(path, dtype=np.int32)  # compact: 4 bytes per step
            new_paths = list(paths)
            new_paths[a] = path
            t = time.perf_counter()
            row = self.meta.row(new_paths, a)
            child_table = table.with_row(a, *row)
            self.stats.time_conflicts_s += time.perf_counter() - t
            cost = node.cost - arrival(paths[a]) + arrival(path)
            lb = node.lb - lbs[a] + alb
            child = self._new_node(node, a, new_cons, path, row, alb, cost, lb, child_table, new_paths)
            child.pair = pair
            children.append(child)
            child_paths.append(new_paths)
            child_tables.append(child_table)
        return children, child_paths, child_tables, len(splits)

    def expand(self, node: CTNode, gathered=None) -> tuple[list[CTNode], list, list[ConflictTable]]:
        """The children of ``node``, their full solutions and conflict tables (with bypass, the
        children of the node that adopted the better paths). ``gathered``: ``node``'s collected
        solution and table, when already at hand (``SubSearches.node_h``)."""
        while True:
            if gathered is not None:
                (paths, rows, cons, lbs, root, owners), table = gathered
                gathered = None
            else:
                paths, rows, cons, lbs, root, owners = collect(node, self.m)
                t = time.perf_counter()
                table = root.root_table.with_rows(rows)
                self.stats.time_conflicts_s += time.perf_counter() - t
            conflict, rank = self.choice.choose(node, table, paths, cons, owners, lbs)
            if self.meta.bound:
                self.meta.count_split(conflict)
            children, child_paths, child_tables, _ = self._children(node, conflict, paths, cons, lbs, table)
            self.stats.nodes_expanded += 1
            if self.options.bypass and rank < 2:
                better = [
                    k for k, c in enumerate(children) if c.cost == node.cost and c.num_conflicts < node.num_conflicts
                ]
                if better:
                    k = min(better, key=lambda k: children[k].num_conflicts)
                    c = children[k]
                    by = self._new_node(
                        node, c.agent, (), c.path, c.row, c.agent_lb, c.cost, c.lb, child_tables[k], child_paths[k]
                    )
                    by.extra = c.extra
                    node.closed = True
                    node = self._commit(by)
                    self.stats.bypasses += 1
                    if node.conflict is None:
                        return [node], [child_paths[k]], [child_tables[k]]
                    continue
            return [self._commit(c) for c in children], child_paths, child_tables

    def _check_deadline(self):
        if time.perf_counter() > self._deadline:
            raise Deadline

    def score(self, nodes, paths_list, tables) -> list[tuple]:
        assert self.psi is not None  # focal searches only
        t = time.perf_counter()
        keys = self.psi.score(
            [
                Candidate(
                    n.id,
                    n.depth,
                    n.cost,
                    n.num_conflicts,
                    p,
                    n.lb,
                    n.agent,
                    -1 if n.parent is None else n.parent.id,
                    tb.earliest,
                    tb.endpoint,
                )
                for n, p, tb in zip(nodes, paths_list, tables)
            ]
        )
        self.stats.time_heuristic_s += time.perf_counter() - t
        if not isinstance(keys, (list, tuple)) or len(keys) != len(nodes):
            n = len(keys) if isinstance(keys, (list, tuple)) else type(keys).__name__
            name = getattr(self.psi, "name", type(self.psi).__name__)
            raise InputError("heuristic", f"{name}.score gave {n} keys for {len(nodes)} candidates (one each)")
        return list(keys)

    def warm_up(self) -> None:
        """One-time work before the clock: the focal heuristic's (compiling a model for this
        instance's shapes). The conflict detector runs NumPy by default and needs none (the JAX
        backends compile per shape bucket on first use)."""
        t = time.perf_counter()
        if self.psi is not None:
            self.psi.warm_up(self.instance)
        self.stats.time_warmup_s += time.perf_counter() - t

    def solve(self) -> PlanResult:
        self.warm_up()
        t0 = time.perf_counter()
        self._deadline = t0 + self.time_limit
        status, node = INFEASIBLE, None
        try:
            if self._initial_paths is None and self.instance.unreachable_agents():
                status = INFEASIBLE
            else:
                while True:
                    try:
                        root = self.root()
                        if root is not None:
                            if self.psi is not None:
                                self.psi.reset(self.instance, np.random.default_rng(self.seed))
                            status, node = self._best_first(root) if self.w is None else self._focal(root)
                        break
                    except Restart as r:  # merge and restart: a new root with the meta-agent
                        self.meta.merge(r.members)
                    except JointBudget as b:  # a meta-agent too hard to plan jointly: split it again
                        self.meta.unmerge(b.args[0])
        except Deadline:
            status = TIMEOUT
        s = self.stats
        s.time_s = time.perf_counter() - t0
        s.low_level_calls, s.low_level_expansions = self.ll_stats.calls, self.ll_stats.expansions
        s.joint_calls, s.joint_expansions = self.meta.stats.calls, self.meta.stats.expansions
        s.time_other_s = max(0.0, s.time_s - s.time_low_level_s - s.time_conflicts_s - s.time_heuristic_s)
        tree = SearchTree(self.nodes, self.m, self._focal_log) if self.record_tree else None
        # the focal heuristic, where FOCAL is ordered by psi (ECBS and EECBS order it themselves)
        psi = getattr(self.psi, "name", type(self.psi).__name__) if self.uses_psi and self.w is not None else None
        if status == SOLVED:
            assert node is not None
            paths = [list(map(int, p)) for p in collect(node, self.m)[0]]
            if tree is not None:
                tree.solution_id = node.id
            return PlanResult(
                SOLVED,
                self.name,
                paths,
                s,
                self.w,
                node.cost,
                max(arrival(p) for p in paths),
                self._final_lb,
                tree,
                heuristic=psi,
            )
        # unsolved: the lower bound the search proved (a timeout's optimality gap), if it got past the root
        lb = None if status == INFEASIBLE else self._final_lb
        return PlanResult(status, self.name, None, s, self.w, lower_bound=lb, tree=tree, heuristic=psi)

    def _limits(self) -> bool:
        self._check_deadline()
        return self.node_limit is not None and self.stats.nodes_expanded >= self.node_limit

    # the high-level loops (search.highlevel), as methods: a subclass may replace one
    _best_first = highlevel.best_first
    _focal = highlevel.focal

    def focal_key(self, nodes, paths_list, tables):
        return self.score(nodes, paths_list, tables)


def cbs(instance, **kw) -> PlanResult:
    """Optimal CBS (the instance checked first: ``Instance.check``; an unreachable goal is
    reported as infeasible, where ``search.plan`` refuses it)."""
    return ConflictBasedSearch(instance.check(), w=None, **kw).solve()


def focal_cbs(instance, w: float = INF, psi: FocalHeuristic | None = None, **kw) -> PlanResult:
    """Focal CBS (Algorithm 1) with suboptimality bound ``w`` and focal heuristic ``psi`` (the
    instance checked first, as for ``cbs``)."""
    s = ConflictBasedSearch(instance.check(), w=w, psi=psi or DepthConflicts(), **kw)
    s.name = "focal"
    return s.solve()


__all__ = [
    "Budgets",
    "CTNode",
    "ConflictBasedSearch",
    "FocalLog",
    "SearchTree",
    "cbs",
    "collect",
    "focal_cbs",
]
