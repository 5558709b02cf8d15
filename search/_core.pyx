# cython: boundscheck=False, wraparound=False, cdivision=True, language_level=3, initializedcheck=False
# distutils: language = c++
"""The compiled low level: the fewest-conflicts space-time A* of ``search.astar`` and the
safe-interval segments of ``search.sipp``, over array data.

Each kernel is a line-by-line translation of its Python reference and must return the same
path with the same expansion count: the same heap order (the same keys, ties broken by the same
insertion counter), the same pruning, the same floating-point formulas for the conflict tests
(the scalar test of ``ReservationTable._scalar_hits`` for moves, the NumPy formulas of
``search.conflict_math`` for resting, both in float64 with no contraction into fused
multiply-adds). ``search.native`` builds the inputs; ``tests/test_native.py`` holds the two
implementations to each other.

State storage: a search state id is ``t * n + v`` (A*) or a safe-interval slot (SIPP); per-state
records live in arrays reused across calls and marked valid by a per-call stamp, so a call never
clears what the last one wrote.
"""

from libc.math cimport pow, sqrt
from libc.stdint cimport int32_t, int64_t, uint8_t
from libcpp.algorithm cimport pop_heap, push_heap, sort, unique
from libcpp.unordered_map cimport unordered_map
from libcpp.vector cimport vector
from libcpp.set cimport set as cset
from libcpp.utility cimport pair

from search._geometry cimport disks_meet

import numpy as np
from time import perf_counter as _now

cdef double EPS = 1e-6
cdef int64_t BIG = 1LL << 60
cdef int64_t DENSE_MAX = 1 << 22  # the graph model's occupancy table: at most this many (time, vertex) cells

# --------------------------------------------------------------------------------------------
# Heaps: entries compared as tuples, lexicographically, like Python's heapq on tuples.
# --------------------------------------------------------------------------------------------
cdef struct E5:
    int64_t a
    int64_t b
    int64_t c
    int64_t d  # the insertion counter: unique, so the payload is never compared
    int64_t s


cdef inline bint after5(const E5& x, const E5& y) noexcept nogil:
    if x.a != y.a:
        return x.a > y.a
    if x.b != y.b:
        return x.b > y.b
    if x.c != y.c:
        return x.c > y.c
    return x.d > y.d


cdef inline void push5(vector[E5]& heap, int64_t a, int64_t b, int64_t c, int64_t d, int64_t s) noexcept nogil:
    cdef E5 e
    e.a = a
    e.b = b
    e.c = c
    e.d = d
    e.s = s
    heap.push_back(e)
    push_heap(heap.begin(), heap.end(), after5)


cdef inline E5 pop5(vector[E5]& heap) noexcept nogil:
    pop_heap(heap.begin(), heap.end(), after5)
    cdef E5 e = heap.back()
    heap.pop_back()
    return e


# --------------------------------------------------------------------------------------------
# Geometry: the scalar test (``search.conflicts._scalar_motion_conflict``) and the NumPy
# formulas (``search.conflict_math.motion_conflicts``), operation for operation.
# --------------------------------------------------------------------------------------------
cdef inline bint scalar_conflict(int model, double a0x, double a0y, double a1x, double a1y, double b0x, double b0y,
                                 double b1x, double b1y, double rsum) noexcept nogil:
    return disks_meet(model == 1, a0x, a0y, a1x, a1y, b0x, b0y, b1x, b1y, pow(rsum + EPS, 2.0))


cdef inline double psd2_np(double px, double py, double ax, double ay, double bx, double by) noexcept nogil:
    cdef double abx = bx - ax, aby = by - ay, apx = px - ax, apy = py - ay
    cdef double den = abx * abx + aby * aby
    cdef double safe = den if den > 0 else 1.0
    cdef double s = 0.0
    if den > 0:
        s = (apx * abx + apy * aby) / safe
        s = s if s > 0.0 else 0.0  # np.clip(s, 0, 1)
        s = s if s < 1.0 else 1.0
    cdef double dx = apx - s * abx, dy = apy - s * aby
    return dx * dx + dy * dy


cdef inline double fmin_np(double x, double y) noexcept nogil:
    return x if x <= y else y


cdef inline bint np_conflict(int model, double a0x, double a0y, double a1x, double a1y, double b0x, double b0y,
                             double b1x, double b1y, double rsum) noexcept nogil:
    cdef double thr = rsum + EPS
    cdef double thr2 = thr * thr
    cdef double rx = a1x - b1x, ry = a1y - b1y
    if rx * rx + ry * ry < thr2:
        return True
    if model == 1:
        return psd2_np(0.0, 0.0, a0x - b0x, a0y - b0y, a1x - b1x, a1y - b1y) < thr2
    # swept: shifted so that a0 is the origin
    cdef double x1 = a1x - a0x, y1 = a1y - a0y, c0x = b0x - a0x, c0y = b0y - a0y, c1x = b1x - a0x, c1y = b1y - a0y
    cdef double ux = c1x - c0x, uy = c1y - c0y
    cdef double d1 = ux * (0.0 - c0y) - uy * (0.0 - c0x)
    cdef double d2 = ux * (y1 - c0y) - uy * (x1 - c0x)
    cdef double d3 = x1 * c0y - y1 * c0x
    cdef double d4 = x1 * c1y - y1 * c1x
    cdef bint crossing = ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and ((d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0))
    if crossing:
        return 0.0 < thr2
    cdef double m = fmin_np(
        fmin_np(psd2_np(0.0, 0.0, c0x, c0y, c1x, c1y), psd2_np(x1, y1, c0x, c0y, c1x, c1y)),
        fmin_np(psd2_np(c0x, c0y, 0.0, 0.0, x1, y1), psd2_np(c1x, c1y, 0.0, 0.0, x1, y1)),
    )
    return m < thr2


# --------------------------------------------------------------------------------------------
# The roadmap, once per instance.
# --------------------------------------------------------------------------------------------
cdef class Graph:
    """CSR adjacency with each vertex's wait appended (the successor order of the Python
    searches: neighbours, then the vertex itself), positions, per-vertex reach (longest edge out),
    per-move half length, and the reusable per-state records."""

    cdef public int64_t n
    cdef vector[int64_t] ptr  # successors of v: succ[ptr[v]:ptr[v + 1]], the wait last
    cdef vector[int64_t] succ
    cdef vector[double] half  # 0.5 * |v - u| per successor slot (as the reference computes it)
    cdef vector[double] px, py, reach
    # per-state records, valid where stamp == the current call's stamp
    cdef vector[int64_t] stamp, cval, par
    cdef vector[char] closed
    cdef int64_t call
    cdef vector[int64_t] vmark  # per vertex, for the MDD's levels: == mcount where in the current one
    cdef int64_t mcount

    def __init__(self, indptr, indices, positions, reach, half):
        cdef int64_t n = len(indptr) - 1
        self.n = n
        self.ptr.resize(n + 1)
        cdef int64_t v, j, k = 0
        ip = [int(x) for x in indptr]
        ind = [int(x) for x in indices]
        self.ptr[0] = 0
        for v in range(n):
            for j in range(ip[v], ip[v + 1]):
                self.succ.push_back(ind[j])
            self.succ.push_back(v)
            self.ptr[v + 1] = self.succ.size()
        for x in half:
            self.half.push_back(x)
        if self.half.size() != self.succ.size():
            raise ValueError("half: one entry per successor slot")
        for p in positions:
            self.px.push_back(p[0])
            self.py.push_back(p[1])
        for r in reach:
            self.reach.push_back(r)
        self.call = 0

    cdef inline void begin(self) noexcept:
        self.call += 1

    cdef int64_t open_start(self, int64_t sid, int64_t cval) except -1:
        """A new call's stamp, with state ``sid`` its only record: value ``cval``, no parent, open."""
        self.begin()
        self.ensure(sid)
        self.stamp[sid] = self.call
        self.cval[sid] = cval
        self.par[sid] = -1
        self.closed[sid] = 0
        return self.call

    cdef inline int ensure(self, int64_t sid) except -1:
        if <size_t>sid >= self.stamp.size():
            self.grow(sid)
        return 0

    cdef int grow(self, int64_t sid) except -1:
        cdef size_t m = max(<size_t>(sid + 1), 2 * self.stamp.size())
        self.stamp.resize(m, 0)
        self.cval.resize(m, 0)
        self.par.resize(m, 0)
        self.closed.resize(m, 0)
        return 0


