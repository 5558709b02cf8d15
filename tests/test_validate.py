"""The validator rejects each kind of bad solution and recomputes flowtime and makespan."""

import dataclasses

import numpy as np
import pytest
import shapely
from helpers import line_instance

from search.validate import arrival_time, validate
from search.workspace import Obstacle, Workspace


def inst4():
    # 0 - 1 - 2 - 3 on the x axis, radius 0.1
    return line_instance([0.0, 1.0, 2.0, 3.0], [0, 3], [2, 1], radius=0.1)


def test_valid_solution_flowtime_and_makespan():
    inst = line_instance(
        [0.0, 1.0, 2.0, 3.0, [1.0, 1.0]], [0, 3], [2, 1], radius=0.1, edges=[(0, 1), (1, 2), (2, 3), (1, 4)]
    )
    # agent 1 steps aside into vertex 4 while agent 0 passes, then comes back down
    paths = [[0, 0, 1, 2, 2], [3, 2, 1, 4, 1]]
    rep = validate(inst, paths)
    assert not rep.ok  # agent 1 at 1 at time 2 meets agent 0 arriving at 1 at time 2
    # leaving 1 for 4 while agent 0 enters 1 from 0: the swept segments touch at vertex 1
    assert validate(inst, [[0, 0, 0, 1, 2], [3, 2, 1, 4, 4, 1]]).inter_agent == [(3, 0, 1)]
    paths = [[0, 0, 0, 0, 1, 2], [3, 2, 1, 4, 4, 4, 1]]
    rep = validate(inst, paths)
    assert rep.ok, rep.errors
    assert (rep.flowtime, rep.makespan) == (5 + 6, 6)
    assert arrival_time([5, 5, 6, 6, 6]) == 2 and arrival_time([7]) == 0


def test_rejects_each_kind_of_bad_solution():
    inst = inst4()
    assert "not at its start" in " ".join(validate(inst, [[1, 2], [3, 2, 1]]).errors)
    assert "not at its goal" in " ".join(validate(inst, [[0, 1], [3, 2, 1]]).errors)
    assert "not an edge" in " ".join(validate(inst, [[0, 2], [3, 2, 1]]).errors)
    assert "out of range" in " ".join(validate(inst, [[0, 9, 2], [3, 2, 1]]).errors)
    assert "expected 2 paths" in " ".join(validate(inst, [[0, 1, 2]]).errors)
    # head-on swap on edge 1-2 at step 2 (disks at the vertices never overlap)
    rep = validate(inst, [[0, 1, 2], [3, 2, 1]])
    assert not rep.ok and rep.inter_agent == [(2, 0, 1)]
    # same vertex at the same time
    inst_b = line_instance([0.0, 1.0, 2.0], [0, 2], [1, 0], radius=0.1)
    rep = validate(inst_b, [[0, 1, 1], [2, 1, 0]])
    assert (1, 0, 1) in rep.inter_agent
    # graph model: a swap and a vertex meeting
    g = inst.with_conflict_model("graph")
    assert validate(g, [[0, 1, 2], [3, 2, 1]]).inter_agent == [(2, 0, 1)]


def test_rejects_obstacle_hits():
    from search.instance import random_instance

    inst = random_instance("maze", 1, 0, num_vertices=300)
    rm = inst.roadmap
    ws = inst.workspace
    pos = rm.positions
    # a fake edge through a wall: two free vertices whose segment is blocked
    blocked = None
    for u in range(0, 300, 7):
        for v in range(1, 300, 11):
            if u != v and not ws.segments_free(pos[[u]], pos[[v]], inst.radius)[0]:
                blocked = (u, v)
                break
        if blocked:
            break
    import dataclasses

    from search.roadmap import Roadmap

    u, v = blocked
    rm2 = Roadmap.from_edges(pos, np.concatenate([rm.edges, [[u, v]]]))
    bad = dataclasses.replace(inst, roadmap=rm2, starts=np.array([u]), goals=np.array([v]))
    rep = validate(bad, [[u, v]])
    assert not rep.ok and "hits an obstacle" in rep.errors[0]


