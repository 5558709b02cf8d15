"""Which conflict a constraint-tree search splits on.

ICBS's rule by default: a cardinal conflict (splitting it raises the cost of both children),
then a semi-cardinal one, else the earliest; cardinality read off the agents' MDDs. With a
conflict ranker (``search.selection``: a learned linear ranker, or the oracle itself), the
conflict it scores highest. Labelling for a ranker's training (``ConflictLabels``) records,
at each split node, every conflict's features and the oracle's score of it: its children
built, and their increase of the cost or of the lower bound ``f``.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from search.conflicts import NO_CONFLICT, Conflict, ConflictTable
from search.constraints import ConstraintTable
from search.lru import LRU
from search.mdd import is_cardinal
from search.selection import OracleRanker, best, conflict_features, oracle_choice, oracle_key
from search.splitting import standard_constraints
from search.tree import CTNode, arrival


@dataclasses.dataclass
class ConflictLabels:
    """What a labelling search collects, for its first ``limit`` split nodes with two or more
    conflicts: per node its id, depth, cost, ``f`` and `[K, F]` conflict features, and the
    oracle's `[K, 2]` scores (``oracle``: ``"cost"`` or ``"f"``, WDG's lower bound)."""

    limit: int
    oracle: str = "cost"
    records: list = dataclasses.field(default_factory=list)

    @property
    def open(self) -> bool:
        return len(self.records) < self.limit


class ConflictChoice:
    """The conflict choice of ``search`` (a ``search.cbs.ConflictBasedSearch``: its options,
    MDDs, children and WDG's h), with ``ranker`` (None: ICBS's rule) and ``labels``."""

    def __init__(self, search, ranker=None, labels: ConflictLabels | None = None, mdd_cache: int = 4096):
        self.search = search
        self.ranker = ranker
        self.labels = labels
        self._phantom = -1  # ids of the children the "f" oracle builds to score, never committed
        self._mdds: LRU = LRU(mdd_cache)  # (owner node id, agent) -> MDD
        # by content, as SIPP's answers are (shared with WDG's two-agent searches)
        self.by_content: LRU | None = LRU(mdd_cache) if search.options.sipp_cache else None

    def mdd(self, agent, owner, cons, paths):
        """The agent's MDD (``singletons``) at its path's cost: by its constraints' owner node,
        then by content."""
        s = self.search
        start, goal, cost = int(s.instance.starts[agent]), int(s.instance.goals[agent]), arrival(paths[agent])

        def build():
            table = ConstraintTable(cons.get(agent, []), goal)

            def levels():
                return s.kernels.mdd(start, goal, table, cost)

            if self.by_content is None:
                return levels()
            return self.by_content.get((start, goal, table.content(), cost), levels)

        return self._mdds.get((owner.id, agent), build)

    def choose(self, node: CTNode, table: ConflictTable, paths, cons, owners, lbs=None) -> tuple[Conflict, int]:
        """The conflict to split on and how many of its two agents it is cardinal for (ICBS:
        cardinal, then semi-cardinal, then the earliest; ties by time, then pair; with a ranker,
        the conflict it scores highest)."""
        if not self.search.options.prioritize or node.num_conflicts <= 1:
            return node.conflict, -1
        if self.ranker is not None or (self.labels is not None and self.labels.open):
            return self._ranked(node, table, paths, cons, owners, lbs)
        chosen, chosen_rank = node.conflict, -1
        for c in self.time_ordered(table, paths):
            rank = self.cardinality(c, cons, paths, owners)[0]
            if rank > chosen_rank:
                chosen, chosen_rank = c, rank
                if rank == 2:
                    break
        return chosen, chosen_rank

    def time_ordered(self, table: ConflictTable, paths):
        """The node's conflicts, one per conflicting pair, by time, then pair."""
        e = table.earliest
        iu, ju = np.nonzero(np.triu(e < NO_CONFLICT, 1))
        for k in np.lexsort((ju, iu, e[iu, ju])).tolist():
            i, j = int(iu[k]), int(ju[k])
            yield self.search.detector._conflict(paths, i, j, int(e[i, j]), bool(table.endpoint[i, j]))

    def cardinality(self, c: Conflict, cons, paths, owners) -> tuple[int, tuple]:
        """How many of the conflict's two agents it is cardinal for, and their MDD singletons."""
        rank, singles = 0, []
        for con in standard_constraints(c):
            levels = self.mdd(con.agent, owners[con.agent], cons, paths)
            singles.append(levels)
            rank += bool(levels) and is_cardinal(levels, con)
        return rank, tuple(singles)

    def features(self, node: CTNode, table: ConflictTable, paths, cons, owners):
        """The node's conflicts in time order, how many agents each is cardinal for, and their
        `[K, len(search.selection.FEATURES)]` features."""
        conflicts, ranks, singles = [], [], []
        for c in self.time_ordered(table, paths):
            rank, single = self.cardinality(c, cons, paths, owners)
            conflicts.append(c)
            ranks.append(rank)
            singles.append(single)
        pair_splits: dict[tuple[int, int], int] = {}
        agent_splits: dict[int, int] = {}
        n = node
        while n.parent is not None:
            if n.pair is not None:
                pair_splits[n.pair] = pair_splits.get(n.pair, 0) + 1
            agent_splits[n.agent] = agent_splits.get(n.agent, 0) + 1
            n = n.parent
        x = conflict_features(
            conflicts,
            ranks,
            singles,
            table.earliest,
            [arrival(p) for p in paths],
            [int(g) for g in self.search.instance.goals],
            self.search._hard,
            pair_splits,
            agent_splits,
            node.depth,
            paths,
        )
        return conflicts, ranks, x

    def oracle_keys(self, node: CTNode, conflicts, paths, cons, lbs, table: ConflictTable, mode: str = "cost"):
        """`[K, 2]` the oracle's score of each conflict (``search.selection.oracle_key``): its
        children built, and their increases over ``node`` of the cost (``mode="cost"``) or, with
        WDG, of the lower bound best-first search orders them by (``"f"``: each child's WDG h is
        computed; its time and pair searches are not counted in the search's own stats)."""
        s = self.search
        f_mode = mode == "f" and s._wdg is not None and node.h is not None
        if f_mode:
            base = max(node.cost, node.lb + node.h)
            saved = (s.stats.time_heuristic_s, s.stats.pair_searches)
        keys = []
        for c in conflicts:
            kids, _, _, tried = s._children(node, c, paths, cons, lbs, table)
            if not f_mode:
                keys.append(oracle_key([k.cost - node.cost for k in kids], tried))
                continue
            inc = []
            for k in kids:
                self._phantom -= 1  # an id no tree node has: WDG's cache is keyed by node ids
                k.id = self._phantom
                h = s.subs.node_h(k)[0]
                if h != math.inf:
                    inc.append(max(base, k.cost, k.lb + h) - base)
            keys.append(oracle_key(inc, tried))
        if f_mode:
            s.stats.time_heuristic_s, s.stats.pair_searches = saved
        return np.array(keys, dtype=np.float64)

    def _ranked(self, node, table, paths, cons, owners, lbs):
        """The ranker's choice (its time: the features, every conflict's MDDs included, and the
        scores); when labelling, each conflict's oracle score is recorded too (timed apart)."""
        s = self.search
        t = time.perf_counter()
        conflicts, ranks, x = self.features(node, table, paths, cons, owners)
        if self.ranker is None:  # labelling under ICBS's rule: its choice
            k = next((n for n, r in enumerate(ranks) if r == max(ranks)), 0)
        elif isinstance(self.ranker, OracleRanker):  # the oracle itself: the children's increases
            keys = self.oracle_keys(node, conflicts, paths, cons, lbs, table, self.ranker.mode).tolist()
            k = oracle_choice(keys, ranks)
            s.stats.time_ranker_s += time.perf_counter() - t
        else:
            k = best(self.ranker.score(x))
            s.stats.time_ranker_s += time.perf_counter() - t
        if self.labels is not None and self.labels.open:
            t = time.perf_counter()
            keys = self.oracle_keys(node, conflicts, paths, cons, lbs, table, self.labels.oracle)
            f = node.cost if node.h is None or s._wdg is None else max(node.cost, node.lb + node.h)
            record = {"node": node.id, "depth": node.depth, "cost": node.cost, "f": f, "features": x}
            self.labels.records.append({**record, "oracle": keys})
            s.stats.time_oracle_s += time.perf_counter() - t
        return conflicts[k], ranks[k]


__all__ = ["ConflictChoice", "ConflictLabels"]
