"""Independent optimal oracle for tiny instances: Dijkstra over joint configurations.

State: every agent's vertex plus which agents have *finished* (committed to rest at their goal
for ever). Each step, every unfinished agent moves along an edge or waits and pays 1; an
unfinished agent at its goal may finish at no cost. The minimum total cost is the optimal
flowtime. Pairwise move conflicts come from this file's own motion geometry (``moves_conflict``),
which shares no code with the planners, the detector or the validator: the validator is tested
against hand-made cases (``tests/test_validate.py``), the oracle against the planners.
"""

from __future__ import annotations

import heapq
import itertools
import math


def _point_segment(p, a, b) -> float:
    """Distance from point p to the closed segment a-b (a point when a == b)."""
    ab = (b[0] - a[0], b[1] - a[1])
    ap = (p[0] - a[0], p[1] - a[1])
    den = ab[0] ** 2 + ab[1] ** 2
    if den == 0.0:
        return math.hypot(*ap)
    s = (ap[0] * ab[0] + ap[1] * ab[1]) / den
    s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
    return math.hypot(ap[0] - s * ab[0], ap[1] - s * ab[1])


def segment_distance(a0, a1, b0, b1) -> float:
    """Smallest distance between the closed segments a0-a1 and b0-b1: the lines' closest pair
    when it lies inside both segments, else the best of the four endpoint-to-segment distances."""
    best = min(
        _point_segment(a0, b0, b1),
        _point_segment(a1, b0, b1),
        _point_segment(b0, a0, a1),
        _point_segment(b1, a0, a1),
    )
    da = (a1[0] - a0[0], a1[1] - a0[1])
    db = (b1[0] - b0[0], b1[1] - b0[1])
    cross = da[0] * db[1] - da[1] * db[0]
    if cross != 0.0:  # not parallel: the lines meet at one point
        w = (b0[0] - a0[0], b0[1] - a0[1])
        s = (w[0] * db[1] - w[1] * db[0]) / cross
        u = (w[0] * da[1] - w[1] * da[0]) / cross
        if 0.0 <= s <= 1.0 and 0.0 <= u <= 1.0:
            return 0.0
    return best


def moving_disks_meet(a0, a1, b0, b1, rsum) -> bool:
    """Constant speed along both segments over one step: does |a(s) - b(s)| < rsum for some s
    in [0, 1]? The squared gap is a quadratic A s^2 + B s + C - rsum^2, negative somewhere in
    [0, 1] iff at an end or at a real minimum inside with a positive discriminant."""
    px, py = b0[0] - a0[0], b0[1] - a0[1]
    qx, qy = (b1[0] - b0[0]) - (a1[0] - a0[0]), (b1[1] - b0[1]) - (a1[1] - a0[1])
    A, B, C = qx * qx + qy * qy, 2.0 * (px * qx + py * qy), px * px + py * py - rsum * rsum
    if C < 0.0 or A + B + C < 0.0:
        return True
    return A > 0.0 and 0.0 < -B / (2.0 * A) < 1.0 and B * B - 4.0 * A * C > 0.0


def moves_conflict(model, pos, a, b, rsum) -> bool:
    """Whether move a = (u, v) of one agent and move b of another, in the same step, conflict
    (a wait is (v, v)); for the disk models this includes the disks at the step's end."""
    if model == "graph":
        return a[1] == b[1] or (a[0] == b[1] and b[0] == a[1] and a[0] != a[1])
    a0, a1, b0, b1 = (tuple(map(float, pos[x])) for x in (a[0], a[1], b[0], b[1]))
    if model == "swept":
        return segment_distance(a0, a1, b0, b1) < rsum
    return moving_disks_meet(a0, a1, b0, b1, rsum)


class PairMoveTable(dict):
    """{((u_i, v_i), (u_j, v_j)): conflict} for the moves (edges and waits) of agents i, j,
    each entry computed by ``moves_conflict`` when first asked for."""

    def __init__(self, instance, i, j):
        super().__init__()
        self.model, self.pos = instance.conflict_model, instance.roadmap.positions
        self.rsum = float(instance.radii[i] + instance.radii[j])

    def __missing__(self, key):
        bad = moves_conflict(self.model, self.pos, key[0], key[1], self.rsum)
        self[key] = bad
        return bad


def pair_move_table(instance, i, j):
    """Every entry of ``PairMoveTable`` (all moves of agents i, j against each other)."""
    n = instance.roadmap.num_vertices
    moves = [(u, u) for u in range(n)] + [tuple(e) for e in instance.roadmap.edges.tolist()]
    table = PairMoveTable(instance, i, j)
    return {(a, b): table[(a, b)] for a in moves for b in moves}


def optimal_flowtime(instance, max_states: int = 2_000_000) -> int | None:
    m = instance.num_agents
    adj = instance.roadmap.adjacency
    goals = [int(g) for g in instance.goals]
    tables = {(i, j): PairMoveTable(instance, i, j) for i in range(m) for j in range(i + 1, m)}
    start = (tuple(int(s) for s in instance.starts), (False,) * m)
    dist = {start: 0}
    heap = [(0, start)]
    while heap:
        d, (cfg, done) = heapq.heappop(heap)
        if dist.get((cfg, done), None) != d:
            continue
        if all(done):
            return d
        # finishing is free: agents at their goal may commit
        can_finish = [k for k in range(m) if not done[k] and cfg[k] == goals[k]]
        for r in range(len(can_finish) + 1):
            for fin in itertools.combinations(can_finish, r):
                nd = tuple(done[k] or k in fin for k in range(m))
                if fin:
                    if dist.get((cfg, nd), 1 << 60) > d:
                        dist[(cfg, nd)] = d
                        heapq.heappush(heap, (d, (cfg, nd)))
                    continue
                choices = [[cfg[k]] if done[k] else adj[cfg[k]] + [cfg[k]] for k in range(m)]
                cost = d + sum(1 for k in range(m) if not done[k])
                for nxt in itertools.product(*choices):
                    if any(
                        tables[(i, j)][((cfg[i], nxt[i]), (cfg[j], nxt[j]))] for i in range(m) for j in range(i + 1, m)
                    ):
                        continue
                    key = (tuple(nxt), done)
                    if dist.get(key, 1 << 60) > cost:
                        dist[key] = cost
                        heapq.heappush(heap, (cost, key))
                        if len(dist) > max_states:
                            raise RuntimeError("oracle state space too large")
    return None
