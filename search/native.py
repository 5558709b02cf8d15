"""The compiled low level (``search._core``, built by ``pip install``) behind the interfaces of
``search.astar`` and ``search.sipp``.

``LowLevel(instance)`` holds one roadmap's arrays; its ``sipp`` and ``fewest_conflicts`` return
what ``search.sipp.sipp`` and ``search.astar.space_time_astar`` (with a conflict-avoidance table)
return, path for path and expansion for expansion (``tests/test_native.py``). The Python
implementations stay the reference: ``CBSOptions(core="python")`` runs them.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from typing import Any

import numpy as np

from search.astar import SearchStats
from search.conflicts import ConflictTable
from search.constraints import ConstraintTable
from search.joint import MAX_NODES, JointBudget, earliest_arrival, stuck_at_start, time_horizon
from search.roadmap import UNREACHABLE
from search.sipp import join_segments

_core: Any
try:
    import search._core as _core
except ImportError:  # a source tree that was never built: only the reference runs
    _core = None

MODEL_CODES = {"swept": 0, "kinematic": 1, "graph": 2}
_U = int(UNREACHABLE)
# per roadmap: its compiled graph and its hop-distance arrays, shared by every search on it (the
# two-agent searches of WDG run on sub-instances of the same roadmap)
_SHARED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def available() -> bool:
    """Whether the compiled extension was built (``pip install -e .`` builds it)."""
    return _core is not None


def table_counts(earliest: np.ndarray, endpoint: np.ndarray, agent: int = -1) -> tuple[int, int, int, int, int]:
    """Of a conflict table (``[M, M]`` int32 earliest steps, bool endpoint flags): ``(conflicting
    pairs, agents in a conflict, the conflicts of ``agent`` (0 when it is -1), the earliest
    conflicting step (``NO_CONFLICT`` when none), endpoint pairs)``, in one compiled pass."""
    e = np.ascontiguousarray(earliest, np.int32)
    return _core.table_counts(e, np.ascontiguousarray(endpoint, np.bool_), int(agent))


class LowLevel:
    """The compiled searches on one instance's roadmap."""

    def __init__(self, instance):
        if _core is None:
            raise RuntimeError("search._core is not built: reinstall with 'pip install -e .'")
        rm = instance.roadmap
        shared = _SHARED.get(rm)
        if shared is None:
            csr = rm.csr
            shared = _SHARED[rm] = [_graph(rm), {}, (csr != csr.T).nnz == 0, None]
        self.graph, self._dist, self._symmetric = shared[:3]
        self._shared = shared
        self.n = rm.num_vertices
        self.adj = rm.adjacency
        self.model = MODEL_CODES[instance.conflict_model]
        self.radii = [float(r) for r in instance.radii]
        self._roadmap = rm
        self._detector = None

    # ---- conflicts (``ConflictDetector`` with its NumPy backend) ------------------------------
    @property
    def detector(self):
        if self._detector is None:
            self._detector = _core.Detector(self.graph, self.radii, self.model)
        return self._detector

    def row(self, paths: Sequence, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``ConflictDetector.row``: agent ``k`` against all others."""
        return self.detector.row(paths, k)

    def table(self, paths: Sequence) -> ConflictTable:
        """``ConflictDetector.table``: every pair's earliest conflict."""
        return ConflictTable(*self.detector.table(paths))

    @staticmethod
    def summary(table: ConflictTable) -> tuple[int, tuple[int, int, int, bool] | None]:
        """``(table.num_conflicting_pairs, table.first_pair())``."""
        return _core.table_summary(table.earliest, table.endpoint)

    # ---- MDDs and distances ---------------------------------------------------------------------
    def mdd(self, start: int, goal: int, table: ConstraintTable, cost: int) -> tuple[int, ...]:
        """``singletons(mdd_levels(...))`` of the agent's MDD at arrival ``cost``."""
        h = self.dist(goal)
        return _core.mdd_singletons(self.graph, self._table(table, goal, h), h, start, goal, cost, _U)

    @property
    def grid(self):
        """The roadmap's vertices in cells (built on first use, shared like the graph)."""
        if self._shared[3] is None:
            self._shared[3] = _core.Grid(self.graph)
        return self._shared[3]

    def moves_conflicting(self, u: int, v: int, rsum: float) -> list:
        """The moves (u', v'), waits included, that conflict with u -> v in one step, in the
        order of ``DisjointSplitter``'s moves (geometric models)."""
        return _core.moves_conflicting(self.graph, self.grid, u, v, rsum, self.model)

    def moves_near(self, v: int, rsum: float) -> list:
        """The moves (u', v'), not waits, passing within ``rsum`` of vertex ``v``, in order."""
        return _core.moves_near(self.graph, self.grid, v, rsum)

    def reduced(self, table: ConstraintTable, goal: int) -> np.ndarray:
        """``table.reduced_distances`` as `[N]` int64 (kept on the table, as the list is)."""
        r = table._reduced_np
        if r is None:
            tb = self._table(table, goal, self.dist(goal))
            r = table._reduced_np = _core.reduced_distances(self.graph, tb, goal, _U)
        return r

    def dist(self, v: int) -> np.ndarray:
        """`[N]` int64 hop distances to ``v`` (cached)."""
        d = self._dist.get(v)
        if d is None:
            if self._symmetric:
                d = _core.hop_distances(self.graph, v, _U)
            else:
                d = self._roadmap.hop_distances_to(v).astype(np.int64)
            self._dist[v] = d
        return d

    def cat(self, paths: Sequence, agent: int):
        """The other agents' paths as the compiled conflict-avoidance table."""
        return _core.Cat(self.graph, paths, agent, self.radii, self.model)

    def reserved(self, start: int, goal: int, paths: Sequence, agent: int, stats: SearchStats, deadline: float):
        """``search.astar.reserved_astar`` against the other agents' ``paths``: the same path, or None."""
        stats.calls += 1
        cat = _core.Cat(self.graph, paths, agent, self.radii, self.model)
        try:
            path, expansions = _core.reserved_astar(self.graph, cat, self.dist(goal), start, goal, _U, deadline)
        except TimeoutError:
            stats.expansions += 1
            raise
        stats.expansions += expansions
        return path

    def _table(self, table: ConstraintTable, goal: int, h: np.ndarray):
        """The compiled form of ``table`` (built once per table and roadmap)."""
        kept = table._compiled
        if kept is not None and kept[0] is self.graph and kept[1] == goal:
            return kept[2]
        tb = _core.Table(table, self.n, goal, h, self.dist)
        table._compiled = (self.graph, goal, tb)
        return tb

    def fewest_conflicts(
        self,
        start: int,
        goal: int,
        table: ConstraintTable,
        cat,
        stats: SearchStats | None = None,
        max_expansions: int | None = None,
        known_cost: int | None = None,
        below: int | None = None,
    ) -> list[int] | None:
        """``space_time_astar(..., cat=...)``: among the cost-optimal paths (of ``known_cost``
        when given), one with the fewest conflicts (fewer than ``below`` when given)."""
        h = self.dist(goal)
        if stats is not None:
            stats.calls += 1
        dist = self.reduced(table, goal) if table.has_clear else h
        path, expansions, cut = _core.lex_astar(
            self.graph,
            self._table(table, goal, h),
            cat,
            h,
            dist,
            start,
            goal,
            -1 if known_cost is None else known_cost,
            -1 if below is None else below,
            -1 if max_expansions is None else max_expansions,
            _U,
        )
        if stats is not None:
            stats.expansions += expansions
            stats.cutoffs += int(cut)
        return path

    def focal(
        self,
        start: int,
        goal: int,
        table: ConstraintTable,
        w: float,
        cat,
        stats: SearchStats | None = None,
        max_expansions: int | None = None,
    ):
        """``search.astar_epsilon.focal_astar``: ``(path, f_min, conflicts)`` or None."""
        if stats is not None:
            stats.calls += 1
        h = self.dist(goal)
        r, expansions = _core.focal_astar(
            self.graph,
            self._table(table, goal, h),
            cat,
            h,
            start,
            goal,
            float(w),
            -1 if max_expansions is None else max_expansions,
            _U,
        )
        if stats is not None:
            stats.expansions += expansions
        return r

    def joint(
        self,
        starts: Sequence[int],
        goals: Sequence[int],
        tables: Sequence[ConstraintTable],
        radii: Sequence[float],
        cats=None,
        stats=None,
        check=None,
        max_nodes: int = MAX_NODES,
    ) -> list[list[int]] | None:
        """``search.joint.joint_search`` for a meta-agent's members (their radii ``radii``);
        ``JointBudget`` past ``max_nodes`` generated nodes."""
        if stats is not None:
            stats.calls += 1
        m = len(starts)
        hs = [self.dist(g) for g in goals]
        if stuck_at_start(starts, tables, hs):
            return None
        compiled = [self._table(tb, g, h) for tb, g, h in zip(tables, goals, hs)]
        rsum = [[float(radii[a]) + float(radii[b]) for b in range(m)] for a in range(m)]
        paths, expansions = _core.joint_astar(
            self.graph,
            compiled,
            hs,
            None if cats is None else list(cats),
            list(starts),
            list(goals),
            rsum,
            [earliest_arrival(tb) for tb in tables],
            time_horizon(tables),
            self.model,
            _U,
            check,
            max_nodes,
        )
        if expansions < 0:
            raise JointBudget
        if stats is not None:
            stats.expansions += expansions
        return paths

    def sipp(
        self,
        start: int,
        goal: int,
        table: ConstraintTable,
        stats: SearchStats | None = None,
        max_expansions: int | None = None,
    ) -> list[int] | None:
        """``search.sipp.sipp``: a cost-optimal path obeying ``table``, or None."""
        if stats is not None:
            stats.calls += 1
        h = self.dist(goal)
        if not table.feasible or h[start] >= _U:
            return None
        tb = self._table(table, goal, h)
        iv = _core.intervals_of(tb)
        g = self.graph
        mx = -1 if max_expansions is None else max_expansions
        counter = 0

        def segment(v0, t0, target, cap):
            nonlocal counter
            static, dist, hh = -1, h, h
            if target is not None:
                hh = dist = self.dist(target[0])
            elif table.has_clear:
                static = table.static_from
                dist = self.reduced(table, goal)
            to_v, to_t = target if target is not None else (-1, -1)
            cap = -1 if cap is None else cap
            seg, tail_from, counter = _core.sipp_segment(
                g, tb, iv, hh, dist, static, v0, t0, to_v, to_t, goal if to_v < 0 else -1, cap, counter, mx, _U
            )
            if seg is not None and tail_from >= 0:
                seg = seg + _core.tail_of(g, tb, self.reduced(table, goal) if table.has_clear else h, tail_from)
            return seg

        try:
            return join_segments(start, goal, table, segment)
        finally:
            if stats is not None:
                stats.expansions += counter


def _graph(rm):
    from search.conflicts import vertex_reach

    pos = rm.positions.tolist()
    # per successor slot (the neighbours, then the wait): half the move's length, computed as
    # the reference's bounding-disk test computes it
    half = []
    for u, nb in enumerate(rm.adjacency):
        ux, uy = pos[u]
        half.extend(0.5 * math.hypot(pos[v][0] - ux, pos[v][1] - uy) for v in nb)
        half.append(0.0)
    return _core.Graph(rm.indptr, rm.indices, pos, vertex_reach(rm).tolist(), half)


__all__ = ["LowLevel", "available"]
