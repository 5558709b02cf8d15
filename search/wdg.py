"""The weighted dependency graph heuristic (WDG) for CBS's high level (Li, Felner, Boyarski, Ma,
Koenig, IJCAI 2019), in its CBSH2 form.

For a constraint-tree node, every pair of agents (i, j) whose current paths conflict gets the
weight

    delta_ij = (optimal cost of i and j alone, conflict-free, under the node's constraints on them)
               - (cost of i's path + cost of j's path),

found by a two-agent CBS (without this heuristic; node-limited: when it stops early, its proven
lower bound stands in for the optimum, so delta stays a lower bound). Every solution below the
node has each pair's cost at least its optimum, so sum_k x_k over any x >= 0 with
x_i + x_j >= delta_ij for every edge, minimised (an edge-weighted vertex cover), is an admissible
estimate of how much the node's cost must still rise. Weights are cached per pair and per the
two agents' constraint sets (identified by the deepest node that changed them), so a child
re-solves only the pairs of its replanned agent. Nor does it always re-solve those: constraints
only grow down the tree, so a pair's optimum under an ancestor's constraints is a lower bound on
it here, and when that optimal pair of paths still satisfies the node's constraints it is the
optimum here too (``reuse``; the weight is then exact without a search).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from search.conflicts import NO_CONFLICT
from search.constraints import ConstraintTable

EXACT_COVER_MAX = 10  # components up to this many agents get the exact cover; larger, a bound


def weighted_vertex_cover(weights: dict[tuple[int, int], float]) -> int:
    """Least sum_k x_k over integers x >= 0 with x_i + x_j >= w for every edge ((i, j), w): exact
    on each connected component of up to ``EXACT_COVER_MAX`` vertices, else a matching bound (a
    lower bound, so the heuristic stays admissible)."""
    adj: dict[int, dict[int, int]] = {}
    for (i, j), w in weights.items():
        if w > 0:
            adj.setdefault(i, {})[j] = int(w)
            adj.setdefault(j, {})[i] = int(w)
    total, seen = 0, set()
    for s in adj:
        if s in seen:
            continue
        comp, stack = [], [s]
        seen.add(s)
        while stack:
            v = stack.pop()
            comp.append(v)
            for u in adj[v]:
                if u not in seen:
                    seen.add(u)
                    stack.append(u)
        sub = {v: adj[v] for v in comp}
        total += _exact_cover(sub) if len(comp) <= EXACT_COVER_MAX else _matching_bound(sub, {})
    return total


def _matching_bound(adj: dict[int, dict[int, int]], forced: dict[int, int]) -> int:
    """sum of the residual weights max(0, w - forced_i - forced_j) over a greedy matching: the
    matched edges share no vertex, so each needs its own residual."""
    edges = sorted(
        ((w - forced.get(i, 0) - forced.get(j, 0), i, j) for i, nb in adj.items() for j, w in nb.items() if i < j),
        reverse=True,
    )
    used: set[int] = set()
    out = 0
    for r, i, j in edges:
        if r <= 0:
            break
        if i not in used and j not in used:
            used.update((i, j))
            out += r
    return out


def _exact_cover(adj: dict[int, dict[int, int]]) -> int:
    """Branch and bound over the vertices (most weight first); each vertex's value ranges from what
    its assigned neighbours force up to its heaviest edge."""
    order = sorted(adj, key=lambda v: -sum(adj[v].values()))
    best = [_greedy_cover(adj)]
    x: dict[int, int] = {}
    rest_set = [set(order[k + 1 :]) for k in range(len(order))]

    def visit(k: int, cost: int) -> None:
        if k == len(order):
            best[0] = min(best[0], cost)
            return
        v = order[k]
        lo = max([w - x[u] for u, w in adj[v].items() if u in x] + [0])
        hi = max(adj[v].values())
        rest = order[k + 1 :]
        inner = {u: {a: w for a, w in adj[u].items() if a in rest_set[k]} for u in rest}  # edges among the rest
        for val in range(lo, max(lo, hi) + 1):
            x[v] = val
            forced = {u: max([w - x[a] for a, w in adj[u].items() if a in x] + [0]) for u in rest}
            bound = cost + val + sum(forced.values()) + _matching_bound(inner, forced)
            if bound < best[0]:
                visit(k + 1, cost + val)
            del x[v]

    visit(0, 0)
    return best[0]


def _greedy_cover(adj: dict[int, dict[int, int]]) -> int:
    """A feasible cover (an upper bound for the branch and bound): raise the endpoint with more
    uncovered weight."""
    x = dict.fromkeys(adj, 0)
    for i in sorted(adj, key=lambda v: -sum(adj[v].values())):
        for j, w in adj[i].items():
            need = w - x[i] - x[j]
            if need > 0:
                x[i] += need
    return sum(x.values())


@dataclasses.dataclass
class WDGStats:
    evaluations: int = 0  # nodes whose h was computed
    pair_searches: int = 0  # two-agent CBS runs (cache misses)
    pair_nodes: int = 0  # their constraint-tree nodes expanded
    pair_cutoffs: int = 0  # of them, stopped by the node limit (lower bound used)
    pair_reuses: int = 0  # cache misses answered by an ancestor's optimal pair of paths


class WeightedDependencyGraph:
    """h(node) for one CBS search. ``pair_search(i, j, cons, paths, node_limit)`` runs the two-agent
    CBS and returns ``(solved, its optimum or a proven lower bound, nodes expanded, the optimal
    pair of paths or None)``; the search supplies it (it knows the instance, the time limit and
    its shared caches). ``reuse``: answer a pair from an ancestor's optimal pair of paths where
    they still satisfy the constraints (off only to measure what it saves)."""

    SOLUTIONS_KEPT = 8  # optimal pairs of paths kept per pair of agents (the newest)

    def __init__(self, pair_search: Callable[..., tuple], reuse: bool = True, pair_node_limit: int = 64):
        """``pair_node_limit``: a two-agent search stops after this many CT nodes (its bound
        then is a lower bound, and h stays admissible)."""
        self.pair_search = pair_search
        self.reuse = reuse
        self.pair_node_limit = pair_node_limit
        self.cache: dict[tuple[int, int, int, int], float] = {}
        # (i, j) -> [(owner id of i, owner id of j, optimum, path of i, path of j), ...]
        self.solutions: dict[tuple[int, int], list[tuple[int, int, float, list, list]]] = {}
        self.stats = WDGStats()

    def __call__(self, earliest: np.ndarray, paths, cons: dict, owners, ancestors=None, costs=None) -> float:
        """h for a node: its conflict table's ``earliest``, paths, per-agent constraints and
        per-agent constraint owners (``search.cbs.collect``); inf when some pair has no solution.
        ``ancestors``: the ids of the node and of every node above it (what ``reuse`` needs).
        ``costs``: each agent's own optimum under its constraints (default: its path's cost; a
        meta-agent's members differ), which the weights are measured from and h adds to."""
        self.stats.evaluations += 1
        iu, ju = np.nonzero(np.triu(earliest < NO_CONFLICT, 1))
        weights = {}
        tables: dict[int, ConstraintTable] = {}
        for i, j in zip(iu.tolist(), ju.tolist()):
            key = (i, j, owners[i].id, owners[j].id)
            d = self.cache.get(key)
            if d is None:
                value = self._reused(i, j, cons, ancestors, tables) if self.reuse and ancestors else None
                if value is None:
                    value = self._pair_optimum(i, j, paths, cons, key)
                else:
                    self.stats.pair_reuses += 1
                if costs is None:
                    base = (len(paths[i]) - 1) + (len(paths[j]) - 1)
                else:
                    base = int(costs[i]) + int(costs[j])
                d = math.inf if value == math.inf else max(0, math.floor(value + 1e-9) - base)
                self.cache[key] = d
            if d == math.inf:
                return math.inf
            if d > 0:
                weights[(i, j)] = d
        if not weights:
            return 0
        return weights[next(iter(weights))] if len(weights) == 1 else weighted_vertex_cover(weights)

    def _reused(self, i: int, j: int, cons: dict, ancestors, tables: dict) -> float | None:
        """The pair's optimum read off a solution found under an ancestor's constraints (a subset
        of the node's) whose paths satisfy the node's constraints on both agents; else None."""
        for oi, oj, value, pi, pj in reversed(self.solutions.get((i, j), ())):
            if oi not in ancestors or oj not in ancestors:
                continue
            for a, p in ((i, pi), (j, pj)):
                if a not in tables:
                    tables[a] = ConstraintTable(cons.get(a, ()), p[-1])
            if tables[i].admits(pi) and tables[j].admits(pj):
                return value
        return None

    def _pair_optimum(self, i: int, j: int, paths, cons: dict, key) -> float:
        """The two-agent search's optimum (or proven lower bound; inf: no solution); an optimal
        pair of paths is kept for ``_reused``."""
        self.stats.pair_searches += 1
        solved, value, nodes, pair_paths = self.pair_search(i, j, cons, paths, self.pair_node_limit)
        self.stats.pair_nodes += nodes
        self.stats.pair_cutoffs += not solved
        if solved and pair_paths is not None:
            kept = self.solutions.setdefault((i, j), [])
            kept.append((key[2], key[3], value, pair_paths[0], pair_paths[1]))
            del kept[: -self.SOLUTIONS_KEPT]
        return value


__all__ = ["WDGStats", "WeightedDependencyGraph", "weighted_vertex_cover"]
