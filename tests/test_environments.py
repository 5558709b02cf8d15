"""Maze and Box workspaces, roadmaps and seeded random instances."""

import json
from collections import deque

import numpy as np
import pytest
import shapely

from search.environments import free_blocks, make_box, make_environment, make_maze, maze_grid
from search.instance import random_instance
from search.roadmap import build_roadmap


def free_cells_connected(wall):
    free = list(zip(*np.nonzero(~wall)))
    seen = {free[0]}
    q = deque([free[0]])
    while q:
        r, c = q.popleft()
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if not wall[nr, nc] and (nr, nc) not in seen:
                seen.add((nr, nc))
                q.append((nr, nc))
    return len(seen) == len(free)


@pytest.mark.parametrize("seed", range(10))
def test_maze_grid_properties(seed):
    wall = maze_grid(np.random.default_rng(seed))
    assert wall.shape == (15, 15)
    assert wall[0].all() and wall[-1].all() and wall[:, 0].all() and wall[:, -1].all()
    assert abs(wall.mean() - 0.41) < 0.01
    assert free_cells_connected(wall)
    # a one-cell corridor: some free cell has walls on two opposite sides
    inner = ~wall[1:-1, 1:-1]
    corridor = inner & ((wall[:-2, 1:-1] & wall[2:, 1:-1]) | (wall[1:-1, :-2] & wall[1:-1, 2:]))
    assert corridor.any()


@pytest.mark.slow
def test_maze_map_statistics_match_the_papers_maps():
    """Over many seeds: wall fraction mean 0.41, sd 0.09, range within 0.25-0.57, and about 56
    free 2 x 2 blocks per map (the authors' 3000 maps); every map connected."""
    fracs, blocks = [], []
    for seed in range(600):
        env = make_maze(seed)
        wall = np.array([[ch == "#" for ch in row] for row in env.meta["grid"]])
        assert free_cells_connected(wall)
        assert env.meta["free_2x2_blocks"] == free_blocks(wall)
        fracs.append(wall.mean())
        blocks.append(free_blocks(wall))
    # 600 maps: the mean of U(0.25, 0.57) has sd 0.004 (these seeds draw 0.419, and 3000 seeds
    # 0.411 with 57.3 blocks); fewer walls, more blocks
    assert abs(np.mean(fracs) - 0.41) < 0.015 and abs(np.std(fracs) - 0.09) < 0.01
    assert 0.245 <= min(fracs) and max(fracs) <= 0.57
    assert 51 <= np.mean(blocks) <= 61
    # the earlier generator stays selectable, unchanged: always 41% walls
    assert all(abs(make_maze(s, "fixed").meta["wall_fraction"] - 0.409) < 0.001 for s in range(5))


def test_maze_workspace_matches_grid():
    env = make_maze(3)
    grid = env.meta["grid"]
    ws = env.workspace
    cell = 2 / 15
    for r in range(15):
        for c in range(15):
            centre = np.array([[-1 + (c + 0.5) * cell, -1 + (r + 0.5) * cell]])
            assert ws.points_free(centre, 0.02)[0] == (grid[r][c] == ".")
    assert env.radius == 0.02


def test_box_workspace():
    for seed in range(5):
        env = make_box(seed)
        xmin, ymin, xmax, ymax = env.workspace.bounds
        assert max(abs(xmin), abs(ymin), abs(xmax), abs(ymax)) == pytest.approx(1.0)
        assert env.radius == pytest.approx(0.175 / 2.425)
        polys = list(shapely.get_parts(env.workspace.obstacle_union))
        # 36 wall boxes merge into the border frame; the inner boxes stay apart
        assert 1 + env.meta["inner_boxes"] == len(polys)
        assert env.meta["inner_boxes"] <= 8


