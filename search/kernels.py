"""What a constraint-tree search asks of its low level, behind one interface chosen once.

``choose_kernels(instance, core, detector, dist_to)`` gives the search its implementation when
it is built: ``PythonKernels`` (the reference: ``search.sipp``, ``search.astar``,
``search.astar_epsilon``, ``search.mdd``, ``search.joint``, ``search.cat`` and the NumPy conflict
formulas) or ``CompiledKernels`` (``search.native`` over ``search._core``), which returns the same
paths, MDDs, rows and moves call for call (``tests/test_native.py``). Nothing downstream asks
which one it got.

The operations (``s``, ``g``: start and goal vertices; ``table``: a ``ConstraintTable``;
``stats``: a ``search.astar.SearchStats`` the call adds to):

- ``sipp(s, g, table, stats)``: a cost-optimal path, or None;
- ``astar(s, g, table, stats, cat=None, budget=None, known_cost=None, below=None)``: space-time
  A*; with a conflict-avoidance table, among the cost-optimal paths (of ``known_cost``) one with
  the fewest conflicts (fewer than ``below``), None past ``budget`` expansions;
- ``focal(s, g, table, w, cat, stats)``: ECBS's A*-epsilon, ``(path, f_min, conflicts)`` or None;
- ``cat(paths, agent)``: the other agents' paths as a conflict-avoidance table;
- ``mdd(s, g, table, cost)``: the singleton levels of the agent's MDD at arrival ``cost``;
- ``joint(starts, goals, tables, radii, cats, stats, check, max_nodes)``: a meta-agent's joint
  optimal paths (``search.joint``);
- ``reserved(s, g, paths, agent, stats, deadline)``: prioritized planning's space-time A*, a
  shortest path that conflicts with none of the other agents' ``paths`` (``None`` entries are
  ignored), or None; TimeoutError past ``deadline`` (``search.astar.reserved_astar``);
- ``moves_near(v, rsum)``, ``moves_conflicting(u, v, rsum)``: disjoint splitting's scans over
  every move;
- ``row(paths, k)``, ``table(paths)``, ``summary(table)``: conflict rows and tables (the
  ``ConflictDetector``'s, on the compiled core where they would run the NumPy formulas).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from search.astar import reserved_astar, space_time_astar
from search.astar_epsilon import focal_astar
from search.cat import CATFactory
from search.conflicts import (
    EPS,
    ConflictDetector,
    ConflictTable,
    ReservationTable,
    motion_conflicts,
    point_segment_dist2,
    vertex_reach,
)
from search.constraints import ConstraintTable
from search.errors import InputError
from search.joint import MAX_NODES, joint_search
from search.mdd import mdd_levels, singletons
from search.registry import CORES
from search.sipp import sipp


class PythonKernels:
    """The reference implementations, on one instance (``dist_to``: hop distances to a vertex,
    cached by the search)."""

    def __init__(self, instance, dist_to: Callable[[int], list[int]], detector: ConflictDetector):
        self.instance = instance
        self.model = instance.conflict_model
        self.adj = instance.roadmap.adjacency
        self.dist_to = dist_to
        self.detector = detector
        self._cat_factory: CATFactory | None = None
        self._positions: list | None = None
        self._reach: tuple | None = None
        rm = instance.roadmap
        self.pos = rm.positions
        n = rm.num_vertices
        # every move: the directed edges and the waits (the order of disjoint splitting's scans)
        self.mu = np.concatenate([rm.edges[:, 0], np.arange(n)]).astype(np.int64)
        self.mv = np.concatenate([rm.edges[:, 1], np.arange(n)]).astype(np.int64)

    # ---- single-agent searches --------------------------------------------------------------
    def sipp(self, s: int, g: int, table: ConstraintTable, stats):
        return sipp(self.adj, self.dist_to(g), s, g, table, stats, dist_to=self.dist_to)

    def astar(self, s: int, g: int, table: ConstraintTable, stats, cat=None, budget=None, known_cost=None, below=None):
        h = self.dist_to(g)
        return space_time_astar(
            self.adj, h, s, g, table, stats, budget, cat, self.dist_to, known_cost=known_cost, below=below
        )

    def focal(self, s: int, g: int, table: ConstraintTable, w: float, cat, stats):
        return focal_astar(self.adj, self.dist_to(g), s, g, table, w, cat, stats, dist_to=self.dist_to)

    def cat(self, paths: Sequence, agent: int):
        if self._cat_factory is None:
            self._cat_factory = CATFactory(self.instance)
        return self._cat_factory(paths, agent)

    def reserved(self, s: int, g: int, paths: Sequence, agent: int, stats, deadline: float):
        if self._reach is None:
            rm = self.instance.roadmap
            reach = vertex_reach(rm)
            self._reach = (reach, (rm.positions.tolist(), reach.tolist()), np.asarray(self.instance.radii, float))
        reach, lists, radii = self._reach
        res = ReservationTable(self.pos, radii, self.model, paths, agent, reach, lists)
        return reserved_astar(self.adj, self.dist_to(g), s, g, res, stats, deadline)

    def mdd(self, s: int, g: int, table: ConstraintTable, cost: int) -> tuple[int, ...]:
        return singletons(mdd_levels(self.adj, self.dist_to(g), s, g, table, cost, self.dist_to))

    def joint(self, starts, goals, tables, radii, cats=None, stats=None, check=None, max_nodes: int = MAX_NODES):
        if self._positions is None:
            self._positions = self.instance.roadmap.positions.tolist()
        k = len(starts)
        rsums = {(x, y): radii[x] + radii[y] for x in range(k) for y in range(x + 1, k)}
        hs = [self.dist_to(g) for g in goals]
        return joint_search(
            self.adj,
            self._positions,
            self.model,
            list(starts),
            list(goals),
            list(tables),
            hs,
            rsums,
            self.dist_to,
            cats,
            stats,
            check,
            max_nodes,
        )

    # ---- disjoint splitting's scans (geometric models) --------------------------------------
    def moves_near(self, v: int, rsum: float) -> list[tuple[int, int]]:
        """Moves (not waits) whose segment passes within ``rsum`` of vertex ``v``."""
        p = self.pos[v][None]
        d2 = point_segment_dist2(np, p, self.pos[self.mu], self.pos[self.mv])
        hit = np.nonzero((d2 < (rsum + EPS) ** 2) & (self.mu != self.mv))[0]
        return list(zip(self.mu[hit].tolist(), self.mv[hit].tolist()))

    def moves_conflicting(self, u: int, v: int, rsum: float) -> list[tuple[int, int]]:
        """The moves, waits included, that conflict with u -> v in one step."""
        m = len(self.mu)
        hit, _ = motion_conflicts(
            np,
            self.model,
            np.broadcast_to(self.pos[u], (m, 2)),
            np.broadcast_to(self.pos[v], (m, 2)),
            self.pos[self.mu],
            self.pos[self.mv],
            u,
            v,
            self.mu,
            self.mv,
            np.full(m, rsum),
        )
        idx = np.nonzero(hit)[0]
        return list(zip(self.mu[idx].tolist(), self.mv[idx].tolist()))

    # ---- conflict rows and tables -----------------------------------------------------------
    def row(self, paths: Sequence, k: int) -> tuple[np.ndarray, np.ndarray]:
        return self.detector.row(paths, k)

    def table(self, paths: Sequence) -> ConflictTable:
        return self.detector.table(paths)

    @staticmethod
    def summary(table: ConflictTable) -> tuple[int, tuple[int, int, int, bool] | None]:
        return table.num_conflicting_pairs, table.first_pair()


class CompiledKernels(PythonKernels):
    """The compiled core (``search.native.LowLevel``); conflict rows and tables compiled only
    where the detector would run the NumPy formulas (``detector_backend="numpy"``), the graph
    model's move scans left to the reference (they are a lookup there)."""

    def __init__(self, instance, dist_to, detector: ConflictDetector, compiled_rows: bool):
        super().__init__(instance, dist_to, detector)
        from search import native

        if not native.available():
            raise InputError("core", "the compiled low level (search._core) is not built: run pip install -e . again")
        self.ll = native.LowLevel(instance)
        self._compiled_rows = compiled_rows

    def sipp(self, s, g, table, stats):
        return self.ll.sipp(s, g, table, stats)

    def astar(self, s, g, table, stats, cat=None, budget=None, known_cost=None, below=None):
        if cat is None and not table.landmarks and budget is None:  # plain A*: the reference's own loop
            return super().astar(s, g, table, stats, known_cost=known_cost, below=below)
        return self.ll.fewest_conflicts(s, g, table, cat, stats, budget, known_cost, below)

    def focal(self, s, g, table, w, cat, stats):
        return self.ll.focal(s, g, table, w, cat, stats)

    def cat(self, paths, agent):
        return self.ll.cat(paths, agent)

    def reserved(self, s, g, paths, agent, stats, deadline):
        return self.ll.reserved(s, g, paths, agent, stats, deadline)

    def mdd(self, s, g, table, cost):
        return self.ll.mdd(s, g, table, cost)

    def joint(self, starts, goals, tables, radii, cats=None, stats=None, check=None, max_nodes: int = MAX_NODES):
        return self.ll.joint(starts, goals, tables, radii, cats, stats, check, max_nodes)

    def moves_near(self, v, rsum):
        return super().moves_near(v, rsum) if self.model == "graph" else self.ll.moves_near(v, rsum)

    def moves_conflicting(self, u, v, rsum):
        return super().moves_conflicting(u, v, rsum) if self.model == "graph" else self.ll.moves_conflicting(u, v, rsum)

    def row(self, paths, k):
        return self.ll.row(paths, k) if self._compiled_rows else super().row(paths, k)

    def table(self, paths):
        return self.ll.table(paths) if self._compiled_rows else super().table(paths)

    def summary(self, table):
        return self.ll.summary(table) if self._compiled_rows else super().summary(table)


