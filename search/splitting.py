"""How CBS turns a conflict into children.

- ``standard``: one negative constraint per agent (vertex constraint for an endpoint conflict,
  motion constraint otherwise).
- ``disjoint`` (Li, Harabor, Stuckey, Felner, Ma, Koenig, AAAI 2019): agent i is forbidden its
  part of the conflict in one child and *required* to do it in the other (a positive
  constraint); in the second child, every place and move of agent j that would conflict with the
  required one under the instance's conflict model is forbidden to j. The two children share no
  solution, and every conflict-free solution lies in one of them.
- ``biclique``: i avoids a set A of places (or moves) and j a set B at the conflict's step, where
  every member of A conflicts with every member of B (a biclique of the two agents' conflict
  graph at that step, grown greedily from the conflict itself). Both children are strengthened,
  where the disjoint split strengthens only the positive one: with overlapping disks, forbidding
  i one vertex leaves the overlapping neighbours open, and the negative child of either other
  split then repeats the same conflict one vertex over.

Sound implications used for the required part (i at v at time t, or i moving u -> v in step t):
a vertex of j whose disk overlaps i's at that time; for ``swept``, also every move of j in the
adjacent steps whose segment passes within r_i + r_j of the required position (i's segment
starts or ends there); for a required move, every move of j in step t that conflicts with it.
Each is a conflict for *every* completion of i's path, so forbidding it loses no solution.
"""

from __future__ import annotations

import numpy as np

from search.conflicts import EPS, Conflict, motion_conflicts
from search.constraints import ClearFrom, ImpliedConstraints, LengthConstraint, MotionConstraint, VertexConstraint
from search.lru import LRU


def standard_constraints(c: Conflict) -> tuple:
    if c.kind == "vertex":
        return VertexConstraint(c.i, c.to_i, c.t), VertexConstraint(c.j, c.to_j, c.t)
    return MotionConstraint(c.i, c.from_i, c.to_i, c.t), MotionConstraint(c.j, c.from_j, c.to_j, c.t)


