"""LaCAM*'s search over configurations, the Python reference.

A high-level node is a configuration ``C`` (one vertex per agent) with the set ``F`` of agents
that have *finished*: they rest at their goals from here on and pay nothing more. A step costs
the agents not finished (``M - |F|``), so the cost of a path of nodes is an upper bound on the
flowtime of its configurations, and equal to it when every agent finishes at its last arrival;
the least cost over all paths is the optimal flowtime (the joint-state oracle's formulation).
``h`` is the sum of the unfinished agents' distances to go.

Each node keeps a low-level search over constraints, breadth first: a constraint node fixes the
next vertex of the first ``k`` agents in the node's priority order (and, at a goal, whether the
agent finishes there). Taking the node from OPEN (a stack: depth first) pops one constraint node,
adds its children (the next agent's every move) and asks the configuration generator (PIBT,
``search.lacam.pibt``) for a successor that obeys it. So every successor of every node is
eventually generated whatever PIBT does: the search is complete, and it reports the instance
unsolvable when OPEN empties without a goal.

LaCAM* (anytime): the search goes on after the first goal. Every generated edge is kept; when a
known node is generated again it is put back on top of OPEN, and if the new edge is cheaper, the
lower cost is pushed through the known edges (Dijkstra), reopening nodes that can still lead
somewhere cheaper. A node whose ``g + h`` is not below the incumbent's flowtime is dropped from
OPEN. When OPEN empties, the incumbent is optimal: that is the proof ``Search.proven`` reports.

``search.lacam.planner`` drives it in slices (``run(max_iterations, deadline)``), interleaved
with large-neighbourhood refinement (``search.lacam.refine``), which may lower the incumbent's
cost from outside (``offer``). The compiled kernel (``search._lacam.Search``) follows the same
algorithm step for step (``tests/test_lacam.py``).
"""

from __future__ import annotations

import heapq
import math
import time
from collections import deque

import numpy as np

from search.lacam.pibt import Generator
from search.lacam.tables import NOISE_SIZE, Tables
from search.validate import arrival_time

SOLVED, EXHAUSTED, PAUSED, TIMEOUT = "solved", "exhausted", "paused", "timeout"
# Under the graph model, when a known configuration is generated again, one time in ten the
# root goes back on top of OPEN instead of the known node (as lacam3 does): on the 32 x 32
# random grids it turns most 400-agent failures into solutions; under the disk models it only
# loses the progress made, so they keep the known node.
RESTART_PER_MILLE = 100
# What the search holds, in 4-byte words (``counters()["held"]``, the planner's memory cap): per
# node its configuration, priorities, two agent orders and its key (``NODE_WORDS_PER_AGENT``
# words an agent) plus ``NODE_WORDS``; per constraint node three words a constraint plus
# ``ENTRY_WORDS``; two per successor edge and per OPEN entry. The compiled kernel's layout; the
# Python reference holds the same structures in Python objects, several times larger.
NODE_WORDS_PER_AGENT, NODE_WORDS, ENTRY_WORDS = 6, 32, 8


def held_words(m: int, nodes: int, edges: int, open_len: int, tree_words: int) -> int:
    return nodes * (NODE_WORDS_PER_AGENT * m + NODE_WORDS) + 2 * edges + 2 * open_len + tree_words


class Node:
    __slots__ = ("config", "finished", "parent", "g", "h", "id", "order", "corder", "priorities", "tree", "succ")

    def __init__(self, config, finished, parent, g, h, nid, priorities):
        self.config = config
        self.finished = finished  # sorted tuple of agents
        self.parent = parent
        self.g = g
        self.h = h
        self.id = nid
        self.priorities = priorities
        self.order = sorted(range(len(config)), key=lambda a: (-priorities[a], a))
        self.corder: list[int] = []  # set by the search: the constraint tree's agent order
        self.tree = deque([()])  # constraint nodes: tuples of (agent, vertex, finishes)
        self.succ: list[Node] = []

    @property
    def f(self) -> int:
        return self.g + self.h

    @property
    def cost(self) -> int:  # of a step from here
        return len(self.config) - len(self.finished)


