"""The validator rejects each kind of bad solution and recomputes flowtime and makespan."""

import numpy as np
from helpers import line_instance

from search.validate import arrival_time, validate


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