# --------------------------------------------------------------------------------------------
# The conflict-avoidance table: the other agents' current paths.
# --------------------------------------------------------------------------------------------
cdef class Cat:
    """Other agents' paths, padded to the horizon (an agent stays at its goal): vertex ids
    ``V[t * K + k]``, and for the geometric models per step the broad-phase disk of each motion
    (midpoint and half length + radius sum + EPS) as ``search.conflicts.ReservationTable`` has it."""

    cdef int model  # 0 swept, 1 kinematic, 2 graph
    cdef public int64_t K, horizon
    cdef vector[int64_t] V, ends, goals
    cdef vector[double] rsum, mx, my, hb
    cdef Graph g
    # graph model: head[t * n + v] the first agent at v at time t (-1: none), nxt[t * K + k] the
    # next agent at the same place as agent k at time t
    cdef bint dense
    cdef vector[int64_t] head, nxt

    def __init__(self, Graph g, paths, int64_t agent, radii, int model, int64_t dense_max=-1):
        self.g = g
        self.model = model
        cdef int64_t k, t, T, K = 0, hz = 0, n = g.n
        if dense_max < 0:
            dense_max = DENSE_MAX
        cdef vector[vector[int64_t]] rows
        cdef vector[int64_t] row
        for k in range(len(paths)):
            p = paths[k]
            if k == agent or p is None:
                continue
            read_path(p, row)
            rows.push_back(row)
            self.rsum.push_back(float(radii[k]) + float(radii[agent]))
            K += 1
        for k in range(K):
            T = rows[k].size() - 1
            hz = max(hz, T)
            self.ends.push_back(T)
            self.goals.push_back(rows[k][T])
        self.K, self.horizon = K, hz
        self.V.resize((hz + 1) * K)
        for k in range(K):
            T = rows[k].size() - 1
            for t in range(hz + 1):
                self.V[t * K + k] = rows[k][t] if t <= T else rows[k][T]
        # graph model: who is where, as a dense (time, vertex) table of agent lists, when small
        self.dense = model == 2 and K > 0 and (hz + 1) * n <= dense_max
        cdef int64_t cell
        if self.dense:
            self.head.resize((hz + 1) * n, -1)
            self.nxt.resize((hz + 1) * K, -1)
            for t in range(hz + 1):
                for k in range(K):
                    cell = t * n + self.V[t * K + k]
                    self.nxt[t * K + k] = self.head[cell]
                    self.head[cell] = k
        if model == 2 or K == 0:
            return
        cdef int64_t a, b
        cdef double dx, dy
        self.mx.resize((hz + 1) * K)
        self.my.resize((hz + 1) * K)
        self.hb.resize((hz + 1) * K)
        for t in range(hz + 1):
            for k in range(K):
                b = self.V[t * K + k]
                a = self.V[(t - 1) * K + k] if t > 0 else b
                self.mx[t * K + k] = 0.5 * (g.px[a] + g.px[b])
                self.my[t * K + k] = 0.5 * (g.py[a] + g.py[b])
                dx = g.px[b] - g.px[a]
                dy = g.py[b] - g.py[a]
                self.hb[t * K + k] = 0.5 * sqrt(dx * dx + dy * dy) + self.rsum[k] + EPS

    cdef int64_t move_count(self, int64_t u, int64_t slot, int64_t v, int64_t t, vector[int64_t]& near) noexcept:
        """Agents the move u -> v (successor ``slot`` of u) during step t conflicts with;
        ``near``: the agents that pass the broad phase at (u, t) (``near_agents``)."""
        cdef int64_t K = self.K, hz = self.horizon, t0, t1, k, c = 0, i
        if K == 0:
            return 0
        t0 = hz if t - 1 > hz else (t - 1 if t - 1 > 0 else 0)
        t1 = hz if t > hz else (t if t > 0 else 0)
        if self.model == 2:
            if self.dense:
                k = self.head[t1 * self.g.n + v]
                while k >= 0:
                    c += 1
                    k = self.nxt[t1 * K + k]
                if u != v and t0 != t1:  # agents moving v -> u during the step: a swap
                    k = self.head[t1 * self.g.n + u]
                    while k >= 0:
                        c += self.V[t0 * K + k] == v
                        k = self.nxt[t1 * K + k]
                return c
            for k in range(K):
                if self.V[t1 * K + k] == v or (u != v and self.V[t1 * K + k] == u and self.V[t0 * K + k] == v):
                    c += 1
            return c
        cdef Graph g = self.g
        cdef double ux = g.px[u], uy = g.py[u], vx = g.px[v], vy = g.py[v], dx, dy, reach, hbk
        cdef int64_t a, b
        for i in range(<int64_t>near.size()):
            k = near[i]
            hbk = self.hb[t1 * K + k]
            dx = 0.5 * (ux + vx) - self.mx[t1 * K + k]
            dy = 0.5 * (uy + vy) - self.my[t1 * K + k]
            reach = g.half[slot] + hbk
            if dx * dx + dy * dy < reach * reach:
                a = self.V[t0 * K + k]
                b = self.V[t1 * K + k]
                if scalar_conflict(self.model, ux, uy, vx, vy, g.px[a], g.py[a], g.px[b], g.py[b], self.rsum[k]):
                    c += 1
        return c

    cdef void near_agents(self, int64_t u, int64_t t, vector[int64_t]& near) noexcept:
        """The broad phase of ``ReservationTable._near``: agents whose step-t motion disk comes
        within u's reach of u."""
        near.clear()
        cdef int64_t K = self.K, hz = self.horizon, t1, k
        if K == 0 or self.model == 2:
            return
        t1 = hz if t > hz else (t if t > 0 else 0)
        cdef Graph g = self.g
        cdef double px = g.px[u], py = g.py[u], r = g.reach[u], mx, my, h
        for k in range(K):
            mx = self.mx[t1 * K + k]
            my = self.my[t1 * K + k]
            h = self.hb[t1 * K + k]
            if (mx - px) * (mx - px) + (my - py) * (my - py) < (r + h) * (r + h):
                near.push_back(k)

    cdef int64_t rest_count(self, int64_t v, int64_t t, int64_t wait_slot) noexcept:
        """(agent, step) conflicts of resting at v from time t on (``rest_conflicts``)."""
        cdef int64_t K = self.K, hz = self.horizon, k, s, c = 0, a, b
        cdef vector[int64_t] near
        if K == 0:
            return 0
        if self.model == 2 and self.dense:  # GraphCAT: later visits of v, plus every agent resting at v
            for s in range(t + 1, hz + 1):
                k = self.head[s * self.g.n + v]
                while k >= 0:
                    c += s <= self.ends[k]
                    k = self.nxt[s * K + k]
            for k in range(K):
                c += self.goals[k] == v
            return c
        if self.model == 2:
            for k in range(K):
                for s in range(t + 1, self.ends[k] + 1):
                    if self.V[s * K + k] == v:
                        c += 1
                if self.goals[k] == v:
                    c += 1
            return c
        cdef Graph g = self.g
        cdef double x = g.px[v], y = g.py[v]
        if t < hz:
            for s in range(t + 1, hz + 1):
                for k in range(K):
                    a = self.V[(s - 1) * K + k]
                    b = self.V[s * K + k]
                    if np_conflict(self.model, x, y, x, y, g.px[a], g.py[a], g.px[b], g.py[b], self.rsum[k]):
                        c += 1
        self.near_agents(v, hz + 1, near)
        return c + self.move_count(v, wait_slot, v, hz + 1, near)

    def move_conflicts(self, int64_t u, vs, int64_t t):
        """The reference's interface (for tests): conflicts of each move u -> vs[c] in step t."""
        cdef vector[int64_t] near
        self.near_agents(u, t, near)
        out = []
        for v in vs:
            out.append(self.move_count(u, self._slot(u, v), v, t, near))
        return out

    def rest_conflicts(self, int64_t v, int64_t t):
        return self.rest_count(v, t, self.g.ptr[v + 1] - 1)

    cdef int64_t _slot(self, int64_t u, int64_t v):
        cdef int64_t j
        for j in range(self.g.ptr[u], self.g.ptr[u + 1]):
            if self.g.succ[j] == v:
                return j
        raise ValueError(f"{v} is not a move out of {u}")