# Hand-made cases, each with what every conflict model must report: (name, vertex positions,
# edges, paths, {model: inter_agent}), radius 0.1 (the two disks together 0.2). Worked out by
# hand from the geometry, not by running the validator.
CASES = [
    # agent 0 rests at its goal 1 from time 0; agent 1 passes through 1 at time 2: a conflict long
    # after agent 0's path has ended (at 1 at time 2; swept and kinematic also when it leaves)
    (
        "through a resting agent's goal",
        [0.0, 1.0, 2.0],
        [(0, 1), (1, 2)],
        [[1], [0, 0, 1, 2]],
        {"graph": [(2, 0, 1)], "swept": [(2, 0, 1), (3, 0, 1)], "kinematic": [(2, 0, 1), (3, 0, 1)]},
    ),
    # the same, with the resting agent listed second and arriving at time 1
    (
        "after the other agent arrived",
        [0.0, 1.0, 2.0, 3.0],
        [(0, 1), (1, 2), (2, 3)],
        [[0, 0, 0, 1, 2, 3], [2, 1]],
        {"graph": [(3, 0, 1)], "swept": [(3, 0, 1), (4, 0, 1)], "kinematic": [(3, 0, 1), (4, 0, 1)]},
    ),
    (
        "head-on swap along an edge",
        [0.0, 1.0],
        [(0, 1)],
        [[0, 1], [1, 0]],
        dict.fromkeys(("graph", "swept", "kinematic"), [(1, 0, 1)]),
    ),
    (
        "same vertex at the same time",
        [0.0, 1.0, 2.0],
        [(0, 1), (1, 2)],
        [[0, 1], [2, 1]],
        dict.fromkeys(("graph", "swept", "kinematic"), [(1, 0, 1)]),
    ),
    # agent 1 moves 0 -> 1 (length 2) past agent 0 resting 0.15 off the segment's middle: the
    # disks meet mid-step (swept and kinematic); no shared vertex, no swap (graph)
    (
        "past a resting agent, between vertices",
        [[0.0, 0.0], [2.0, 0.0], [1.0, 0.15]],
        [(0, 1)],
        [[2], [0, 1]],
        {"graph": [], "swept": [(1, 0, 1)], "kinematic": [(1, 0, 1)]},
    ),
    # two moves whose segments cross, one agent at the crossing at s = 0.75, the other at s = 0.5:
    # the swept disks meet, the disks at equal times never come closer than 0.35
    (
        "crossing at different instants",
        [[-1.0, 0.0], [1.0, 0.0], [0.5, -1.0], [0.5, 1.0]],
        [(0, 1), (2, 3)],
        [[0, 1], [2, 3]],
        {"graph": [], "swept": [(1, 0, 1)], "kinematic": []},
    ),
    # crossing at the same instant (both at the middle at s = 0.5)
    (
        "crossing at the same instant",
        [[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]],
        [(0, 1), (2, 3)],
        [[0, 1], [2, 3]],
        {"graph": [], "swept": [(1, 0, 1)], "kinematic": [(1, 0, 1)]},
    ),
    # agent 1 follows into the vertex agent 0 leaves in the same step: the swept segments share
    # vertex 1; at equal times the two stay 1 apart
    (
        "following into a vertex just left",
        [0.0, 1.0, 2.0],
        [(0, 1), (1, 2)],
        [[1, 2], [0, 1]],
        {"graph": [], "swept": [(1, 0, 1)], "kinematic": []},
    ),
    # parallel moves 0.25 apart: the disks never touch
    (
        "parallel, 0.25 apart",
        [[0.0, 0.0], [1.0, 0.0], [0.0, 0.25], [1.0, 0.25]],
        [(0, 1), (2, 3)],
        [[0, 1], [2, 3]],
        dict.fromkeys(("graph", "swept", "kinematic"), []),
    ),
    # starts 0.15 apart: the disks overlap at time 0 and as the first step begins (different vertices:
    # no graph conflict)
    (
        "overlapping starts",
        [[0.0, 0.0], [0.15, 0.0], [-1.0, 0.0], [1.15, 0.0]],
        [(0, 2), (1, 3)],
        [[0, 2], [1, 3]],
        {"graph": [], "swept": [(0, 0, 1), (1, 0, 1)], "kinematic": [(0, 0, 1), (1, 0, 1)]},
    ),
    # agent 0 waits at 0 while agent 1 waits at 2, then both stop 1 apart: nothing
    (
        "waiting apart",
        [0.0, 1.0, 2.0],
        [(0, 1), (1, 2)],
        [[0, 0, 0], [2, 2, 1]],
        dict.fromkeys(("graph", "swept", "kinematic"), []),
    ),
]