def flowtime_of(configs, goals) -> int:
    """The flowtime of a solution's configurations (the last one is ``goals``): each agent's
    last arrival at its goal (``search.validate.arrival_time``)."""
    return sum(arrival_time([c[a] for c in configs]) for a in range(len(goals)))


def make_search(core: str, tables, priorities, anytime: bool, prefer=None):
    """The high-level search on ``core`` (``compiled`` or ``python``, as ``resolve_core`` gives it):
    the compiled kernel or the Python reference; ``prefer``: a move preference or None."""
    if core == "python":
        return Search(tables, priorities, anytime, prefer)
    from search._lacam import Search as Compiled

    return Compiled(tables, priorities, anytime, prefer)


class Search:
    """LaCAM (``anytime=False``: stop at the first goal) or LaCAM* over ``tables``."""

    def __init__(self, tables: Tables, priorities: list[float], anytime: bool = True, prefer=None):
        """``prefer``: a ``search.lacam.guide.MovePreference`` asked once per node in a row for
        the order of the moves (None: the tables' guide)."""
        self.t = tables
        self.gen = Generator(tables)
        self.prefer = prefer
        self.scored: tuple[int, object] = (-1, None)  # (node id, its scores)
        self.preference_calls = 0
        self.anytime = anytime
        self.goals = list(tables.goals)
        self.explored: dict = {}
        self.nodes = 0
        self.iterations = 0  # constraint nodes taken
        self.generated = 0  # configurations the generator returned
        self.rewires = 0
        self.edges = 0  # successor edges kept
        self.tree_words = 0  # the constraint trees' size (``held``)
        self.best_cost = math.inf  # the incumbent's flowtime (a goal's, or offered)
        self.best_configs: list | None = None
        self.exhausted = False
        self.root = self._node(list(tables.starts), (), None, 0, list(priorities))
        self.open = [self.root]

    # ---- nodes --------------------------------------------------------------------------
    def _h(self, config, finished) -> int:
        d = self.t.dist
        done = set(finished)
        return sum(d[a][v] for a, v in enumerate(config) if a not in done)

    def _node(self, config, finished, parent, g, priorities) -> Node:
        n = Node(config, finished, parent, g, self._h(config, finished), self.nodes, priorities)
        xs, ys = self.t.xs, self.t.ys
        top = config[n.order[0]]
        rank = {a: k for k, a in enumerate(n.order)}

        def near(b):  # the compiled kernel's arithmetic: dx * dx + dy * dy
            dx, dy = xs[config[b]] - xs[top], ys[config[b]] - ys[top]
            return (dx * dx + dy * dy, rank[b])

        n.corder = sorted(n.order, key=near)
        self.nodes += 1
        self.tree_words += ENTRY_WORDS  # its tree's root, the empty constraint
        self.explored[(tuple(config), finished)] = n
        if config == self.goals:
            self._found(n)
        return n

    def _next_priorities(self, node: Node, config) -> list[float]:
        """PIBT's update: one more step late, or back to the tie-break at the goal."""
        out = []
        for a, p in enumerate(node.priorities):
            out.append(p + 1.0 if config[a] != self.goals[a] else p - math.floor(p))
        return out

    def _found(self, node: Node) -> None:
        configs = self.configs_to(node)
        cost = flowtime_of(configs, self.goals)
        if cost < self.best_cost:
            self.best_cost = cost
            self.best_configs = configs

    @staticmethod
    def configs_to(node: Node) -> list:
        out = []
        while node is not None:
            out.append(node.config)
            node = node.parent
        return out[::-1]

    def offer(self, cost: int) -> None:
        """An incumbent found elsewhere (refinement): prune against its flowtime too."""
        if cost < self.best_cost:
            self.best_cost = cost
            self.best_configs = None

    # ---- LaCAM* -------------------------------------------------------------------------
    def _children(self, node: Node, cons: tuple) -> None:
        a = node.corder[len(cons)]
        u = node.config[a]
        words = 3 * (len(cons) + 1) + ENTRY_WORDS
        if a in node.finished:
            node.tree.append(cons + ((a, u, 1),))
            self.tree_words += words
            return
        noise, salt = self.t.noise, node.id
        moves = sorted(self.t.adj[u] + [u], key=lambda v: (noise[(v + 7 * a + 13 * salt) % NOISE_SIZE], v))
        goal = self.goals[a]
        for v in moves:
            node.tree.append(cons + ((a, v, 0),))
            self.tree_words += words
            if v == goal:
                node.tree.append(cons + ((a, v, 1),))
                self.tree_words += words

    def _rewire(self, node: Node, known: Node) -> None:
        node.succ.append(known)
        self.edges += 1
        if node.g + node.cost >= known.g:
            return
        self.rewires += 1
        heap = [(node.g, node.id, node)]
        while heap:
            g, _, x = heapq.heappop(heap)
            if g != x.g:
                continue
            for y in x.succ:
                ng = x.g + x.cost
                if ng < y.g:
                    y.g, y.parent = ng, x
                    heapq.heappush(heap, (ng, y.id, y))
                    if y.config == self.goals:
                        self._found(y)
                    if self.anytime and y.tree and y.f < self.best_cost:
                        self.open.append(y)

    def run(self, max_iterations: int, deadline: float = math.inf) -> str:
        """Search until a goal (without ``anytime``), OPEN empties (EXHAUSTED), ``max_iterations``
        constraint nodes more (PAUSED) or the deadline (TIMEOUT)."""
        open_, m = self.open, self.t.num_agents
        for _ in range(max_iterations):
            if not open_:
                self.exhausted = True
                return EXHAUSTED
            if not self.anytime and self.best_cost < math.inf:
                return SOLVED
            if self.iterations % 64 == 0 and time.perf_counter() > deadline:
                return TIMEOUT
            node = open_[-1]
            if not node.tree or (self.anytime and node.f >= self.best_cost):
                open_.pop()
                continue
            self.iterations += 1
            cons = node.tree.popleft()
            self.tree_words -= 3 * len(cons) + ENTRY_WORDS
            if len(cons) < m:
                self._children(node, cons)
            fixed = [(a, node.config[a]) for a in node.finished]
            fixed.extend((a, v) for a, v, _ in cons)
            nxt = self.gen.generate(node.config, node.order, fixed, node.id, self._scores(node))
            if nxt is None:
                continue
            self.generated += 1
            finished = node.finished
            if any(f for _, _, f in cons):
                finished = tuple(sorted(set(finished) | {a for a, _, f in cons if f}))
            known = self.explored.get((tuple(nxt), finished))
            if known is not None:
                self._rewire(node, known)
                root = self.root
                restart = (
                    self.t.code == 2 and self.t.noise[(self.iterations * 31) % NOISE_SIZE] % 1000 < RESTART_PER_MILLE
                )
                if restart and root.tree:
                    open_.append(root)
                elif known.tree:
                    open_.append(known)
                continue
            child = self._node(nxt, finished, node, node.g + node.cost, self._next_priorities(node, nxt))
            node.succ.append(child)
            self.edges += 1
            open_.append(child)
        if not open_:
            self.exhausted = True
            return EXHAUSTED
        if not self.anytime and self.best_cost < math.inf:
            return SOLVED
        return PAUSED

    def _scores(self, node: Node):
        if self.prefer is None:
            return None
        if self.scored[0] != node.id:
            previous = node.parent.config if node.parent is not None else node.config
            got = np.asarray(self.prefer.scores(list(node.config), list(previous)), dtype=np.float64)
            self.preference_calls += 1
            if got.ndim != 2 or got.shape[0] != len(node.config):
                raise ValueError(f"a move preference returned shape {got.shape}, not ({len(node.config)}, candidates)")
            self.scored = (node.id, got.tolist())
        return self.scored[1]

    def counters(self) -> dict:
        return {
            "nodes": self.nodes,
            "iterations": self.iterations,
            "generated": self.generated,
            "rewires": self.rewires,
            "pibt_calls": self.gen.calls,
            "checks": self.gen.checks,
            "preference_calls": self.preference_calls,
            "held": held_words(self.t.num_agents, self.nodes, self.edges, len(self.open), self.tree_words),
        }