class DisjointSplitter:
    """Positive constraints and the negative constraints they imply, for one instance."""

    def __init__(self, instance, kernels, cache: int = 2048):
        """``kernels``: the search's low level (``search.kernels``), whose scans over every move
        this splitter keeps (the same moves, in the same order, on either core); ``cache``: the
        splits' children kept (least recently used dropped)."""
        rm = instance.roadmap
        self.kernels = kernels
        self.model = instance.conflict_model
        self.pos = rm.positions
        self.radii = np.asarray(instance.radii, dtype=np.float64)
        self._near_vertex: dict = {}
        self._near_point_moves: dict = {}
        self._conflicting_moves: dict = {}
        self._steps: dict = {}  # (moves key, step) -> the moves as (u, v, step) triples
        # (negative constraint on i, on j) -> ``children``'s answer, least recently used dropped
        self._children: LRU = LRU(cache)
        self._bicliques: LRU = LRU(cache)

    def _vertices_near(self, v: int, rsum: float) -> list[int]:
        key = (v, rsum)
        if key not in self._near_vertex:
            if self.model == "graph":
                out = [v]
            else:
                d2 = ((self.pos - self.pos[v]) ** 2).sum(axis=1)
                out = np.nonzero(d2 < (rsum + EPS) ** 2)[0].tolist()
            self._near_vertex[key] = out
        return self._near_vertex[key]

    def _moves_near(self, v: int, rsum: float) -> list[tuple[int, int]]:
        """Moves (not waits) whose segment passes within ``rsum`` of vertex ``v`` (swept only)."""
        key = (v, rsum)
        if key not in self._near_point_moves:
            self._near_point_moves[key] = self.kernels.moves_near(v, rsum)
        return self._near_point_moves[key]

    def _moves_conflicting(self, u: int, v: int, rsum: float) -> list[tuple[int, int]]:
        key = (u, v, rsum)
        if key not in self._conflicting_moves:
            if self.model == "graph":
                out = [(v, u)] if u != v else []
            else:
                out = self.kernels.moves_conflicting(u, v, rsum)
            self._conflicting_moves[key] = out
        return self._conflicting_moves[key]

    def _at_step(self, key, moves: list[tuple[int, int]], s: int) -> list[tuple[int, int, int]]:
        out = self._steps.get((key, s))
        if out is None:
            out = self._steps[(key, s)] = [(a, b, s) for a, b in moves]
        return out

    def _around(self, v: int, t: int, rsum: float, steps: tuple[int, ...], vertex: list, motion: list) -> None:
        vertex += [(w, t) for w in self._vertices_near(v, rsum)]
        if self.model == "swept":
            for s in steps:
                if s >= 1:
                    motion += self._at_step((v, rsum), self._moves_near(v, rsum), s)

    def children(self, c: Conflict, agent: int | None = None) -> list[tuple[tuple, int]]:
        """Two ``(constraints, replanned agent)`` pairs: i forbidden its part of ``c``, and i
        required to do it with j kept clear of it. ``agent`` picks i (default ``c.i``)."""
        neg_i, neg_j = standard_constraints(c)
        if agent is not None and agent == c.j:
            neg_i, neg_j = neg_j, neg_i
        # the same conflict recurs all over a constraint tree: its children (immutable) are
        # built once and shared
        return self._children.get((neg_i, neg_j), lambda: self._split(neg_i, neg_j))

    def _split(self, neg_i, neg_j) -> list[tuple[tuple, int]]:
        i, j = neg_i.agent, neg_j.agent
        rsum = float(self.radii[i] + self.radii[j])
        vertex: list = []
        motion: list = []
        pos: VertexConstraint | MotionConstraint
        if isinstance(neg_i, VertexConstraint):
            pos = VertexConstraint(i, neg_i.v, neg_i.t, positive=True)
            self._around(neg_i.v, neg_i.t, rsum, (neg_i.t, neg_i.t + 1), vertex, motion)
        else:
            u, v, t = neg_i.u, neg_i.v, neg_i.t
            pos = MotionConstraint(i, u, v, t, positive=True)
            self._around(v, t, rsum, (t + 1,), vertex, motion)
            self._around(u, t - 1, rsum, (t - 1,), vertex, motion)
            motion += self._at_step((u, v, rsum), self._moves_conflicting(u, v, rsum), t)
        # j's own part is always among them; listed explicitly so that j is sure to move
        if isinstance(neg_j, VertexConstraint):
            vertex.append((neg_j.v, neg_j.t))
        else:
            motion.append((neg_j.u, neg_j.v, neg_j.t))
        vs, ms = tuple(dict.fromkeys(vertex)), tuple(dict.fromkeys(motion))
        latest = max([x[-1] for x in vs] + [x[-1] for x in ms])
        return [((neg_i,), i), ((pos, ImpliedConstraints(j, vs, ms, latest)), j)]

    def _biclique(self, ca: list, cb: list, rsum: float, first: int = 1) -> tuple[list, list]:
        """All of ``ca`` and the members of ``cb`` that conflict with every one of them
        (moves; ``ca`` and ``cb`` each conflict with the other side's part of the conflict).
        ``ca`` is taken in blocks that double in size while ``cb`` shrinks, the members whose
        midpoints lie farthest from ``cb``'s centre first (they rule out the most)."""
        ua, va = np.array([m[0] for m in ca]), np.array([m[1] for m in ca])
        ub, vb = np.array([m[0] for m in cb]), np.array([m[1] for m in cb])
        mid_a = self.pos[ua] + self.pos[va]
        centre = (self.pos[ub] + self.pos[vb]).mean(axis=0)
        order = np.argsort(-((mid_a - centre) ** 2).sum(axis=1), kind="stable")
        ua, va = ua[order], va[order]
        k, size = 0, first
        while k < len(ca) and len(ub) > 1:
            a_u, a_v = ua[k : k + size, None], va[k : k + size, None]
            hit, _ = motion_conflicts(
                np,
                self.model,
                self.pos[a_u],
                self.pos[a_v],
                self.pos[ub][None],
                self.pos[vb][None],
                a_u,
                a_v,
                ub[None],
                vb[None],
                np.full((len(a_u), len(ub)), rsum),
            )
            alive = np.all(hit, axis=0)
            ub, vb = ub[alive], vb[alive]
            k, size = k + size, size * 2
        return list(ca), list(zip(ub.tolist(), vb.tolist()))

    def biclique_children(self, c: Conflict, dist_i, dist_j) -> list[tuple[tuple, int]]:
        """Two ``(constraints, replanned agent)`` pairs from a biclique of the conflict graph at
        the conflict's step: a set A of i's places (or moves) and a set B of j's such that every
        member of A conflicts with every member of B. No solution has i in A and j in B at that
        step, so "i avoids A" and "j avoids B" leave every solution in one child. Members are
        limited to what the agent can reach by then (``dist_i``, ``dist_j``: hop distances from
        its start): an unreachable one can never be taken, so it needs no conflict. A grows to
        everything of i's that conflicts with j's part of ``c``, then B to what conflicts with
        all of A (or the other way round, whichever excludes more pairs). A repeated conflict
        (``dist_i`` and ``dist_j`` depend only on the agents) shares its children."""
        key = (c.i, c.j, c.kind, c.from_i, c.to_i, c.from_j, c.to_j, c.t)
        return self._bicliques.get(key, lambda: self._biclique_split(c, dist_i, dist_j))

    def _biclique_split(self, c: Conflict, dist_i, dist_j) -> list[tuple[tuple, int]]:
        i, j = c.i, c.j
        rsum = float(self.radii[i] + self.radii[j])
        t = c.t
        if c.kind == "vertex":
            va = [w for w in self._vertices_near(c.to_j, rsum) if dist_i[w] <= t]
            vb = [w for w in self._vertices_near(c.to_i, rsum) if dist_j[w] <= t]
            d2 = ((self.pos[va][:, None] - self.pos[vb][None]) ** 2).sum(axis=-1)
            hit = d2 < (rsum + EPS) ** 2
            b1, a2 = np.all(hit, axis=0), np.all(hit, axis=1)
            if len(va) * int(b1.sum()) >= int(a2.sum()) * len(vb):
                vb = [x for x, k in zip(vb, b1) if k]
            else:
                va = [x for x, k in zip(va, a2) if k]
            ci = ImpliedConstraints(i, tuple((int(w), t) for w in va), (), t)
            cj = ImpliedConstraints(j, tuple((int(w), t) for w in vb), (), t)
        else:
            ca = [m for m in self._moves_conflicting(c.from_j, c.to_j, rsum) if dist_i[m[0]] <= t - 1]
            cb = [m for m in self._moves_conflicting(c.from_i, c.to_i, rsum) if dist_j[m[0]] <= t - 1]
            ma, mb = self._biclique(ca, cb, rsum)
            tb, ta = self._biclique(cb, ca, rsum)
            if len(ta) * len(tb) > len(ma) * len(mb):
                ma, mb = ta, tb
            ci = ImpliedConstraints(i, (), tuple((int(u), int(v), t) for u, v in ma), t)
            cj = ImpliedConstraints(j, (), tuple((int(u), int(v), t) for u, v in mb), t)
        return [((ci,), i), ((cj,), j)]

    def target_children(self, c: Conflict, arrive_i: int, arrive_j: int, goal_i, goal_j) -> list | None:
        """Target reasoning, when one agent (a) of ``c`` rests at its goal through the conflict:
        ``[("a arrives after t"), ("b avoids what conflicts with a at its goal, from t on")]``
        with t the time a is at its goal in the conflict (for a motion conflict, the step's start).
        Every solution lies in one child: either a arrives after t, or a is at its goal from t
        on, and then b's forbidden places conflict with it. None for other conflicts."""
        back = 1 if c.kind == "motion" else 0
        for a, b, arrive, goal in ((c.i, c.j, arrive_i, goal_i), (c.j, c.i, arrive_j, goal_j)):
            t = c.t - back
            if t < arrive:
                continue
            g = int(goal)
            rsum = float(self.radii[a] + self.radii[b])
            vs = list(self._vertices_near(g, rsum))
            ms = [m for m in self._moves_conflicting(g, g, rsum) if m[0] != m[1]]
            # b's own part of the conflict, listed so that b is sure to change
            if b == c.i:
                own_from, own_to = c.from_i, c.to_i
            else:
                own_from, own_to = c.from_j, c.to_j
            if c.kind == "vertex":
                vs.append(int(own_to))
            elif own_from != own_to:
                ms.append((int(own_from), int(own_to)))
            else:
                vs.append(int(own_to))  # a wait beside the goal: its vertex overlaps
            clear = ClearFrom(b, tuple(dict.fromkeys(vs)), tuple(dict.fromkeys(ms)), t, t + 1)
            return [((LengthConstraint(a, t),), a), ((clear,), b)]
        return None


__all__ = ["DisjointSplitter", "standard_constraints"]
