"""The paper's two environments, generated from a seed.

Maze: a 15 x 15 occupancy grid (walled border, one-cell corridors, opened walls that make small
rooms, every free cell reachable), normalised to [-1, 1]^2, radius 0.02. Each map's wall fraction
is drawn uniformly from [0.25, 0.57] (the perfect maze's own fraction is 0.569), and walls are
opened preferring those that free a 2 x 2 block, so that the maps match the statistics of the
authors' 3000 published mazes (wall fraction mean 0.41, sd 0.09, range 0.25-0.57; 56 free 2 x 2
blocks on average). ``maze-fixed`` is the earlier generator: always 41% walls, opened uniformly.
``maze-dense`` and ``maze-sparse`` are the paper's generator with the wall fraction drawn from the
two ends of its range only ([0.50, 0.57]: long one-cell corridors; [0.25, 0.33]: open rooms), for
evaluating on maps unlike the training ones (15 x 15 with a walled border cannot go below 0.249).

Box: a walled arena 8 x 10 box lengths with up to eight randomly placed and rotated boxes
(base box 0.485 m x 0.31 m), scaled so that its larger half-extent is 1; radius 0.175 m scaled.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import shapely
import shapely.affinity

from search.workspace import Workspace

MAZE_SIZE = 15
MAZE_RADIUS = 0.02
MAZE_WALL_FRACTION = 0.41  # maze-fixed
MAZE_WALL_RANGE = (0.25, 0.57)
# variant -> wall fraction range of the paper's generator (room-biased openings)
MAZE_WALL_RANGES = {"paper": MAZE_WALL_RANGE, "dense": (0.50, 0.57), "sparse": (0.25, 0.33)}
MAZE_ROOM_BIAS = 1.0  # weight 1 + bias * (2 x 2 blocks a candidate wall would free)

BOX_LENGTH, BOX_WIDTH = 0.485, 0.31
BOX_ARENA = (8, 10)  # box lengths in x and y
BOX_RADIUS_M = 0.175
# (length multiple, width multiple, count): one 3x1, two 2x1, two 1x2, three 1x1.
BOX_INNER = ((3, 1, 1), (2, 1, 2), (1, 2, 2), (1, 1, 3))
BOX_PLACE_PROB = 0.8
BOX_CLEARANCE_M = 0.05
BOX_TRIES = 100


@dataclasses.dataclass(frozen=True)
class Environment:
    """A workspace, the agent radius for it, and what generated it."""

    name: str
    workspace: Workspace
    radius: float
    meta: dict


def maze_grid(
    rng: np.random.Generator, size: int = MAZE_SIZE, wall_fraction: float = MAZE_WALL_FRACTION, room_bias: float = 0.0
) -> np.ndarray:
    """`[size, size]` bool, True = wall. Perfect maze by randomised depth-first search on the
    odd cells, then interior walls removed until ``wall_fraction`` is reached: uniformly at
    random (``room_bias = 0``), or each with weight ``1 + room_bias * b`` where b is the number
    of 2 x 2 blocks that removing it would make free."""
    if size < 5 or size % 2 == 0:
        raise ValueError("maze size must be odd and >= 5")
    wall = np.ones((size, size), dtype=bool)
    cells = [(r, c) for r in range(1, size, 2) for c in range(1, size, 2)]
    start = cells[rng.integers(len(cells))]
    wall[start] = False
    stack = [start]
    while stack:
        r, c = stack[-1]
        nbrs = [
            (r + dr, c + dc)
            for dr, dc in ((2, 0), (-2, 0), (0, 2), (0, -2))
            if 0 < r + dr < size - 1 and 0 < c + dc < size - 1 and wall[r + dr, c + dc]
        ]
        if not nbrs:
            stack.pop()
            continue
        nr, nc = nbrs[rng.integers(len(nbrs))]
        wall[(r + nr) // 2, (c + nc) // 2] = False
        wall[nr, nc] = False
        stack.append((nr, nc))
    target = int(round(wall_fraction * size * size))
    if room_bias == 0:  # the earlier generator, kept as it was
        interior = [(r, c) for r in range(1, size - 1) for c in range(1, size - 1) if wall[r, c]]
        order = rng.permutation(len(interior))
        for k in order:
            if wall.sum() <= target:
                break
            wall[interior[k]] = False
        return wall
    free = int((~wall).sum())
    while size * size - free > target:
        # only walls next to a free cell, so that every free cell stays reachable (row-major order)
        inner = wall[1:-1, 1:-1]
        boxed = wall[:-2, 1:-1] & wall[2:, 1:-1] & wall[1:-1, :-2] & wall[1:-1, 2:]
        rs, cs = np.nonzero(inner & ~boxed)
        rs, cs = rs + 1, cs + 1
        # a 2 x 2 block with this wall as its only wall becomes free when it opens
        lone = (wall[:-1, :-1].astype(np.int8) + wall[1:, :-1] + wall[:-1, 1:] + wall[1:, 1:]) == 1
        gain = (lone[rs - 1, cs - 1].astype(int) + lone[rs - 1, cs] + lone[rs, cs - 1] + lone[rs, cs]).astype(float)
        weights = 1.0 + room_bias * gain
        k = rng.choice(len(rs), p=weights / weights.sum())
        wall[rs[k], cs[k]] = False
        free += 1
    return wall


def free_blocks(wall: np.ndarray) -> int:
    """Number of 2 x 2 blocks of free cells."""
    f = ~wall
    return int((f[:-1, :-1] & f[1:, :-1] & f[:-1, 1:] & f[1:, 1:]).sum())


def grid_obstacles(wall: np.ndarray, cell: float, origin: tuple[float, float]) -> shapely.Geometry:
    """Union of the wall cells as squares; row r, column c covers
    ``[x0 + c*cell, x0 + (c+1)*cell] x [y0 + r*cell, y0 + (r+1)*cell]``."""
    x0, y0 = origin
    rows, cols = np.nonzero(wall)
    boxes = shapely.box(x0 + cols * cell, y0 + rows * cell, x0 + (cols + 1) * cell, y0 + (rows + 1) * cell)
    return shapely.union_all(boxes)


def make_maze(seed: int, variant: str = "paper") -> Environment:
    """``variant``: ``paper`` (the authors' map statistics), ``dense`` / ``sparse`` (the same
    generator, wall fraction from the top / bottom of the paper's range) or ``fixed`` (41% walls,
    uniform openings)."""
    rng = np.random.default_rng(seed)
    if variant in MAZE_WALL_RANGES:
        wall_fraction = float(rng.uniform(*MAZE_WALL_RANGES[variant]))
        wall = maze_grid(rng, wall_fraction=wall_fraction, room_bias=MAZE_ROOM_BIAS)
    elif variant == "fixed":
        wall = maze_grid(rng)
    else:
        raise ValueError(f"unknown maze variant {variant!r}; choose from {sorted([*MAZE_WALL_RANGES, 'fixed'])}")
    cell = 2.0 / MAZE_SIZE
    geom = grid_obstacles(wall, cell, (-1.0, -1.0))
    ws = Workspace.from_geometry((-1.0, -1.0, 1.0, 1.0), geom)
    name = "maze" if variant == "paper" else f"maze-{variant}"
    meta = {
        "env": name,
        "seed": int(seed),
        "grid": ["".join("#" if w else "." for w in row) for row in wall],
        "wall_fraction": float(wall.mean()),
        "free_2x2_blocks": free_blocks(wall),
    }
    return Environment(name, ws, MAZE_RADIUS, meta)


def _rect(cx: float, cy: float, lx: float, ly: float, angle: float) -> shapely.Polygon:
    r = shapely.box(-lx / 2, -ly / 2, lx / 2, ly / 2)
    r = shapely.affinity.rotate(r, angle, origin=(0, 0), use_radians=True)
    return shapely.affinity.translate(r, cx, cy)


def make_box(seed: int) -> Environment:
    rng = np.random.default_rng(seed)
    nx, ny = BOX_ARENA
    w, h = nx * BOX_LENGTH, ny * BOX_LENGTH
    hx, hy = w / 2, h / 2
    # Border boxes laid end to end; shared edges computed once so that neighbours meet exactly.
    xs = [-hx + k * BOX_LENGTH for k in range(nx)] + [hx]
    ys = [-hy + k * BOX_LENGTH for k in range(ny)] + [hy]
    walls = []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        walls.append(shapely.box(x0, -hy, x1, -hy + BOX_WIDTH))
        walls.append(shapely.box(x0, hy - BOX_WIDTH, x1, hy))
    for y0, y1 in zip(ys[:-1], ys[1:]):  # side walls: the box turned by 90 degrees
        walls.append(shapely.box(-hx, y0, -hx + BOX_WIDTH, y1))
        walls.append(shapely.box(hx - BOX_WIDTH, y0, hx, y1))
    wall_union = shapely.union_all(walls)
    inner_x, inner_y = hx - BOX_WIDTH, hy - BOX_WIDTH
    placed: list[shapely.Polygon] = []
    specs = [(lm, wm) for lm, wm, n in BOX_INNER for _ in range(n)]
    for lm, wm in specs:
        if rng.random() >= BOX_PLACE_PROB:
            continue
        for _ in range(BOX_TRIES):
            cx = rng.uniform(-inner_x, inner_x)
            cy = rng.uniform(-inner_y, inner_y)
            ang = rng.uniform(0.0, 2 * np.pi)
            cand = _rect(cx, cy, lm * BOX_LENGTH, wm * BOX_WIDTH, ang)
            if cand.distance(wall_union) < BOX_CLEARANCE_M:
                continue
            if any(cand.distance(p) < BOX_CLEARANCE_M for p in placed):
                continue
            placed.append(cand)
            break
    scale = 1.0 / max(hx, hy)
    geom = shapely.affinity.scale(shapely.union_all(walls + placed), scale, scale, origin=(0, 0))
    ws = Workspace.from_geometry((-hx * scale, -hy * scale, hx * scale, hy * scale), geom)
    meta = {"env": "box", "seed": int(seed), "inner_boxes": len(placed), "scale": scale}
    return Environment("box", ws, BOX_RADIUS_M * scale, meta)


ENVIRONMENTS = {
    "maze": make_maze,
    "box": make_box,
    "maze-fixed": lambda seed: make_maze(seed, "fixed"),
    "maze-dense": lambda seed: make_maze(seed, "dense"),
    "maze-sparse": lambda seed: make_maze(seed, "sparse"),
}
ENV_NAMES = tuple(ENVIRONMENTS)


def make_environment(name: str, seed: int) -> Environment:
    if name not in ENVIRONMENTS:
        raise ValueError(f"unknown environment {name!r}; choose from {sorted(ENVIRONMENTS)}")
    return ENVIRONMENTS[name](seed)