@pytest.mark.parametrize("model", ["graph", "swept", "kinematic"])
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_hand_made_cases_of_every_conflict_model(case, model):
    _, xs, edges, paths, want = case
    inst = line_instance(xs, [p[0] for p in paths], [p[-1] for p in paths], radius=0.1, model=model, edges=edges)
    rep = validate(inst, paths)
    assert rep.inter_agent == want[model]
    assert rep.ok == (not want[model])
    if rep.ok:
        assert rep.flowtime == sum(arrival_time(p) for p in paths)


def _walled(model):
    """0 -(1)- 1 -(2)- 2 along the x axis; a box over x in [0.8, 1.2] from y = 0.15 up, and a
    box at (2, 0.05) that vertex 2's disk overlaps."""
    inst = line_instance([0.0, 1.0, 2.0], [0], [2], radius=0.1, model=model)
    walls = (
        Obstacle.from_polygon(shapely.box(0.8, 0.15, 1.2, 1.0)),
        Obstacle.from_polygon(shapely.box(1.9, 0.05, 2.1, 1.0)),
    )
    return dataclasses.replace(inst, workspace=Workspace(inst.workspace.bounds, walls))


@pytest.mark.parametrize("model", ["swept", "kinematic"])
def test_moves_and_rests_against_obstacles(model):
    inst = _walled(model)
    # vertex 1's disk is 0.05 clear of the first box and the move 0 -> 1 keeps below it: fine
    short = dataclasses.replace(inst, goals=np.array([1]))
    assert validate(short, [[0, 1]]).ok
    # vertex 2's disk overlaps the second box, at the end and at rest
    rep = validate(inst, [[0, 1, 2]])
    assert not rep.ok and any("vertex 2" in e and "hits an obstacle" in e for e in rep.errors), rep.errors
    # a move whose segment passes under a box closer than the radius (both ends clear)
    low = line_instance([[0.0, 0.0], [2.0, 0.0]], [0], [1], radius=0.2, model=model)
    box = Obstacle.from_polygon(shapely.box(0.9, 0.1, 1.1, 1.0))
    low = dataclasses.replace(low, workspace=Workspace(low.workspace.bounds, (box,)))
    rep = validate(low, [[0, 1]])
    assert not rep.ok and any("swept disk of move 0->1" in e for e in rep.errors), rep.errors
    # the disk leaving the workspace's bounds
    edge = dataclasses.replace(low, workspace=Workspace((-0.1, -1.0, 3.0, 1.0)))
    assert any("leaves the bounds" in e for e in validate(edge, [[0, 1]]).errors)


def test_graph_model_ignores_geometry():
    """Under the graph model only vertices and swaps count: obstacles and disk overlaps do not."""
    inst = _walled("graph")
    assert validate(inst, [[0, 1, 2]]).ok


def test_validator_and_the_oracles_own_geometry_agree_on_random_moves():
    """The validator (shapely, closed-form minimum) and the oracle's motion geometry (its own
    segment distance and quadratic test) are written independently; on random pairs of nearby
    moves of Maze and Box roadmaps they give the same verdict."""
    from oracle import moves_conflict

    from search.instance import random_instance

    checked = conflicts = 0
    for env in ("maze", "box"):
        for model in ("swept", "kinematic"):
            inst = random_instance(env, 2, 1, num_vertices=150, conflict_model=model)
            pos = inst.roadmap.positions
            moves = [(u, u) for u in range(len(pos))] + [tuple(e) for e in inst.roadmap.edges.tolist()]
            starts = pos[[m[0] for m in moves]]
            rng = np.random.default_rng(0)
            rsum = float(inst.radii[0] + inst.radii[1])
            for _ in range(400):
                a = moves[rng.integers(len(moves))]
                near = np.nonzero(np.linalg.norm(starts - pos[a[0]], axis=1) < 0.4)[0]
                b = moves[int(near[rng.integers(len(near))])]
                if a[0] == b[0]:
                    continue
                sub = dataclasses.replace(inst, starts=np.array([a[0], b[0]]), goals=np.array([a[1], b[1]]))
                v = any(t == 1 for t, _, _ in validate(sub, [list(a), list(b)]).inter_agent)
                assert v == moves_conflict(model, pos, a, b, rsum), (env, model, a, b)
                checked += 1
                conflicts += v
    assert checked > 1000 and 0.05 * checked < conflicts < 0.95 * checked