# --------------------------------------------------------------------------------------------
# One agent's constraints as arrays.
# --------------------------------------------------------------------------------------------
cdef class Table:
    """A ``ConstraintTable`` as sorted keys: vertex (t * n + v) and motion ((t * n + u) * n + v)
    constraints, the times that carry any, the clear constraints, the goal test's times, and the
    landmarks with their distance rows."""

    cdef vector[int64_t] vkeys, mkeys, cmkeys, cmfrom
    cdef vector[char] at_time  # at_time[t]: some vertex or motion constraint has time t
    cdef vector[int64_t] cvfrom  # per vertex: the time from which it is forbidden for good (BIG: never)
    cdef public bint feasible, clear
    cdef int64_t n, gvl, gwl, lofl, fa, static, latest
    cdef vector[int64_t] mtimes, mverts, suffix
    cdef vector[const int64_t*] ldist
    cdef list _keep  # the landmark rows' arrays, alive while the table is

    def __init__(self, table, int64_t n, int64_t goal, h, dist_to):
        self.n = n
        self.feasible = table.feasible
        self.gvl, self.gwl = table.goal_vertex_latest, table.goal_wait_latest
        self.lofl, self.fa = table.last_off_goal_landmark, table.finish_after
        self.latest = table.latest
        cdef int64_t v, u, t, tmax = -1
        cdef const int64_t[:, ::1] va
        cdef const int64_t[:, ::1] ma
        cdef Py_ssize_t i
        # the constraints themselves (ConstraintTable's sets are built only when asked for)
        for v, t in table._single_vertex:
            self.vkeys.push_back(t * n + v)
        for u, v, t in table._single_motion:
            self.mkeys.push_back((t * n + u) * n + v)
        for c in table._implied:
            arrays = c.arrays
            va = arrays[0]
            ma = arrays[1]
            for i in range(va.shape[0]):
                self.vkeys.push_back(va[i, 1] * n + va[i, 0])
            for i in range(ma.shape[0]):
                self.mkeys.push_back((ma[i, 2] * n + ma[i, 0]) * n + ma[i, 1])
        sort(self.vkeys.begin(), self.vkeys.end())
        self.vkeys.erase(unique(self.vkeys.begin(), self.vkeys.end()), self.vkeys.end())
        sort(self.mkeys.begin(), self.mkeys.end())
        self.mkeys.erase(unique(self.mkeys.begin(), self.mkeys.end()), self.mkeys.end())
        if self.vkeys.size():
            tmax = self.vkeys.back() // n
        if self.mkeys.size():
            tmax = max(tmax, self.mkeys.back() // (n * n))
        self.at_time.resize(tmax + 2, 0)
        for i in range(<Py_ssize_t>self.vkeys.size()):
            self.at_time[self.vkeys[i] // n] = 1
        for i in range(<Py_ssize_t>self.mkeys.size()):
            self.at_time[self.mkeys[i] // (n * n)] = 1
        self.clear = table.has_clear
        self.static = table.static_from
        if self.clear:
            self.cvfrom.resize(n, BIG)
            for v, t in table.clear_vertex.items():
                self.cvfrom[v] = t
            pairs = sorted((u * n + v, t) for (u, v), t in table.clear_move.items())
            for key, t in pairs:
                self.cmkeys.push_back(key)
                self.cmfrom.push_back(t)
        marks = sorted(table.landmarks.items())
        self._keep = []
        cdef const int64_t[::1] row
        best = 0
        suffix = [0] * len(marks)
        for k in range(len(marks) - 1, -1, -1):
            tl, lv = marks[k]
            if lv != goal:
                best = max(best, tl + h[lv])
            suffix[k] = best
        for k in range(len(marks)):
            tl, lv = marks[k]
            self.mtimes.push_back(tl)
            self.mverts.push_back(lv)
            self.suffix.push_back(suffix[k])
            arr = dist_to(lv)
            self._keep.append(arr)
            row = arr
            self.ldist.push_back(&row[0])

    cdef inline bint has_vertex(self, int64_t v, int64_t t) noexcept:
        if t >= <int64_t>self.at_time.size() or not self.at_time[t]:
            return False
        return binary_has(self.vkeys, t * self.n + v)

    cdef inline bint has_motion(self, int64_t u, int64_t v, int64_t t) noexcept:
        if t >= <int64_t>self.at_time.size() or not self.at_time[t]:
            return False
        return binary_has(self.mkeys, (t * self.n + u) * self.n + v)

    cdef inline int64_t clear_move_from(self, int64_t u, int64_t v) noexcept:
        """The step from which u -> v is forbidden for good, BIG when never."""
        if self.cmkeys.size() == 0:
            return BIG
        cdef int64_t key = u * self.n + v
        cdef size_t lo = 0, hi = self.cmkeys.size(), mid
        while lo < hi:
            mid = (lo + hi) >> 1
            if self.cmkeys[mid] < key:
                lo = mid + 1
            else:
                hi = mid
        if lo < self.cmkeys.size() and self.cmkeys[lo] == key:
            return self.cmfrom[lo]
        return BIG

    cdef inline bint blocked(self, int64_t u, int64_t v, int64_t t) noexcept:
        return t >= self.cvfrom[v] or t >= self.clear_move_from(u, v)

    cdef inline bint may_finish_at(self, int64_t t) noexcept:
        return t > self.gvl and t >= self.gwl and t > self.lofl and t > self.fa


cdef inline bint binary_has(const vector[int64_t]& keys, int64_t k) noexcept:
    cdef size_t lo = 0, hi = keys.size(), mid
    while lo < hi:
        mid = (lo + hi) >> 1
        if keys[mid] < k:
            lo = mid + 1
        else:
            hi = mid
    return lo < keys.size() and keys[lo] == k


cdef inline int64_t f_at(Table tb, const int64_t[::1] h, const int64_t[::1] dist, int64_t v, int64_t t,
                         int64_t unreachable) noexcept:
    """``search.astar.arrival_bounds``'s f_of(v, t): a lower bound on the arrival through (v, t)
    that meets every landmark, or -1."""
    cdef int64_t hv = dist[v] if (tb.clear and t >= tb.static) else h[v]
    cdef int64_t L = tb.mtimes.size(), k, tl
    cdef size_t lo, hi, mid
    if hv >= unreachable:
        return -1
    if L == 0 or t > tb.mtimes[L - 1]:
        return t + hv
    lo = 0
    hi = L
    while lo < hi:  # bisect_left(times, t)
        mid = (lo + hi) >> 1
        if tb.mtimes[mid] < t:
            lo = mid + 1
        else:
            hi = mid
    k = lo
    tl = tb.mtimes[k]
    if tl == t:
        if v != tb.mverts[k]:
            return -1
    elif tb.ldist[k][v] > tl - t:
        return -1
    return t + hv if t + hv > tb.suffix[k] else tb.suffix[k]


# --------------------------------------------------------------------------------------------
# The fewest-conflicts space-time A* (``search.astar._lexicographic_astar``).
# --------------------------------------------------------------------------------------------
def lex_astar(Graph g, Table tb, Cat cat, const int64_t[::1] h, const int64_t[::1] dist, int64_t start, int64_t goal,
              int64_t known_cost, int64_t below, int64_t max_expansions, int64_t unreachable):
    """(path or None, expansions, cut off). ``cat``: None for no conflict avoidance;
    ``known_cost``, ``below``, ``max_expansions``: -1 for none; ``dist``: the reduced distances
    when the table has clear constraints (else ``h``)."""
    cdef int64_t n = g.n
    if not tb.feasible or h[start] >= unreachable or tb.has_vertex(start, 0):
        return None, 0, False
    cdef int64_t f0 = f_at(tb, h, dist, start, 0, unreachable)
    if f0 < 0:
        return None, 0, False
    cdef int64_t cap = known_cost if known_cost >= 0 else BIG
    if f0 > cap:
        return None, 0, False
    cdef bint keyed = known_cost < 0
    cdef int64_t c_cap = below if below >= 0 else BIG
    if c_cap <= 0:
        return None, 0, False
    cdef bint use_cat = cat is not None and cat.K > 0
    cdef bint marked = tb.mtimes.size() > 0
    cdef int64_t last_mark = tb.mtimes[tb.mtimes.size() - 1] if marked else -1
    cdef int64_t stamp = g.open_start(start, 0)
    cdef vector[E5] heap
    cdef vector[int64_t] near
    push5(heap, f0 if keyed else 0, 0, 0, 0, start)
    cdef int64_t counter = 1, expansions = 0, sid, c, t, u, nt, j, v, fv, nc, nid, cf, end = -1
    cdef bint cutoff = False
    cdef E5 e
    while heap.size() > 0:
        e = pop5(heap)
        sid = e.s
        c = e.b
        if sid < 0:
            end = -1 - sid
            break
        if g.closed[sid] or c != g.cval[sid]:
            continue
        g.closed[sid] = 1
        expansions += 1
        t = sid // n
        u = sid - t * n
        if u == goal and tb.may_finish_at(t):
            cf = c + (cat.rest_count(u, t, g.ptr[u + 1] - 1) if use_cat else 0)
            if cf < c_cap:
                push5(heap, t if keyed else 0, cf, -t, counter, -1 - sid)
                counter += 1
        if max_expansions >= 0 and expansions > max_expansions:
            cutoff = True
            break
        nt = t + 1
        if use_cat:
            cat.near_agents(u, nt, near)
        for j in range(g.ptr[u], g.ptr[u + 1]):
            v = g.succ[j]
            if tb.has_vertex(v, nt) or tb.has_motion(u, v, nt):
                continue
            if tb.clear and tb.blocked(u, v, nt):
                continue
            if (marked and nt <= last_mark) or tb.clear:
                fv = f_at(tb, h, dist, v, nt, unreachable)
            else:
                fv = nt + h[v]
            if fv < 0 or fv > cap:
                continue
            nc = c + (cat.move_count(u, j, v, nt, near) if use_cat else 0)
            if nc >= c_cap:
                continue
            nid = nt * n + v
            g.ensure(nid)
            if g.stamp[nid] != stamp:
                g.stamp[nid] = stamp
                g.cval[nid] = nc
                g.par[nid] = sid
                g.closed[nid] = 0
            elif not g.closed[nid] and nc < g.cval[nid]:
                g.cval[nid] = nc
                g.par[nid] = sid
            else:
                continue
            push5(heap, fv if keyed else 0, nc, -nt, counter, nid)
            counter += 1
    if end < 0:
        return None, expansions, cutoff
    return _trace(g, end), expansions, False


def reserved_astar(Graph g, Cat cat, const int64_t[::1] h, int64_t start, int64_t goal, int64_t unreachable,
                   double deadline):
    """``search.astar.reserved_astar``, state for state: (path or None, expansions). Space-time A*
    whose moves conflict with none of ``cat``'s paths; time is folded at the paths' horizon + 1,
    where an agent may stop at its goal once resting there meets no later move. Raises
    TimeoutError when ``time.perf_counter()`` passes ``deadline`` (tested every 1024 expansions)."""
    if h[start] >= unreachable:
        return None, 0
    cdef int64_t n = g.n, after = cat.horizon + 1
    cdef int64_t stamp = g.open_start(start, 0)
    cdef vector[E5] heap
    cdef vector[int64_t] near
    push5(heap, h[start], 0, 0, 0, start)  # payload: the unfolded state t * n + v
    cdef int64_t counter = 1, expansions = 0, real, key, t, u, nt, j, v, nk
    cdef E5 e
    while heap.size() > 0:
        e = pop5(heap)
        real = e.s
        t = real // n
        u = real - t * n
        key = (t if t < after else after) * n + u
        if g.closed[key]:
            continue
        g.closed[key] = 1
        expansions += 1
        if expansions % 1024 == 0 and _now() > deadline:
            raise TimeoutError
        if u == goal and cat.rest_count(u, t, g.ptr[u + 1] - 1) == 0:
            return _trace(g, key), expansions
        nt = t + 1
        cat.near_agents(u, nt, near)
        for j in range(g.ptr[u], g.ptr[u + 1]):
            v = g.succ[j]
            if h[v] >= unreachable:
                continue
            nk = (nt if nt < after else after) * n + v
            g.ensure(nk)
            if g.stamp[nk] == stamp and g.closed[nk]:
                continue
            if cat.move_count(u, j, v, nt, near) != 0:
                continue
            if g.stamp[nk] != stamp:
                g.stamp[nk] = stamp
                g.closed[nk] = 0
            elif g.cval[nk] <= nt:
                continue
            g.cval[nk] = nt
            g.par[nk] = key
            push5(heap, nt + h[v], -nt, counter, 0, nt * n + v)
            counter += 1
    return None, expansions


cdef list _trace(Graph g, int64_t sid):
    cdef int64_t n = g.n
    out = []
    while sid != -1:
        out.append(sid % n)
        sid = g.par[sid]
    out.reverse()
    return out


# --------------------------------------------------------------------------------------------
# SIPP segments (``search.sipp._segment``).
# --------------------------------------------------------------------------------------------
cdef class Intervals:
    """``search.sipp.safe_intervals`` as arrays: vertex v's intervals are
    ``(lo[off[v] + i], hi[off[v] + i])`` for i < cnt[v]; cnt 0 means the single interval
    [0, INF), -1 none (a vertex cleared for good from time 0). State slot of (v, i): v for an unconstrained vertex, n + off[v] + i otherwise."""

    cdef vector[int64_t] off, cnt, lo, hi, owner
    cdef int64_t n

    def __init__(self, dict iv, int64_t n):
        self.n = n
        self.off.resize(n, 0)
        self.cnt.resize(n, 0)
        for v, lst in iv.items():
            self.off[v] = self.lo.size()
            self.cnt[v] = len(lst) if lst else -1  # -1: no safe interval at all
            for c, d in lst:
                self.lo.push_back(c)
                self.hi.push_back(d)
                self.owner.push_back(v)

    def as_lists(self):
        """Per vertex: None (unconstrained) or its intervals ``[(lo, hi), ...]`` (for tests)."""
        out = []
        cdef int64_t v, i
        for v in range(self.n):
            if self.cnt[v] == 0:
                out.append(None)
            else:
                out.append([(self.lo[self.off[v] + i], self.hi[self.off[v] + i]) for i in range(max(self.cnt[v], 0))])
        return out

    cdef inline int64_t vertex(self, int64_t s) noexcept:
        return s if s < self.n else self.owner[s - self.n]

    cdef inline int64_t end_of(self, int64_t s) noexcept:
        return BIG if s < self.n else self.hi[s - self.n]


def sipp_segment(Graph g, Table tb, Intervals iv, const int64_t[::1] h, const int64_t[::1] dist, int64_t static,
                 int64_t start, int64_t t0, int64_t target_v, int64_t target_t, int64_t goal, int64_t cap,
                 int64_t counter, int64_t max_expansions, int64_t unreachable):
    """One segment: to (target_v, target_t) when target_v >= 0, else to ``goal`` (arriving by
    ``cap``; -1 for none). ``static``: -1, or the time from which ``dist`` is the exact cost to
    go. ``counter``: expansions so far, over every segment. Returns (vertices from t0 on or
    None, the vertex whose distance-table tail the caller appends or -1, the new counter)."""
    cdef int64_t n = g.n, INF = BIG
    cdef bint has_target = target_v >= 0
    cdef int64_t target_cap = cap if cap >= 0 else (target_t if has_target else INF)
    cdef int64_t s0 = -1, i, cnt = iv.cnt[start], off = iv.off[start]
    if cnt == 0:
        if t0 >= 0:
            s0 = start
    else:
        for i in range(cnt):
            if iv.lo[off + i] <= t0 <= iv.hi[off + i]:
                s0 = n + off + i
                break
    if s0 < 0 or h[start] >= unreachable:
        return None, -1, counter
    if t0 + h[start] > target_cap:
        return None, -1, counter
    cdef int64_t latest = tb.latest if not has_target else INF
    # per state slot: cval = arrival time, par = parent slot, closed
    cdef int64_t stamp = g.open_start(s0, t0)
    cdef vector[E5] heap
    # (f, -t, pushed, finished, slot)
    push5(heap, t0 + h[start], -t0, 0, 0, s0)
    cdef int64_t pushed = 1, t, u, key, end, wait, last_leave, j, v, hv, cm, a, idx, c, d, hi_, ha
    cdef int64_t done = -1, tail_from = -1, final_t = -1, jlo, cntv, offv
    cdef E5 e
    while heap.size() > 0:
        e = pop5(heap)
        key = e.s
        t = -e.b
        if e.d == 1:  # a finished path: waits at the goal until the length constraint allows
            done = key
            final_t = t
            break
        if g.closed[key] or g.cval[key] != t:
            continue
        g.closed[key] = 1
        counter += 1
        u = iv.vertex(key)
        end = iv.end_of(key)
        if has_target:
            if u == target_v and end >= target_t:
                done = key
                final_t = target_t
                break
        else:
            if t >= latest:
                done = key
                final_t = t
                tail_from = u
                break
            if u == goal and end == INF:
                if tb.may_finish_at(t):
                    done = key
                    final_t = t
                    break
                wait = t if t > tb.fa + 1 else tb.fa + 1
                if wait > t and tb.may_finish_at(wait) and wait <= target_cap:
                    push5(heap, wait, -wait, pushed, 1, key)
                    pushed += 1
        if max_expansions >= 0 and counter > max_expansions:
            return None, -1, counter
        last_leave = end + 1 if end < INF else INF
        for j in range(g.ptr[u], g.ptr[u + 1] - 1):  # neighbours only: waiting is in the interval
            v = g.succ[j]
            hv = h[v]
            if hv >= unreachable:
                continue
            cm = tb.clear_move_from(u, v)  # BIG: never
            cntv = iv.cnt[v]
            if cntv == 0:
                a = t + 1
                while tb.has_motion(u, v, a):
                    a += 1
                if a >= cm:
                    continue
                if static >= 0 and a >= static:
                    hv = dist[v]
                if a > last_leave or hv >= unreachable or a + hv > target_cap:
                    continue
                _spush(g, heap, stamp, v, a, key, hv, pushed)
                pushed += 1
                continue
            offv = iv.off[v]
            # bisect_right(ivs, (t + 1, INF)) - 1: the last interval starting at or before t + 1
            jlo = 0
            while jlo < cntv and iv.lo[offv + jlo] <= t + 1:
                jlo += 1
            jlo = jlo - 1 if jlo > 0 else 0
            for idx in range(jlo, cntv):
                c = iv.lo[offv + idx]
                d = iv.hi[offv + idx]
                if c > last_leave:
                    break
                if d < t + 1:
                    continue
                a = t + 1 if t + 1 > c else c
                hi_ = last_leave if last_leave < d else d
                while a <= hi_ and tb.has_motion(u, v, a):
                    a += 1
                if a >= cm:
                    break  # later intervals arrive later still
                ha = dist[v] if static >= 0 and a >= static else hv
                if a <= hi_ and ha < unreachable and a + ha <= target_cap:
                    _spush(g, heap, stamp, n + offv + idx, a, key, ha, pushed)
                    pushed += 1
    if done < 0:
        return None, -1, counter
    # the vertices per time step from t0, the waits between arrivals filled in
    stops = []
    key = done
    while key != -1:
        stops.append((iv.vertex(key), g.cval[key]))
        key = g.par[key]
    stops.reverse()
    path = [stops[0][0]]
    for i in range(len(stops) - 1):
        u, a = stops[i]
        v, d = stops[i + 1]
        path.extend([u] * (d - a - 1))
        path.append(v)
    path.extend([path[len(path) - 1]] * (final_t - g.cval[done]))
    return path, tail_from, counter


cdef inline int _spush(Graph g, vector[E5]& heap, int64_t stamp, int64_t nkey, int64_t a, int64_t parent,
                        int64_t hv, int64_t pushed) except -1:
    g.ensure(nkey)
    if g.stamp[nkey] == stamp:
        if g.closed[nkey] or g.cval[nkey] <= a:
            return 0
    else:
        g.stamp[nkey] = stamp
        g.closed[nkey] = 0
    g.cval[nkey] = a
    g.par[nkey] = parent
    push5(heap, a + hv, -a, pushed, 0, nkey)
    return 0


# --------------------------------------------------------------------------------------------
# A*-epsilon, ECBS's focal low level (``search.astar_epsilon.focal_astar``).
# --------------------------------------------------------------------------------------------
def focal_astar(Graph g, Table tb, Cat cat, const int64_t[::1] h, int64_t start, int64_t goal, double w,
                int64_t max_expansions, int64_t unreachable):
    """(path, f_min, conflicts) or None, and the expansions. OPEN by (f, state id), FOCAL by
    (conflicts, f, -t, insertion), the states with f above the bound waiting by (f, state id)."""
    cdef int64_t n = g.n
    if not tb.feasible or h[start] >= unreachable or tb.has_vertex(start, 0):
        return None, 0
    cdef bint marked_any = tb.mtimes.size() > 0
    cdef int64_t last_mark = tb.mtimes[tb.mtimes.size() - 1] if marked_any else -1
    cdef int64_t f0 = f_at(tb, h, h, start, 0, unreachable) if marked_any else h[start]
    if f0 < 0:
        return None, 0
    cdef int64_t settle = tb.latest if tb.latest > cat.horizon else cat.horizon
    cdef int64_t stamp = g.open_start(start, 0)
    cdef vector[E5] open_heap, pending, focal
    cdef vector[int64_t] near
    push5(open_heap, f0, start, 0, 0, start)
    push5(focal, 0, f0, 0, 0, start)
    cdef int64_t counter = 1, f_min = f0, expansions = 0, new_min, sid, c, t, u, nt, j, v, k, nf, nid, nc, extra
    cdef int64_t prev, d, best, i, tt
    cdef double bound
    cdef bint fresh
    cdef E5 e
    while focal.size() > 0 or pending.size() > 0:
        while open_heap.size() > 0 and g.closed[open_heap[0].s]:
            pop5(open_heap)
        if open_heap.size() == 0:
            return None, expansions
        new_min = open_heap[0].a
        if new_min > f_min:
            f_min = new_min
            bound = w * f_min
            while pending.size() > 0 and pending[0].a <= bound:
                e = pop5(pending)
                if not g.closed[e.s]:
                    push5(focal, g.cval[e.s], e.a, -(e.s // n), counter, e.s)
                    counter += 1
        if focal.size() == 0:
            continue
        e = pop5(focal)
        sid = e.s
        c = e.a
        if g.closed[sid] or c != g.cval[sid]:
            continue
        g.closed[sid] = 1
        expansions += 1
        t = sid // n
        u = sid - t * n
        if t >= settle:  # nothing changes any more: the rest is a shortest path
            path = _trace(g, sid)
            extra = 0
            prev = u
            tt = t
            while h[prev] > 0:
                d = h[prev] - 1
                best = -1
                for j in range(g.ptr[prev], g.ptr[prev + 1] - 1):
                    if h[g.succ[j]] == d and (best < 0 or g.succ[j] < best):
                        best = g.succ[j]
                tt += 1
                cat.near_agents(prev, tt, near)
                extra += cat.move_count(prev, _slot_of(g, prev, best), best, tt, near)
                path.append(best)
                prev = best
            return (path, f_min, c + extra), expansions
        if u == goal and tb.may_finish_at(t):
            return (_trace(g, sid), f_min, c + cat.rest_count(u, t, g.ptr[u + 1] - 1)), expansions
        if max_expansions >= 0 and expansions > max_expansions:
            return None, expansions
        nt = t + 1
        bound = w * f_min
        cat.near_agents(u, nt, near)
        for j in range(g.ptr[u], g.ptr[u + 1]):
            v = g.succ[j]
            if h[v] >= unreachable or tb.has_vertex(v, nt) or tb.has_motion(u, v, nt):
                continue
            k = cat.move_count(u, j, v, nt, near)
            if marked_any and nt <= last_mark:
                nf = f_at(tb, h, h, v, nt, unreachable)
                if nf < 0:
                    continue
            else:
                nf = nt + h[v]
            nid = nt * n + v
            nc = c + k
            g.ensure(nid)
            fresh = g.stamp[nid] != stamp
            if fresh:
                g.stamp[nid] = stamp
                g.cval[nid] = nc
                g.par[nid] = sid
                g.closed[nid] = 0
                push5(open_heap, nf, nid, 0, 0, nid)
            elif not g.closed[nid] and nc < g.cval[nid]:
                g.cval[nid] = nc
                g.par[nid] = sid
            else:
                continue
            if nf <= bound:
                push5(focal, nc, nf, -nt, counter, nid)
                counter += 1
            elif fresh:
                push5(pending, nf, nid, 0, 0, nid)
    return None, expansions


cdef int64_t _slot_of(Graph g, int64_t u, int64_t v):
    cdef int64_t j
    for j in range(g.ptr[u], g.ptr[u + 1]):
        if g.succ[j] == v:
            return j
    return g.ptr[u + 1] - 1


# --------------------------------------------------------------------------------------------
# Paths as arrays: every agent's path padded with its last vertex.
# --------------------------------------------------------------------------------------------
cdef int read_path(object p, vector[int64_t]& out) except -1:
    """``out`` = the vertices of ``p`` (a list, or an int32 / int64 array)."""
    cdef const int32_t[::1] a32
    cdef const int64_t[::1] a64
    cdef Py_ssize_t i
    out.clear()
    if isinstance(p, np.ndarray) and p.ndim == 1 and p.flags.c_contiguous:
        if p.dtype == np.int32:
            a32 = p
            for i in range(a32.shape[0]):
                out.push_back(a32[i])
            return 0
        if p.dtype == np.int64:
            a64 = p
            for i in range(a64.shape[0]):
                out.push_back(a64[i])
            return 0
    for x in p:
        out.push_back(x)
    return 0


cdef int pad_all(paths, vector[int64_t]& V, int64_t& S) except -1:
    """``V[j * (S + 1) + s]``: agent j's vertex at time s, S the longest path's steps."""
    cdef int64_t m = len(paths), j, s, L
    cdef vector[vector[int64_t]] rows
    rows.resize(m)
    S = 0
    for j in range(m):
        read_path(paths[j], rows[j])
        L = rows[j].size()
        if L == 0:
            raise ValueError("an empty path")
        if L - 1 > S:
            S = L - 1
    V.resize(m * (S + 1))
    for j in range(m):
        L = rows[j].size()
        for s in range(S + 1):
            V[j * (S + 1) + s] = rows[j][s if s < L else L - 1]
    return 0


# --------------------------------------------------------------------------------------------
# Conflict rows and tables (``search.conflicts.ConflictDetector`` with the NumPy backend).
# --------------------------------------------------------------------------------------------
cdef int64_t NO_CONFLICT = 1 << 30
cdef int ROW_SCALAR_MAX = 48  # ConflictDetector.ROW_SCALAR_MAX


cdef class Detector:
    """One instance's conflict queries: ``row`` is ``ConflictDetector.row`` (its midpoint screen,
    then the scalar test when at most ``ROW_SCALAR_MAX`` (agent, step) pairs survive, else the
    NumPy formulas), ``table`` its all-pairs table, ``summary`` the table's first conflicting pair
    and count."""

    cdef Graph g
    cdef vector[double] radii
    cdef int model
    cdef public int64_t m

    def __init__(self, Graph g, radii, int model):
        self.g = g
        for r in radii:
            self.radii.push_back(r)
        self.model = model
        self.m = self.radii.size()

    def row(self, paths, int64_t k):
        cdef int64_t m = self.m, S = 0
        if len(paths) != m:
            raise ValueError(f"expected {m} paths, got {len(paths)}")
        earliest = np.full(m, NO_CONFLICT, dtype=np.int32)
        endpoint = np.zeros(m, dtype=np.bool_)
        cdef int32_t[::1] e = earliest
        cdef uint8_t[::1] ep = endpoint.view(np.uint8)
        cdef vector[int64_t] V
        pad_all(paths, V, S)
        if m < 2 or S < 1:
            return earliest, endpoint
        if self.model == 2:
            self._graph_row(V, S, k, e, ep)
        else:
            self._pruned_row(V, S, k, e, ep)
        return earliest, endpoint

    cdef void _graph_row(self, const vector[int64_t]& V, int64_t S, int64_t k, int32_t[::1] e, uint8_t[::1] ep) noexcept:
        cdef int64_t j, s, ua, va, ub, vb, W = S + 1
        for j in range(self.m):
            if j == k:
                continue
            for s in range(S):
                ua = V[k * W + s]
                va = V[k * W + s + 1]
                ub = V[j * W + s]
                vb = V[j * W + s + 1]
                if va == vb or (ua == vb and ub == va and ua != va):
                    e[j] = s + 1
                    ep[j] = va == vb
                    break

    cdef void _pruned_row(self, const vector[int64_t]& V, int64_t S, int64_t k, int32_t[::1] e, uint8_t[::1] ep) noexcept:
        cdef int64_t m = self.m, W = S + 1, j, s, a0, a1, b0, b1, survivors = 0
        cdef Graph g = self.g
        cdef vector[double] mx, my, hf
        mx.resize(m * S)
        my.resize(m * S)
        hf.resize(m * S)
        cdef double dx, dy, lim, rs, thr
        for j in range(m):
            for s in range(S):
                a0 = V[j * W + s]
                a1 = V[j * W + s + 1]
                mx[j * S + s] = 0.5 * (g.px[a0] + g.px[a1])
                my[j * S + s] = 0.5 * (g.py[a0] + g.py[a1])
                dx = g.px[a1] - g.px[a0]
                dy = g.py[a1] - g.py[a0]
                hf[j * S + s] = 0.5 * sqrt(dx * dx + dy * dy)
        cdef vector[char] cand
        cand.resize(m * S, 0)
        for j in range(m):
            if j == k:
                continue
            rs = self.radii[j] + self.radii[k]
            for s in range(S):
                dx = mx[j * S + s] - mx[k * S + s]
                dy = my[j * S + s] - my[k * S + s]
                lim = hf[j * S + s] + hf[k * S + s] + (rs + EPS)
                if dx * dx + dy * dy < lim * lim:
                    cand[j * S + s] = 1
                    survivors += 1
        if survivors == 0:
            return
        cdef bint scalar = survivors <= ROW_SCALAR_MAX
        cdef bint hit
        for j in range(m):
            if j == k:
                continue
            rs = self.radii[j] + self.radii[k]
            for s in range(S):
                if not cand[j * S + s]:
                    continue
                a0 = V[k * W + s]
                a1 = V[k * W + s + 1]
                b0 = V[j * W + s]
                b1 = V[j * W + s + 1]
                if scalar:
                    hit = scalar_conflict(self.model, g.px[a0], g.py[a0], g.px[a1], g.py[a1], g.px[b0], g.py[b0],
                                          g.px[b1], g.py[b1], rs)
                    thr = pow(rs + EPS, 2.0)
                else:
                    hit = np_conflict(self.model, g.px[a0], g.py[a0], g.px[a1], g.py[a1], g.px[b0], g.py[b0],
                                      g.px[b1], g.py[b1], rs)
                    thr = (rs + EPS) * (rs + EPS)
                if hit:
                    dx = g.px[a1] - g.px[b1]
                    dy = g.py[a1] - g.py[b1]
                    e[j] = s + 1
                    ep[j] = dx * dx + dy * dy < thr
                    break

    def table(self, paths):
        """``(earliest, endpoint)``, `[M, M]` each: every pair's first conflicting step, the
        NumPy formulas throughout (``ConflictDetector.table``)."""
        cdef int64_t m = self.m, S = 0, i, j, s, ua, va, ub, vb, W
        if len(paths) != m:
            raise ValueError(f"expected {m} paths, got {len(paths)}")
        earliest = np.full((m, m), NO_CONFLICT, dtype=np.int32)
        endpoint = np.zeros((m, m), dtype=np.bool_)
        cdef int32_t[:, ::1] e = earliest
        cdef uint8_t[:, ::1] ep = endpoint.view(np.uint8)
        cdef vector[int64_t] V
        pad_all(paths, V, S)
        if m < 2 or S < 1:
            return earliest, endpoint
        W = S + 1
        cdef Graph g = self.g
        cdef double rs, dx, dy
        cdef bint hit, end
        for i in range(m):
            for j in range(i + 1, m):
                rs = self.radii[i] + self.radii[j]
                for s in range(S):
                    ua = V[i * W + s]
                    va = V[i * W + s + 1]
                    ub = V[j * W + s]
                    vb = V[j * W + s + 1]
                    if self.model == 2:
                        end = va == vb
                        hit = end or (ua == vb and ub == va and ua != va)
                    else:
                        hit = np_conflict(self.model, g.px[ua], g.py[ua], g.px[va], g.py[va], g.px[ub], g.py[ub],
                                          g.px[vb], g.py[vb], rs)
                        dx = g.px[va] - g.px[vb]
                        dy = g.py[va] - g.py[vb]
                        end = dx * dx + dy * dy < (rs + EPS) * (rs + EPS)
                    if hit:
                        e[i, j] = e[j, i] = s + 1
                        ep[i, j] = ep[j, i] = end
                        break
        return earliest, endpoint


def table_summary(const int32_t[:, ::1] e, endpoint):
    """``(number of conflicting pairs, ConflictTable.first_pair())`` of a conflict table."""
    cdef const uint8_t[:, ::1] ep = endpoint.view(np.uint8)
    cdef int64_t m = e.shape[0], i, j, num = 0, bi = -1, bj = -1
    cdef int32_t best = NO_CONFLICT
    for i in range(m):
        for j in range(i + 1, m):
            if e[i, j] < NO_CONFLICT:
                num += 1
                if e[i, j] < best:
                    best = e[i, j]
                    bi = i
                    bj = j
    if bi < 0:
        return num, None
    return num, (bi, bj, int(best), bool(ep[bi, bj]))



def table_counts(const int32_t[:, ::1] e, endpoint, int64_t agent):
    """Of a conflict table: ``(conflicting pairs, agents in a conflict, the conflicts of agent
    (0 when agent < 0), the earliest conflicting step (NO_CONFLICT when none), endpoint pairs)``,
    the counts ``jgt.linear.batch_node_features`` takes from the same table."""
    cdef const uint8_t[:, ::1] ep = endpoint.view(np.uint8)
    cdef int64_t m = e.shape[0], i, j, pairs = 0, agents = 0, mine = 0, ends = 0
    cdef int32_t best = NO_CONFLICT
    cdef bint any_
    for i in range(m):
        any_ = False
        for j in range(m):
            if e[i, j] < NO_CONFLICT:
                any_ = True
                if i == agent:
                    mine += 1
                if j > i:
                    pairs += 1
                    if e[i, j] < best:
                        best = e[i, j]
                    if ep[i, j]:
                        ends += 1
        if any_:
            agents += 1
    return pairs, agents, mine, int(best), ends

# --------------------------------------------------------------------------------------------
# MDDs (``search.mdd.mdd_levels``, then ``singletons``) and the distances under clear
# constraints (``ConstraintTable.reduced_distances``).
# --------------------------------------------------------------------------------------------
cdef inline bint mdd_ok(Table tb, const int64_t[::1] h, int64_t v, int64_t t, int64_t cost) noexcept:
    if t + h[v] > cost:
        return False
    cdef size_t k
    for k in range(tb.mtimes.size()):
        if tb.mtimes[k] == t:
            return tb.mverts[k] == v
        if tb.mtimes[k] > t:  # the next landmark must stay within reach
            return tb.ldist[k][v] <= tb.mtimes[k] - t
    return True


def mdd_singletons(Graph g, Table tb, const int64_t[::1] h, int64_t start, int64_t goal, int64_t cost,
                   int64_t unreachable):
    """``singletons(mdd_levels(...))``: per time step of the agent's MDD at arrival ``cost``, its
    only vertex, or -1 where it has several; ``()`` when no path obeys the table at that cost."""
    if (not tb.feasible or tb.has_vertex(start, 0) or (tb.mtimes.size() > 0 and tb.mtimes[0] == 0
            and tb.mverts[0] != start) or not tb.may_finish_at(cost)):
        return ()
    if g.vmark.size() < <size_t>g.n:
        g.vmark.resize(g.n, 0)
    cdef vector[vector[int64_t]] fwd
    fwd.resize(cost + 1)
    fwd[0].push_back(start)
    cdef int64_t t, j, u, v, mark
    cdef size_t a
    for t in range(1, cost + 1):
        g.mcount += 1
        mark = g.mcount
        for a in range(fwd[t - 1].size()):
            u = fwd[t - 1][a]
            for j in range(g.ptr[u], g.ptr[u + 1]):
                v = g.succ[j]
                if g.vmark[v] == mark or h[v] >= unreachable or tb.has_vertex(v, t) or tb.has_motion(u, v, t):
                    continue
                if tb.clear and tb.blocked(u, v, t):
                    continue
                if not mdd_ok(tb, h, v, t, cost):
                    continue
                g.vmark[v] = mark
                fwd[t].push_back(v)
        if fwd[t].size() == 0:
            return ()
    cdef bint found = False
    for a in range(fwd[cost].size()):
        found = found or fwd[cost][a] == goal
    if not found:
        return ()
    out = [-1] * (cost + 1)
    out[cost] = goal
    cdef vector[int64_t] below, level
    below.push_back(goal)
    cdef bint keep
    for t in range(cost, 0, -1):
        g.mcount += 1
        mark = g.mcount
        for a in range(below.size()):
            g.vmark[below[a]] = mark
        level.clear()
        for a in range(fwd[t - 1].size()):
            u = fwd[t - 1][a]
            keep = False
            for j in range(g.ptr[u], g.ptr[u + 1]):
                v = g.succ[j]
                if g.vmark[v] == mark and not tb.has_motion(u, v, t) and not (tb.clear and tb.blocked(u, v, t)):
                    keep = True
                    break
            if keep:
                level.push_back(u)
        if level.size() == 1:
            out[t - 1] = level[0]
        below.swap(level)
    return tuple(out)


def reduced_distances(Graph g, Table tb, int64_t goal, int64_t unreachable):
    """Hop distances to ``goal`` with ``tb``'s clear vertices and moves removed (`[N]` int64;
    ``tb`` None: none removed)."""
    cdef bint clear = tb is not None and tb.clear
    cdef int64_t n = g.n, v, u, j
    out = np.full(n, unreachable, dtype=np.int64)
    cdef int64_t[::1] d = out
    cdef vector[int64_t] frontier, nxt
    d[goal] = 0
    frontier.push_back(goal)
    cdef size_t a
    while frontier.size() > 0:
        nxt.clear()
        for a in range(frontier.size()):
            v = frontier[a]
            for j in range(g.ptr[v], g.ptr[v + 1] - 1):  # the neighbours, not the wait
                u = g.succ[j]
                if d[u] != unreachable:
                    continue
                if clear and (tb.cvfrom[u] != BIG or tb.clear_move_from(u, v) != BIG):
                    continue
                d[u] = d[v] + 1
                nxt.push_back(u)
        frontier.swap(nxt)
    return out


# --------------------------------------------------------------------------------------------
# Disjoint splitting's scans over every move (``search.splitting.DisjointSplitter``).
# --------------------------------------------------------------------------------------------
cdef class Grid:
    """The roadmap's vertices bucketed in square cells as wide as its longest edge: the vertices
    within a radius of a point, without a scan over all of them."""

    cdef double x0, y0, cell
    cdef int64_t w, h
    cdef vector[int64_t] start, items
    cdef public double longest

    def __init__(self, Graph g):
        cdef int64_t n = g.n, v, j, c, cx, cy
        cdef double x1, y1, dx, dy, d
        self.longest = 0.0
        for v in range(n):
            for j in range(g.ptr[v], g.ptr[v + 1] - 1):
                dx = g.px[g.succ[j]] - g.px[v]
                dy = g.py[g.succ[j]] - g.py[v]
                d = sqrt(dx * dx + dy * dy)
                if d > self.longest:
                    self.longest = d
        self.x0 = min(g.px) if n else 0.0
        self.y0 = min(g.py) if n else 0.0
        x1 = max(g.px) if n else 0.0
        y1 = max(g.py) if n else 0.0
        self.cell = self.longest if self.longest > 0 else 1.0
        self.w = <int64_t>((x1 - self.x0) / self.cell) + 1
        self.h = <int64_t>((y1 - self.y0) / self.cell) + 1
        cdef vector[int64_t] count
        count.resize(self.w * self.h + 1, 0)
        cdef vector[int64_t] cell_of
        cell_of.resize(n)
        for v in range(n):
            cx = min(<int64_t>((g.px[v] - self.x0) / self.cell), self.w - 1)
            cy = min(<int64_t>((g.py[v] - self.y0) / self.cell), self.h - 1)
            c = cy * self.w + cx
            cell_of[v] = c
            count[c + 1] += 1
        for c in range(self.w * self.h):
            count[c + 1] += count[c]
        self.start = count
        self.items.resize(n)
        for v in range(n):  # ascending within each cell
            c = cell_of[v]
            self.items[count[c]] = v
            count[c] += 1

    cdef void near(self, Graph g, double x, double y, double r, vector[int64_t]& out) noexcept:
        """The vertices within distance ``r`` of (x, y), ascending."""
        out.clear()
        cdef int64_t cx0 = <int64_t>((x - r - self.x0) / self.cell) - 1, cx1 = <int64_t>((x + r - self.x0) / self.cell) + 1
        cdef int64_t cy0 = <int64_t>((y - r - self.y0) / self.cell) - 1, cy1 = <int64_t>((y + r - self.y0) / self.cell) + 1
        cdef int64_t cx, cy, k, v
        cdef double dx, dy
        cx0 = max(cx0, 0)
        cy0 = max(cy0, 0)
        cx1 = min(cx1, self.w - 1)
        cy1 = min(cy1, self.h - 1)
        for cy in range(cy0, cy1 + 1):
            for cx in range(cx0, cx1 + 1):
                for k in range(self.start[cy * self.w + cx], self.start[cy * self.w + cx + 1]):
                    v = self.items[k]
                    dx = g.px[v] - x
                    dy = g.py[v] - y
                    if dx * dx + dy * dy <= r * r:
                        out.push_back(v)
        sort(out.begin(), out.end())


# rounding slack of the screens below: far above float64 error at roadmap scales, far below any
# distance that matters
cdef double SLACK = 1e-7


def moves_conflicting(Graph g, Grid grid, int64_t u, int64_t v, double rsum, int model):
    """The moves that conflict with u -> v in the same step (the NumPy formulas of
    ``motion_conflicts``), in ``DisjointSplitter``'s order (the roadmap's edges in CSR order,
    then the waits by vertex). Only moves out of vertices within reach are tested: a move a -> b
    that comes within rsum of u -> v starts within |u v| + the longest edge + rsum of u."""
    cdef double dx = g.px[v] - g.px[u], dy = g.py[v] - g.py[u]
    cdef double r = sqrt(dx * dx + dy * dy) + grid.longest + rsum + EPS + SLACK
    cdef vector[int64_t] cand
    grid.near(g, g.px[u], g.py[u], r, cand)
    out = []
    cdef size_t i
    cdef int64_t a, b, j
    for i in range(cand.size()):
        a = cand[i]
        for j in range(g.ptr[a], g.ptr[a + 1] - 1):
            b = g.succ[j]
            if np_conflict(model, g.px[u], g.py[u], g.px[v], g.py[v], g.px[a], g.py[a], g.px[b], g.py[b], rsum):
                out.append((a, b))
    for i in range(cand.size()):
        a = cand[i]
        if np_conflict(model, g.px[u], g.py[u], g.px[v], g.py[v], g.px[a], g.py[a], g.px[a], g.py[a], rsum):
            out.append((a, a))
    return out


def moves_near(Graph g, Grid grid, int64_t v, double rsum):
    """The moves (not waits) whose segment passes within ``rsum`` of v (the NumPy point-segment
    distance), in CSR order; only moves out of vertices within the longest edge + rsum of v."""
    cdef double thr2 = pow(rsum + EPS, 2.0)
    cdef vector[int64_t] cand
    grid.near(g, g.px[v], g.py[v], grid.longest + rsum + EPS + SLACK, cand)
    out = []
    cdef size_t i
    cdef int64_t a, b, j
    for i in range(cand.size()):
        a = cand[i]
        for j in range(g.ptr[a], g.ptr[a + 1] - 1):
            b = g.succ[j]
            if psd2_np(g.px[v], g.py[v], g.px[a], g.py[a], g.px[b], g.py[b]) < thr2:
                out.append((a, b))
    return out


# --------------------------------------------------------------------------------------------
# SIPP's safe intervals from a compiled table, and the tail read off a distance table.
# --------------------------------------------------------------------------------------------
def intervals_of(Table tb):
    """``Intervals(safe_intervals(table), n)`` computed from the compiled table: vertex
    constraints remove their time, waits (motions v -> v) split the interval, clear vertices
    end it for good."""
    cdef int64_t n = tb.n, key, v, t, u, w
    cdef vector[int64_t] items  # (v * 2^32 + t) * 2 + (0 blocked, 1 split)
    cdef size_t a
    for a in range(tb.vkeys.size()):
        key = tb.vkeys[a]
        t = key // n
        v = key - t * n
        items.push_back(((v << 32) + t) * 2)
    for a in range(tb.mkeys.size()):
        key = tb.mkeys[a]
        w = key % n
        u = (key // n) % n
        if u == w:
            t = key // (n * n)
            items.push_back(((w << 32) + t) * 2 + 1)
    sort(items.begin(), items.end())
    cdef Intervals iv = Intervals.__new__(Intervals)
    iv.n = n
    iv.off.resize(n, 0)
    iv.cnt.resize(n, 0)
    cdef vector[int64_t] los, his
    cdef size_t b = 0, c
    cdef int64_t start, kind, prev
    while b < items.size():
        v = items[b] >> 33
        los.clear()
        his.clear()
        start = 0
        prev = -1
        c = b
        while c < items.size() and (items[c] >> 33) == v:
            t = (items[c] >> 1) & 0xFFFFFFFF
            kind = items[c] & 1
            # a time both blocked and split acts as blocked (it sorts first); repeats do nothing
            if t != prev:
                if start <= t - 1:
                    los.push_back(start)
                    his.push_back(t - 1)
                if kind == 0:
                    start = start if start > t + 1 else t + 1
                else:
                    start = start if start > t else t
                prev = t
            c += 1
        los.push_back(start)
        his.push_back(BIG)
        _set_intervals(iv, v, los, his, tb.cvfrom[v] if tb.clear else BIG)
        b = c
    if tb.clear:
        for v in range(n):
            if tb.cvfrom[v] != BIG and iv.cnt[v] == 0:
                los.clear()
                his.clear()
                los.push_back(0)
                his.push_back(BIG)
                _set_intervals(iv, v, los, his, tb.cvfrom[v])
    return iv


cdef void _set_intervals(Intervals iv, int64_t v, const vector[int64_t]& los, const vector[int64_t]& his,
                         int64_t tf) noexcept:
    """Vertex v's intervals, cut at ``tf`` (forbidden for good from then; BIG: never)."""
    iv.off[v] = iv.lo.size()
    cdef size_t i
    cdef int64_t k = 0
    for i in range(los.size()):
        if tf == BIG:
            iv.lo.push_back(los[i])
            iv.hi.push_back(his[i])
            iv.owner.push_back(v)
            k += 1
        elif los[i] < tf:
            iv.lo.push_back(los[i])
            iv.hi.push_back(his[i] if his[i] < tf - 1 else tf - 1)
            iv.owner.push_back(v)
            k += 1
    iv.cnt[v] = k if k > 0 else -1


def tail_of(Graph g, Table tb, const int64_t[::1] d, int64_t v):
    """``search.astar.tail``: the rest of a path from v down ``d`` (the lowest vertex id among
    equal choices, avoiding the clear constraints' moves)."""
    out = []
    cdef int64_t j, w, best, want
    while d[v] > 0:
        want = d[v] - 1
        best = -1
        for j in range(g.ptr[v], g.ptr[v + 1] - 1):
            w = g.succ[j]
            if d[w] == want and (best < 0 or w < best):
                if tb.clear and tb.clear_move_from(v, w) != BIG:
                    continue
                best = w
        if best < 0:
            raise ValueError("no way down the distance table")
        v = best
        out.append(v)
    return out


def hop_distances(Graph g, int64_t goal, int64_t unreachable):
    """`[N]` int64 hops from each vertex to ``goal`` (breadth-first from the goal: the roadmap
    must be symmetric)."""
    return reduced_distances(g, None, goal, unreachable)


# --------------------------------------------------------------------------------------------
# A meta-agent's joint search (``search.joint.joint_search``), operator decomposition.
# --------------------------------------------------------------------------------------------
cdef struct JNode:
    int64_t cfg0, cfg1, cfg2
    int64_t bef0, bef1, bef2
    int64_t arr0, arr1, arr2
    int64_t done, t, k, g, conf, anc


cdef inline int64_t jget(const int64_t* a, int64_t i) noexcept:
    return a[i]


cdef inline bint jallowed(Table tb, const int64_t[::1] h, int64_t u, int64_t v, int64_t t,
                          int64_t unreachable) noexcept:
    if h[v] >= unreachable or tb.has_vertex(v, t) or tb.has_motion(u, v, t):
        return False
    if tb.clear and tb.blocked(u, v, t):
        return False
    cdef size_t i
    for i in range(tb.mtimes.size()):
        if tb.mtimes[i] == t:
            return tb.mverts[i] == v
        if tb.mtimes[i] > t:
            return tb.ldist[i][v] <= tb.mtimes[i] - t
    return True


def joint_astar(Graph g, list tables, list hs, list cats, starts, goals, rsum, list earliest, int64_t horizon,
                int model, int64_t unreachable, check, int64_t max_nodes):
    """``search.joint.joint_search`` over the compiled tables: (paths or None, expansions).
    ``tables``, ``hs``, ``cats``: per member (``cats`` None for no tie-break); ``rsum``: the
    members' radius sums as a list of lists; ``earliest``: each member's earliest arrival its
    goal test allows; ``horizon``: past it nothing depends on time. Returns (None, -1) when
    ``max_nodes`` nodes were generated without an answer."""
    cdef int64_t m = len(starts), a, b, k
    if m < 1 or m > 3:
        raise ValueError("a meta-agent has 1 to 3 members")
    cdef Table tb0 = tables[0], tb1 = tables[1] if m > 1 else tables[0], tb2 = tables[2] if m > 2 else tables[0]
    cdef Table tk
    cdef const int64_t[::1] h0 = hs[0]
    cdef const int64_t[::1] h1 = hs[1] if m > 1 else hs[0]
    cdef const int64_t[::1] h2 = hs[2] if m > 2 else hs[0]
    cdef bint use_cat = cats is not None
    cdef Cat ct0 = cats[0] if use_cat else None
    cdef Cat ct1 = (cats[1] if m > 1 else cats[0]) if use_cat else None
    cdef Cat ct2 = (cats[2] if m > 2 else cats[0]) if use_cat else None
    cdef Cat ck
    cdef int64_t st[3]
    cdef int64_t gl[3]
    cdef int64_t ea[3]
    cdef double rs[3][3]
    for a in range(m):
        st[a] = starts[a]
        gl[a] = goals[a]
        ea[a] = earliest[a]
        for b in range(m):
            rs[a][b] = rsum[a][b]
    cdef vector[JNode] arena
    cdef JNode nd, ch
    nd.cfg0 = st[0]
    nd.cfg1 = st[1] if m > 1 else 0
    nd.cfg2 = st[2] if m > 2 else 0
    nd.bef0, nd.bef1, nd.bef2 = nd.cfg0, nd.cfg1, nd.cfg2
    nd.arr0 = nd.arr1 = nd.arr2 = 0
    nd.done = nd.t = nd.k = nd.g = nd.conf = 0
    nd.anc = -1
    arena.push_back(nd)
    cdef int64_t f0 = 0
    for a in range(m):
        f0 += _jbound(a, st[a], 0, h0, h1, h2, ea)
    cdef vector[E5] heap
    push5(heap, f0, 0, 0, 0, 0)
    cdef int64_t counter = 1, expansions = 0, full = (1 << m) - 1
    cdef cset[pair[int64_t, int64_t]] closed
    cdef pair[int64_t, int64_t] key
    cdef E5 e
    cdef int64_t f, c, idx, t, nt, u, v, j, depth, extra, nf, tau, W = g.n + 1
    cdef int64_t cfg[3]
    cdef int64_t bef[3]
    cdef vector[int64_t] near
    cdef bint resting, last, bad
    while heap.size() > 0:
        e = pop5(heap)
        f = e.a
        c = e.b
        idx = e.s
        nd = arena[idx]
        cfg[0], cfg[1], cfg[2] = nd.cfg0, nd.cfg1, nd.cfg2
        bef[0], bef[1], bef[2] = nd.bef0, nd.bef1, nd.bef2
        t = nd.t
        k = nd.k
        if k == 0:
            tau = t if t < horizon else horizon
            key.first = (cfg[0] * W + cfg[1]) * W + cfg[2]
            key.second = nd.done * (horizon + 1) + tau
            if closed.count(key):
                continue
            closed.insert(key)
            if nd.done == full:
                return _jpaths(arena, idx, m), expansions
            nd.anc = idx  # the children's last full node is this one
            expansions += 1
            if check is not None and expansions % 2048 == 0:
                check()
            for a in range(m):
                tk = tb0 if a == 0 else (tb1 if a == 1 else tb2)
                if not (nd.done >> a) & 1 and cfg[a] == gl[a] and tk.may_finish_at(t):
                    extra = 0
                    if use_cat:
                        ck = ct0 if a == 0 else (ct1 if a == 1 else ct2)
                        extra = ck.rest_count(cfg[a], t, g.ptr[cfg[a] + 1] - 1)
                    ch = nd
                    ch.bef0, ch.bef1, ch.bef2 = cfg[0], cfg[1], cfg[2]
                    ch.done = nd.done | (1 << a)
                    if a == 0:
                        ch.arr0 = t
                    elif a == 1:
                        ch.arr1 = t
                    else:
                        ch.arr2 = t
                    ch.conf = nd.conf + extra
                    ch.anc = idx
                    arena.push_back(ch)
                    push5(heap, f, c + extra, -t * (m + 1), counter, arena.size() - 1)
                    counter += 1
                    if counter > max_nodes:
                        return None, -1
        nt = t + 1
        u = cfg[k]
        last = k == m - 1
        resting = (nd.done >> k) & 1
        depth = -(t * (m + 1) + k + 1)
        tk = tb0 if k == 0 else (tb1 if k == 1 else tb2)
        if use_cat:
            ck = ct0 if k == 0 else (ct1 if k == 1 else ct2)
            if not resting:
                ck.near_agents(u, nt, near)
        for j in range(g.ptr[u], g.ptr[u + 1]):
            v = g.succ[j]
            if resting and v != u:
                continue
            if not resting and not jallowed(tk, h0 if k == 0 else (h1 if k == 1 else h2), u, v, nt, unreachable):
                continue
            bad = False
            for b in range(k):
                if model == 2:
                    bad = cfg[b] == v or (bef[b] == v and u == cfg[b] and bef[b] != cfg[b])
                else:
                    bad = scalar_conflict(model, g.px[bef[b]], g.py[bef[b]], g.px[cfg[b]], g.py[cfg[b]], g.px[u], g.py[u],
                                          g.px[v], g.py[v], rs[b][k])
                if bad:
                    break
            if bad:
                continue
            ch = nd
            if k == 0:
                ch.cfg0 = v
            elif k == 1:
                ch.cfg1 = v
            else:
                ch.cfg2 = v
            nf = f
            extra = 0
            if not resting:
                ch.g = nd.g + 1
                nf = f - _jbound(k, u, t, h0, h1, h2, ea) + _jbound(k, v, nt, h0, h1, h2, ea)
                if use_cat:
                    extra = ck.move_count(u, j, v, nt, near)
            ch.conf = nd.conf + extra
            if last:
                ch.bef0, ch.bef1, ch.bef2 = ch.cfg0, ch.cfg1, ch.cfg2
                ch.t = nt
                ch.k = 0
            else:
                ch.k = k + 1
            arena.push_back(ch)
            push5(heap, nf, c + extra, depth, counter, arena.size() - 1)
            counter += 1
            if counter > max_nodes:
                return None, -1
    return None, expansions


cdef inline int64_t _jbound(int64_t k, int64_t v, int64_t t, const int64_t[::1] h0, const int64_t[::1] h1,
                            const int64_t[::1] h2, int64_t* ea) noexcept:
    cdef int64_t b = t + (h0[v] if k == 0 else (h1[v] if k == 1 else h2[v]))
    return b if b > ea[k] else ea[k]


cdef list _jpaths(vector[JNode]& arena, int64_t idx, int64_t m):
    cdef dict at = {}
    cdef JNode nd = arena[idx]
    cdef int64_t arr[3]
    arr[0], arr[1], arr[2] = nd.arr0, nd.arr1, nd.arr2
    while idx >= 0:
        nd = arena[idx]
        if nd.t not in at:
            at[nd.t] = (nd.cfg0, nd.cfg1, nd.cfg2)
        idx = nd.anc
    return [[at[t][a] for t in range(arr[a] + 1)] for a in range(m)]
