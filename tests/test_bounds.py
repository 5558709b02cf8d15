"""Bounded suboptimality tested where the bound binds.

Each instance here was chosen because the bounded planner run without its bound (focal CBS at
w = inf, ECBS and EECBS at w = 1000) returns a solution costlier than w x optimum for some w
tested: a search that ignored ``cost <= w * LB`` would break the bound on it. The optimum comes
from the joint-state oracle on the tiny instances and from the strongest optimal CBS (a proven
optimum: it finished) on the Maze and Box ones. Every conflict model is represented; each test
also checks that the instances still bind (so a changed generator cannot quietly make the test
vacuous).
"""

from __future__ import annotations

import collections
import functools
import math

import pytest
from oracle import optimal_flowtime
from test_planners import tiny_instance

from search.cbs import cbs
from search.heuristics import ConflictCount, DepthConflicts
from search.instance import random_instance
from search.planners import plan
from search.validate import validate

W = (1.02, 1.05, 1.1, 1.2)
UNBOUNDED = {"focal": math.inf, "ecbs": 1000.0, "eecbs": 1000.0}
LIMITS = dict(time_limit=600, node_limit=20000)  # node limits, never the clock, end a run

# (environment, agents, seed, roadmap vertices, conflict model); "tiny" seeds tests' tiny_instance
CASES = [
    ("tiny", 3, 5013, 9, "swept"),
    ("tiny", 3, 5021, 9, "swept"),
    ("tiny", 3, 5038, 9, "swept"),
    ("tiny", 3, 5039, 7, "swept"),
    ("tiny", 3, 5021, 9, "kinematic"),
    ("tiny", 3, 5006, 9, "kinematic"),
    ("tiny", 3, 5001, 7, "kinematic"),
    ("maze", 12, 0, 1000, "swept"),
    ("maze", 6, 7, 1000, "swept"),
    ("maze", 4, 5, 200, "swept"),
    ("maze", 8, 2, 1000, "kinematic"),
    ("maze", 6, 7, 200, "kinematic"),
    ("maze", 12, 7, 1000, "graph"),
    ("maze", 6, 3, 200, "graph"),
    ("box", 4, 7, 300, "swept"),
    ("box", 3, 5, 300, "swept"),
    ("box", 4, 6, 300, "kinematic"),
    ("box", 3, 6, 1000, "kinematic"),
    ("box", 4, 1, 300, "graph"),
]


@functools.cache
def case(env, m, seed, n, model):
    """The instance and its proven optimum."""
    if env == "tiny":
        inst = tiny_instance(seed, m, n=n, model=model)
        return inst, optimal_flowtime(inst)
    inst = random_instance(env, m, seed, num_vertices=n, conflict_model=model)
    ref = cbs(inst, **LIMITS)
    assert ref.status == "solved", (env, m, seed, n, model)
    return inst, ref.flowtime


def check_bound(planner, psis):
    """Runs ``planner`` with each psi at every w on every case; returns the (case, w) pairs
    where the unbounded run breaks w x optimum, by conflict model."""
    binding: collections.Counter = collections.Counter()
    for spec in CASES:
        inst, opt = case(*spec)
        for psi in psis:
            # (unbounded, ECBS and EECBS dive with a depth-first psi: their own order decides)
            loose = plan(inst, planner, w=UNBOUNDED[planner], heuristic=psi if planner == "focal" else None, **LIMITS)
            assert loose.status == "solved", (spec, planner)
            for w in W:
                r = plan(inst, planner, w=w, heuristic=psi, **LIMITS)
                assert r.status == "solved", (spec, planner, w)
                assert validate(inst, r.paths).ok, (spec, planner, w)
                assert r.lower_bound <= opt <= r.flowtime <= w * opt + 1e-9, (spec, planner, w, r.flowtime, opt)
                binding[inst.conflict_model] += loose.flowtime > w * opt
    return binding


@pytest.mark.parametrize("planner", ["focal", "ecbs", "eecbs"])
def test_the_bound_holds_where_it_binds(planner):
    psis = (None, ConflictCount()) if planner == "focal" else (None, DepthConflicts())
    binding = check_bound(planner, psis)
    # the cases bind for this planner under every conflict model (ECBS and EECBS bind more often)
    assert set(binding) == {"swept", "kinematic", "graph"} and min(binding.values()) >= 1, binding
    assert sum(binding.values()) >= 20, binding


def test_the_cases_are_not_solved_optimally_by_chance():
    """Unbounded, each planner is worse than the optimum on several cases (a sanity check that the
    instances are hard enough for the bound to matter)."""
    worse = collections.Counter()
    for spec in CASES:
        inst, opt = case(*spec)
        for planner in UNBOUNDED:
            worse[planner] += plan(inst, planner, w=UNBOUNDED[planner], **LIMITS).flowtime > opt
    assert min(worse.values()) >= 6, worse