@pytest.mark.parametrize("env", ["maze", "box"])
def test_roadmap_vertices_and_edges_are_free(env):
    inst = random_instance(env, 3, 0, num_vertices=400)
    rm, ws, r = inst.roadmap, inst.workspace, inst.radius
    assert rm.num_vertices == 400
    assert ws.points_free(rm.positions, r).all()
    e = rm.edges
    assert ws.segments_free(rm.positions[e[:, 0]], rm.positions[e[:, 1]], r).all()
    assert rm.is_symmetric
    assert not np.any(e[:, 0] == e[:, 1])  # waits are implicit
    # independent check with shapely, edge by edge on a sample
    obs = ws.obstacle_union
    for u, v in e[:: max(1, len(e) // 200)]:
        assert obs.distance(shapely.LineString([rm.positions[u], rm.positions[v]])) > r
    lengths = np.linalg.norm(rm.edge_features, axis=1)
    if env == "box":
        assert lengths.max() <= 0.125
    else:
        # k-NN with k = 6: every kept neighbour is among the 6 nearest of one of the two ends
        from scipy.spatial import cKDTree

        _, nn = cKDTree(rm.positions).query(rm.positions, 7)
        for u, v in e[:500]:
            assert v in nn[u] or u in nn[v]


def test_free_space_rejects_blocked_points():
    env = make_maze(0)
    ws = env.workspace
    pts = np.array([[-0.99, -0.99], [0.0, 0.0], [1.5, 0.0], [np.nan, 0.0]])
    free = ws.points_free(pts, 0.02)
    assert not free[0] and not free[2] and not free[3]


@pytest.mark.parametrize("env", ["maze", "box"])
def test_seeded_determinism_byte_for_byte(env):
    a = json.dumps(random_instance(env, 5, 42).to_json())
    b = json.dumps(random_instance(env, 5, 42).to_json())
    c = json.dumps(random_instance(env, 5, 43).to_json())
    assert a == b and a != c


def test_instance_rule_separation_and_reachability():
    for env in ("maze", "box"):
        inst = random_instance(env, 8, 1, num_vertices=500)
        pos = inst.roadmap.positions
        r = inst.radius
        pts = [(pos[s], pos[g]) for s, g in zip(inst.starts, inst.goals)]
        for i in range(1, 8):
            for j in range(i):
                for a in pts[i]:
                    for b in pts[j]:
                        assert np.linalg.norm(a - b) > 2 * r
        assert np.all(inst.starts != inst.goals)
        for s, g in zip(inst.starts, inst.goals):
            assert inst.roadmap.hop_distances_to(int(g))[s] < 10**6


def test_components_and_unreachable():
    from helpers import line_instance

    inst = line_instance([0.0, 1.0, 5.0, 6.0], [0], [3], edges=[(0, 1), (2, 3)])
    rm = inst.roadmap
    assert len(set(rm.components.tolist())) == 2
    assert not rm.reachable(0, 3) and rm.reachable(2, 3)
    assert inst.check().unreachable_agents() == [0]


def test_halton_sampler_and_counts():
    env = make_maze(1)
    rm = build_roadmap(env.workspace, env.radius, 250, k=6, rng=np.random.default_rng(0))
    assert rm.num_vertices == 250
    deg = np.diff(rm.indptr)
    assert deg.min() >= 1 and np.median(deg) >= 6


def test_dense_and_sparse_mazes_draw_their_wall_fraction_from_one_end_of_the_papers_range():
    """The evaluation maps unlike the training ones: the paper's generator, the wall fraction drawn
    from [0.50, 0.57] or [0.25, 0.33]; every map connected; their instances build."""
    for name, (lo, hi) in (("maze-dense", (0.50, 0.57)), ("maze-sparse", (0.245, 0.33))):
        for seed in range(20):
            env = make_environment(name, seed)
            wall = np.array([[ch == "#" for ch in row] for row in env.meta["grid"]])
            assert env.name == env.meta["env"] == name
            assert free_cells_connected(wall)
            assert lo - 0.005 <= wall.mean() <= hi + 0.005
    inst = random_instance("maze-dense", 6, 1, 300)
    assert inst.meta["env"] == "maze-dense" and inst.meta["wall_fraction"] >= 0.495
    with pytest.raises(ValueError, match="unknown maze variant"):
        make_maze(0, "nope")