def compiled_available(module: str = "_core") -> bool:
    """Whether the compiled extension ``search.<module>`` was built (``pip install -e .`` builds
    ``_core``, the low level, and ``_lacam``, LaCAM's generator and search)."""
    import importlib

    try:
        importlib.import_module(f"search.{module}")
    except ImportError:
        return False
    return True


def resolve_core(core: str, *modules: str) -> str:
    """``core`` as ``compiled`` or ``python``: ``auto`` is compiled when ``_core`` and every one of
    ``modules`` is built; ``compiled`` when one is not is refused (InputError)."""
    if core not in CORES:
        raise InputError("core", f"unknown {core!r}; choose from {', '.join(CORES)}")
    built = all(compiled_available(m) for m in ("_core", *modules))
    if core == "auto":
        return "compiled" if built else "python"
    if core == "compiled" and not built:
        raise InputError("core", "the compiled extensions are not built: run pip install -e . again")
    return core


def table_counts(earliest: np.ndarray, endpoint: np.ndarray, agent: int = -1) -> tuple[int, int, int, int, int]:
    """Of a conflict table (``[M, M]`` earliest steps, endpoint flags): ``(conflicting pairs,
    agents in a conflict, the conflicts of ``agent`` (0 when -1), the earliest conflicting step
    (``NO_CONFLICT`` when none), endpoint pairs)``, in one compiled pass (the compiled core
    must be built: ``compiled_available``)."""
    from search import native

    return native.table_counts(earliest, endpoint, agent)


def choose_kernels(instance, core: str = "python", detector: ConflictDetector | None = None, dist_to=None):
    """The implementation a search on ``instance`` runs (``core``: ``compiled`` or ``python``);
    ``detector`` and ``dist_to`` default to the NumPy detector and uncached hop distances."""
    if detector is None:
        detector = ConflictDetector.for_instance(instance, backend="numpy")
    if dist_to is None:
        cache: dict[int, list[int]] = {}

        def dist_to(v: int) -> list[int]:
            if v not in cache:
                cache[v] = instance.roadmap.hop_distances_to(v).tolist()
            return cache[v]

    if core == "compiled":
        return CompiledKernels(instance, dist_to, detector, detector.backend == "numpy")
    return PythonKernels(instance, dist_to, detector)


__all__ = ["CompiledKernels", "PythonKernels", "choose_kernels", "compiled_available", "resolve_core", "table_counts"]
