"""Vectorised inter-agent conflict detection.

A solution is one vertex sequence per agent (``path[0]`` the start, ``path[-1]`` the goal);
agents stay at their goals after arrival. Step ``t`` (``t >= 1``) is the motion from time ``t - 1``
to ``t``. For agents i, j with radii r_i, r_j, the conflict models are:

- ``swept``: the two motion segments (a wait is a point) come closer than r_i + r_j;
- ``kinematic``: both move at constant speed along their segments during the step, and their
  distance at the same instant drops below r_i + r_j;
- ``graph``: same vertex at time t, or the two agents swap along one edge.

A conflict is an *endpoint* (``vertex``) conflict when the agents' disks at their vertices at
time t overlap (for ``graph``: the same vertex), which makes vertex constraints sound; otherwise
it is a ``motion`` conflict.

The checks are pure JAX functions of one pair of segment sequences, vmapped over agent pairs
(the upper triangle) and time steps, jit-compiled per padded shape bucket. Geometry runs in
float32 on coordinates taken relative to one segment end, and a pair counts as touching when
its distance is below ``r_i + r_j + EPS``: the detector errs on the side of reporting a
conflict, never of missing one that the float64 validator would find.

For tiny solutions a NumPy implementation of the same formulas is used instead, because a jitted
call costs a fixed dispatch overhead (``benchmarks/conflicts.py`` measures the crossover).
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import math
from collections.abc import Sequence

import numpy as np

from search.conflict_math import (  # noqa: F401  (re-exported: the detector's public names)
    EPS,
    MODELS,
    NO_CONFLICT,
    NUMPY_MAX_PAIR_STEPS,
    TRACE_COUNTS,
    ConflictKind,
    ConflictModel,
    bucket,
    kinematic_dist2,
    motion_conflicts,
    point_segment_dist2,
    quarter_bucket,
    round_up,
    segment_dist2,
    step_conflicts,
)


@dataclasses.dataclass(frozen=True)
class Conflict:
    """The paper's conflict tuple (i, j, t, v_i^{t-1}, v_j^{t-1}, v_i^t, v_j^t) with i < j, and
    whether it is an endpoint (``vertex``) or ``motion`` conflict."""

    i: int
    j: int
    t: int
    from_i: int
    from_j: int
    to_i: int
    to_j: int
    kind: ConflictKind


@functools.lru_cache(maxsize=64)
def _triu(m: int):
    return np.triu_indices(m, 1)


@dataclasses.dataclass(frozen=True)
class ConflictTable:
    """Per pair of agents: ``earliest`` `[M, M]` int32 first conflicting step (NO_CONFLICT when
    none; symmetric, diagonal NO_CONFLICT) and ``endpoint`` `[M, M]` bool kind at that step."""

    earliest: np.ndarray
    endpoint: np.ndarray

    @property
    def num_conflicting_pairs(self) -> int:
        iu, ju = _triu(len(self.earliest))
        return int(np.count_nonzero(self.earliest[iu, ju] < NO_CONFLICT))

    def first_pair(self) -> tuple[int, int, int, bool] | None:
        """(i, j, t, endpoint) of the earliest conflict, ties broken by the smallest (i, j)."""
        iu, ju = _triu(len(self.earliest))
        e = self.earliest[iu, ju]
        if len(e) == 0:
            return None
        k = int(np.argmin(e))  # argmin returns the first minimum: lexicographic (i, j)
        if e[k] >= NO_CONFLICT:
            return None
        return int(iu[k]), int(ju[k]), int(e[k]), bool(self.endpoint[iu[k], ju[k]])

    def with_rows(self, rows) -> ConflictTable:
        """The table after replacing agent rows ``(k, earliest_row, endpoint_row)`` in order (a
        later row overrides an earlier one on the pair they share)."""
        e = self.earliest.copy()
        p = self.endpoint.copy()
        for k, er, pr in rows:
            e[k, :] = e[:, k] = er
            p[k, :] = p[:, k] = pr
            e[k, k] = NO_CONFLICT
            p[k, k] = False
        return ConflictTable(e, p)

    def with_row(self, k: int, earliest_row: np.ndarray, endpoint_row: np.ndarray) -> ConflictTable:
        e = self.earliest.copy()
        p = self.endpoint.copy()
        e[k, :] = e[:, k] = earliest_row
        p[k, :] = p[:, k] = endpoint_row
        e[k, k] = NO_CONFLICT
        p[k, k] = False
        return ConflictTable(e, p)


def pad_paths(paths: Sequence[Sequence[int]], num_steps: int, num_agents: int | None = None) -> np.ndarray:
    """`[num_agents, num_steps + 1]` int32, each path padded with its last vertex (padding agents
    repeat vertex 0 and must be masked)."""
    m = len(paths) if num_agents is None else num_agents
    out = np.zeros((m, num_steps + 1), dtype=np.int32)
    for i, path in enumerate(paths):
        p = np.asarray(path)
        out[i, : len(p)] = p
        out[i, len(p) :] = p[-1]
    return out


class ConflictDetector:
    """Conflict queries for one instance's roadmap, radii and conflict model.

    ``backend``: ``"auto"`` (NumPy below ``NUMPY_MAX_PAIR_STEPS`` pair-steps, JAX above),
    ``"jax"`` or ``"numpy"``.
    """

    def __init__(self, positions: np.ndarray, radii: np.ndarray, model: str = "swept", backend: str = "auto"):
        if model not in MODELS:
            raise ValueError(f"unknown conflict model {model!r}; choose from {list(MODELS)}")
        if backend not in ("auto", "jax", "numpy"):
            raise ValueError(f"unknown backend {backend!r}")
        self.model = model
        self.backend = backend
        self.positions_np = np.asarray(positions, dtype=np.float64)
        self.radii_np = np.asarray(radii, dtype=np.float64)
        self.num_agents = len(self.radii_np)
        self.agent_bucket = bucket(self.num_agents, 4)
        self._bucket_i, self._bucket_j = np.triu_indices(self.agent_bucket, 1)
        self._iu_np, self._ju_np = np.triu_indices(self.num_agents, 1)
        self._dev = None  # the JAX side (``search.conflicts_jax``), made on first use

    @property
    def jax(self):
        """The jitted kernels bound to this detector's device arrays (imports JAX on first use:
        a NumPy-only search never pays for it)."""
        if self._dev is None:
            from search.conflicts_jax import DeviceKernels

            self._dev = DeviceKernels(self.positions_np, self.radii_np, self.agent_bucket, self.model)
        return self._dev

    @classmethod
    def for_instance(cls, instance, backend: str = "auto") -> ConflictDetector:
        return cls(instance.roadmap.positions, instance.radii, instance.conflict_model, backend)

    # ---- helpers ----
    def _use_numpy(self, num_steps: int, pairs: int | None = None) -> bool:
        if self.backend != "auto":
            return self.backend == "numpy"
        return (len(self._iu_np) if pairs is None else pairs) * num_steps <= NUMPY_MAX_PAIR_STEPS

    def _padded(self, paths) -> tuple[np.ndarray, int]:
        if len(paths) != self.num_agents:
            raise ValueError(f"expected {self.num_agents} paths, got {len(paths)}")
        n_steps = max(len(p) for p in paths) - 1
        return pad_paths(paths, bucket(max(n_steps, 1), 8), self.agent_bucket), n_steps

    def _np_pairs(self, paths, pi, pj):
        n_steps = max(max(len(p) for p in paths) - 1, 1)
        v = pad_paths(paths, n_steps)
        pos = self.positions_np[v]
        return step_conflicts(np, self.model, pos[pi], pos[pj], v[pi], v[pj], self.radii_np[pi] + self.radii_np[pj])

    def _conflict(self, paths, i, j, t, endpoint) -> Conflict:
        def at(p, s):
            return int(p[min(s, len(p) - 1)])

        return Conflict(
            i,
            j,
            t,
            at(paths[i], t - 1),
            at(paths[j], t - 1),
            at(paths[i], t),
            at(paths[j], t),
            "vertex" if endpoint else "motion",
        )

    # ---- queries ----
    def first_conflict(self, paths) -> Conflict | None:
        """Earliest conflict; ties broken by the lexicographically smallest pair (i, j)."""
        n_steps = max(len(p) for p in paths) - 1
        if self.num_agents < 2 or n_steps < 1:
            return None
        if self._use_numpy(n_steps):
            conflict, endpoint = self._np_pairs(paths, self._iu_np, self._ju_np)
            hit = np.argwhere(conflict.T)  # rows (t - 1, pair), sorted by step then pair
            if len(hit) == 0:
                return None
            s, k = hit[0]
            return self._conflict(paths, int(self._iu_np[k]), int(self._ju_np[k]), int(s) + 1, bool(endpoint[k, s]))
        v, n_steps = self._padded(paths)
        found, t, pair, ep, _ = self.jax.first(v, n_steps)
        if not found:
            return None
        return self._conflict(paths, int(self._bucket_i[pair]), int(self._bucket_j[pair]), int(t), bool(ep))

    def table(self, paths) -> ConflictTable:
        """Earliest conflict of every pair (work O(M^2 T))."""
        m = self.num_agents
        earliest = np.full((m, m), NO_CONFLICT, dtype=np.int32)
        endpoint = np.zeros((m, m), dtype=bool)
        n_steps = max(len(p) for p in paths) - 1
        if m < 2 or n_steps < 1:
            return ConflictTable(earliest, endpoint)
        if self._use_numpy(n_steps):
            conflict, ep = self._np_pairs(paths, self._iu_np, self._ju_np)
            any_ = conflict.any(axis=1)
            idx = conflict.argmax(axis=1)
            e = np.where(any_, idx + 1, NO_CONFLICT)
            p = ep[np.arange(len(idx)), idx] & any_
            iu, ju = self._iu_np, self._ju_np
        else:
            v, n_steps = self._padded(paths)
            e, p = self.jax.table(v, n_steps)
            keep = self._bucket_j < m
            e, p = e[keep], p[keep]
            iu, ju = self._bucket_i[keep], self._bucket_j[keep]
        earliest[iu, ju] = earliest[ju, iu] = e
        endpoint[iu, ju] = endpoint[ju, iu] = p
        return ConflictTable(earliest, endpoint)

    def row(self, paths, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Agent ``k`` against all others: `[M]` earliest step and endpoint flag (O(M T))."""
        m = self.num_agents
        n_steps = max(len(p) for p in paths) - 1
        if m < 2 or n_steps < 1:
            return np.full(m, NO_CONFLICT, dtype=np.int32), np.zeros(m, dtype=bool)
        if self.model != "graph" and self.backend != "jax":
            return self._pruned_row(paths, k, n_steps)
        if self._use_numpy(n_steps, m - 1):
            others = np.arange(m)
            conflict, ep = self._np_pairs(paths, np.full(m, k), others)
            conflict[k] = False
            any_ = conflict.any(axis=1)
            idx = conflict.argmax(axis=1)
            return (np.where(any_, idx + 1, NO_CONFLICT).astype(np.int32), ep[others, idx] & any_)
        v, n_steps = self._padded(paths)
        e, p = self.jax.row(v, n_steps, k)
        return e[:m], p[:m]

    ROW_SCALAR_MAX = 48

    def _pruned_row(self, paths, k: int, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
        """``row`` for the geometric models: a midpoint/half-length screen over every (agent,
        step) (two moving disks whose bounding circles are apart cannot touch, for ``swept`` and
        ``kinematic`` alike), then the exact test on the survivors only. Most (agent, step) pairs
        of a roadmap solution are far apart, so this does far less work than the full test."""
        m = self.num_agents
        v = pad_paths(paths, n_steps)
        p = self.positions_np[v]  # [M, S + 1, 2]
        p0, p1 = p[:, :-1], p[:, 1:]
        mid = 0.5 * (p0 + p1)
        half = 0.5 * np.sqrt(((p1 - p0) ** 2).sum(-1))
        rsum = self.radii_np + self.radii_np[k]
        d = mid - mid[k]
        lim = half + half[k] + (rsum + EPS)[:, None]
        cand = (d**2).sum(-1) < lim * lim
        cand[k] = False
        earliest = np.full(m, NO_CONFLICT, dtype=np.int32)
        endpoint = np.zeros(m, dtype=bool)
        js, ts = np.nonzero(cand)  # sorted by agent, then step
        if len(js) == 0:
            return earliest, endpoint
        if len(js) <= self.ROW_SCALAR_MAX:  # few survivors: scalar tests beat NumPy's call overhead
            pk0, pk1, pj0, pj1 = p0[k, ts].tolist(), p1[k, ts].tolist(), p0[js, ts].tolist(), p1[js, ts].tolist()
            rs = rsum[js].tolist()
            thr = [(r + EPS) ** 2 for r in rs]
            for c, (j, t) in enumerate(zip(js.tolist(), ts.tolist())):
                if earliest[j] != NO_CONFLICT:
                    continue
                if _scalar_motion_conflict(self.model, pk0[c], pk1[c], pj0[c], pj1[c], rs[c]):
                    earliest[j] = t + 1
                    ex, ey = pk1[c][0] - pj1[c][0], pk1[c][1] - pj1[c][1]
                    endpoint[j] = ex * ex + ey * ey < thr[c]
            return earliest, endpoint
        conflict, ep = motion_conflicts(
            np,
            self.model,
            p0[k, ts],
            p1[k, ts],
            p0[js, ts],
            p1[js, ts],
            v[k, ts],
            v[k, ts + 1],
            v[js, ts],
            v[js, ts + 1],
            rsum[js],
        )
        hit = np.nonzero(conflict)[0]
        if len(hit):
            first_j, first = np.unique(js[hit], return_index=True)
            earliest[first_j] = ts[hit[first]] + 1
            endpoint[first_j] = ep[hit[first]]
        return earliest, endpoint

    def update(self, table: ConflictTable, paths, k: int) -> ConflictTable:
        """The table after agent ``k``'s path changed to ``paths[k]``."""
        return table.with_row(k, *self.row(paths, k))

    def first_from_table(self, table: ConflictTable, paths) -> Conflict | None:
        fp = table.first_pair()
        return None if fp is None else self._conflict(paths, *fp)

    def count_conflicting_pairs(self, paths) -> int:
        return self.table(paths).num_conflicting_pairs

    def all_conflicts(self, paths) -> list[Conflict]:
        """Every (pair, step) in conflict, sorted by step, then pair."""
        n_steps = max(len(p) for p in paths) - 1
        if self.num_agents < 2 or n_steps < 1:
            return []
        if self._use_numpy(n_steps):
            conflict, endpoint = self._np_pairs(paths, self._iu_np, self._ju_np)
            iu, ju = self._iu_np, self._ju_np
        else:
            v, n_steps = self._padded(paths)
            conflict, endpoint = self.jax.all_pairs(v, n_steps)
            iu, ju = self._bucket_i, self._bucket_j
        out = []
        for s, k in np.argwhere(conflict.T):
            out.append(self._conflict(paths, int(iu[k]), int(ju[k]), int(s) + 1, bool(endpoint[k, s])))
        return out


def _psd2(px, py, ax, ay, bx, by) -> float:
    """Scalar squared point-segment distance (the narrow phase of ``ReservationTable``)."""
    dx, dy = bx - ax, by - ay
    qx, qy = px - ax, py - ay
    den = dx * dx + dy * dy
    s = 0.0 if den <= 0 else min(1.0, max(0.0, (qx * dx + qy * dy) / den))
    ex, ey = qx - s * dx, qy - s * dy
    return ex * ex + ey * ey


def _scalar_motion_conflict(model, a0, a1, b0, b1, rsum) -> bool:
    thr2 = (rsum + EPS) ** 2
    ex, ey = a1[0] - b1[0], a1[1] - b1[1]
    if ex * ex + ey * ey < thr2:
        return True
    if model == "kinematic":
        return _psd2(0.0, 0.0, a0[0] - b0[0], a0[1] - b0[1], a1[0] - b1[0], a1[1] - b1[1]) < thr2

    def cross(ox, oy, px, py, qx, qy):
        return (px - ox) * (qy - oy) - (py - oy) * (qx - ox)

    d1, d2 = cross(*b0, *b1, *a0), cross(*b0, *b1, *a1)
    d3, d4 = cross(*a0, *a1, *b0), cross(*a0, *a1, *b1)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return min(_psd2(*a0, *b0, *b1), _psd2(*a1, *b0, *b1), _psd2(*b0, *a0, *a1), _psd2(*b1, *a0, *a1)) < thr2


def vertex_reach(roadmap) -> np.ndarray:
    """`[N]` length of the longest edge leaving each vertex (0 for isolated vertices)."""
    out = np.zeros(roadmap.num_vertices)
    if roadmap.num_edges:
        np.maximum.at(out, roadmap.edges[:, 0], np.linalg.norm(roadmap.edge_features, axis=1))
    return out


class _LazyRows:
    """``rows[t]`` is ``array[t].tolist()``, converted once, on first use."""

    __slots__ = ("array", "rows")

    def __init__(self, array: np.ndarray):
        self.array = array
        self.rows: dict[int, list] = {}

    def __getitem__(self, t: int) -> list:
        r = self.rows.get(t)
        if r is None:
            r = self.rows[t] = self.array[t].tolist()
        return r


class ReservationTable:
    """Other agents' fixed paths, against which one agent's candidate moves are tested all at
    once (NumPy, float64): ECBS's low level counts the conflicts, prioritized planning forbids
    them. A cheap distance screen skips agents that are too far away to touch."""

    # Broad phase, vectorised over all other agents: the distance from u to each other agent's
    # motion segment must be below the longest edge at u plus the radius sum. Narrow phase: the
    # exact test on the survivors, in NumPy when there are many, in scalar code when few.
    NARROW_SCALAR_MAX = 96

    def __init__(
        self,
        positions: np.ndarray,
        radii: np.ndarray,
        model: str,
        paths: Sequence,
        agent: int,
        max_edge_length: float | np.ndarray,
        lists: tuple[list, list] | None = None,
        pair_cache: dict | None = None,
        moves_of: list[list[int]] | None = None,
    ):
        """``lists``: ``(positions.tolist(), reach.tolist())`` computed once by a caller that builds
        many tables on one roadmap (the conversion costs more than a small search).
        ``moves_of``: per vertex, every move out of it (its neighbours and itself); with it,
        exact results are kept in ``pair_cache`` (shared by the tables of one search, as the same
        motions recur across low-level calls): (u, a, b, r_sum) -> the moves out of u that
        conflict with the motion a -> b."""
        self.pair_cache = {} if pair_cache is None else pair_cache
        self.moves_of = moves_of
        self.positions = positions
        self.edge_reach = np.broadcast_to(np.asarray(max_edge_length, dtype=np.float64), (len(positions),))
        self.pos_list: list
        self.reach_list: list
        self.pos_list, self.reach_list = lists if lists is not None else (positions.tolist(), self.edge_reach.tolist())
        self.model = model
        others = [k for k in range(len(paths)) if k != agent and paths[k] is not None]
        self.others = np.array(others, dtype=np.int64)
        self.horizon = max([len(paths[k]) - 1 for k in others], default=0)
        s = self.horizon + 1
        self.V = pad_paths([paths[k] for k in others], s - 1) if others else np.zeros((0, s), np.int32)
        self.P = positions[self.V]  # [K, S, 2]
        self.rsum = np.asarray(radii, dtype=np.float64)[self.others] + float(radii[agent]) if others else np.zeros(0)
        # per step t (index t, motion t - 1 -> t): segment midpoints and half lengths
        prev = np.concatenate([self.P[:, :1], self.P[:, :-1]], axis=1)
        mid = 0.5 * (prev + self.P)
        half = 0.5 * np.linalg.norm(self.P - prev, axis=-1) + (self.rsum[:, None] if others else 0.0) + EPS
        # the hot loop reads Python floats: per step, (mid x, mid y, half length + radius sum)
        # (each step's row converted on first use: a search touches a fraction of the steps, and
        # converting all of them cost more than the queries of a short low-level call)
        self.broad = _LazyRows(np.stack([mid[..., 0], mid[..., 1], half], axis=-1).transpose(1, 0, 2))
        self.p_list = _LazyRows(self.P.transpose(1, 0, 2))  # [S][K] -> [x, y]
        self.v_list = _LazyRows(self.V.T)  # [S][K] vertex ids
        self.rsum_list = self.rsum.tolist()
        self.num_others = len(others)
        self._by_x: dict[int, tuple[list[float], list[int], float]] = {}  # see _near

    def _near(self, t1: int, px: float, py: float, reach: float) -> list[int]:
        """The other agents whose step-``t1`` motion may come within ``reach`` of (px, py):
        |p - midpoint| < reach + (half length + radius sum). Per step, the agents are sorted by
        their midpoints' x once (on first use), so a query tests only those inside the x window."""
        row = self.broad[t1]
        entry = self._by_x.get(t1)
        if entry is None:
            order = sorted(range(len(row)), key=lambda k: row[k][0])
            entry = ([row[k][0] for k in order], order, max(r[2] for r in row))
            self._by_x[t1] = entry
        xs, order, hmax = entry
        w = reach + hmax
        lo, hi = bisect.bisect_left(xs, px - w), bisect.bisect_right(xs, px + w)
        near = []
        for k in order[lo:hi]:
            mx, my, h = row[k]
            if (mx - px) * (mx - px) + (my - py) * (my - py) < (reach + h) * (reach + h):
                near.append(k)
        return near

    def move_conflicts(self, u: int, vs: Sequence[int], t: int) -> list[int]:
        """Number of other agents each move ``u -> vs[c]`` during step ``t`` conflicts with."""
        n = len(vs)
        if self.num_others == 0:
            return [0] * n
        hz = self.horizon
        t0 = hz if t - 1 > hz else max(t - 1, 0)
        t1 = hz if t > hz else max(t, 0)
        if self.model == "graph":
            conflict, _ = motion_conflicts(
                np,
                "graph",
                None,
                None,
                None,
                None,
                u,
                np.asarray(vs)[:, None],
                self.V[None, :, t0],
                self.V[None, :, t1],
                None,
            )
            return conflict.sum(axis=1).tolist()
        px, py = self.pos_list[u]
        # |u - midpoint| - (half length) bounds the distance from u to each other agent's segment
        near = self._near(t1, px, py, self.reach_list[u])
        if not near:
            return [0] * n
        if self.moves_of is not None:
            return self._cached_counts(u, vs, t0, t1, near)
        if len(near) * n <= self.NARROW_SCALAR_MAX:
            out = [0] * n
            for k in near:
                hits = self._scalar_hits(u, vs, t0, t1, k)
                if hits:
                    hit = set(hits)
                    for c, v in enumerate(vs):
                        if v in hit:
                            out[c] += 1
            return out
        kn = np.asarray(near)
        va = np.asarray(vs)
        a0 = self.positions[u][None, None, :]
        a1 = self.positions[va][:, None, :]
        conflict, _ = motion_conflicts(
            np,
            self.model,
            a0,
            a1,
            self.P[kn, t0][None],
            self.P[kn, t1][None],
            u,
            va[:, None],
            self.V[kn, t0][None],
            self.V[kn, t1][None],
            self.rsum[kn][None],
        )
        return conflict.sum(axis=1).tolist()

    def _scalar_hits(self, u: int, moves: Sequence[int], t0: int, t1: int, k: int) -> list[int]:
        """The moves ``u -> v`` (v in ``moves``) that conflict with other agent ``k``'s motion of
        step t0 -> t1, in scalar code. A move whose bounding disk is apart from k's motion's
        (inflated by the radius sum) cannot conflict with it and skips the exact test."""
        pl = self.pos_list
        a0, q0, q1, rs = pl[u], self.p_list[t0][k], self.p_list[t1][k], self.rsum_list[k]
        mx, my, hb = self.broad[t1][k]
        ux, uy = a0
        found = []
        for v in moves:
            vx, vy = pl[v]
            dx, dy = 0.5 * (ux + vx) - mx, 0.5 * (uy + vy) - my
            reach = 0.5 * math.hypot(vx - ux, vy - uy) + hb
            if dx * dx + dy * dy < reach * reach and _scalar_motion_conflict(self.model, a0, pl[v], q0, q1, rs):
                found.append(v)
        return found

    def _cached_counts(self, u, vs, t0, t1, near) -> list[int]:
        """Per near agent k, the set of moves out of ``u`` that conflict with k's motion in this
        step, computed once for every move of ``u`` and cached by (u, k's motion, radius sum)."""
        cache = self.pair_cache
        v0, v1 = self.v_list[t0], self.v_list[t1]
        out = None
        for k in near:
            rs = self.rsum_list[k]
            key = (u, v0[k], v1[k], rs)
            hits = cache.get(key)
            if hits is None:
                assert self.moves_of is not None  # the caller checked
                # scalar code: on these few moves it beats one vectorised call several times over
                hits = frozenset(self._scalar_hits(u, self.moves_of[u], t0, t1, k))
                cache[key] = hits
            if hits:
                if out is None:
                    out = [0] * len(vs)
                    index = {v: c for c, v in enumerate(vs)}
                for v in hits:
                    c = index.get(v)
                    if c is not None:
                        out[c] += 1
        return out if out is not None else [0] * len(vs)

    def rest_conflicts(self, v: int, t: int) -> int:
        """Number of (agent, step) conflicts of resting at ``v`` from time ``t`` on."""
        if len(self.others) == 0 or t >= self.horizon:
            if len(self.others) == 0:
                return 0
            return int(self.move_conflicts(v, [v], self.horizon + 1)[0])
        steps = np.arange(t + 1, self.horizon + 1)
        p = self.positions[v]
        b0, b1 = self.P[:, steps - 1], self.P[:, steps]  # [K, S', 2]
        conflict, _ = motion_conflicts(
            np, self.model, p, p, b0, b1, v, v, self.V[:, steps - 1], self.V[:, steps], self.rsum[:, None]
        )
        return int(conflict.sum()) + int(self.move_conflicts(v, [v], self.horizon + 1)[0])
