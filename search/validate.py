"""An independent solution validator: plain loops and shapely, no code shared with
``search.conflicts``. Every solution a planner returns is passed through it."""

from __future__ import annotations

import dataclasses
import math

import shapely

TOL = 1e-9


@dataclasses.dataclass
class Report:
    ok: bool
    errors: list[str]
    flowtime: int | None = None
    makespan: int | None = None
    # Every inter-agent violation as (t, i, j), i < j, sorted; t = 0 for overlapping starts.
    inter_agent: list = dataclasses.field(default_factory=list)


def arrival_time(path) -> int:
    """T_i: the last time step at which the agent is not yet at rest at its goal."""
    goal = path[-1]
    t = len(path) - 1
    while t > 0 and path[t - 1] == goal:
        t -= 1
    return t


def _kinematic_distance(a0, a1, b0, b1) -> float:
    """Closed-form minimum over s in [0, 1] of |(a0 - b0) + s ((a1 - a0) - (b1 - b0))|."""
    px, py = a0[0] - b0[0], a0[1] - b0[1]
    qx, qy = (a1[0] - a0[0]) - (b1[0] - b0[0]), (a1[1] - a0[1]) - (b1[1] - b0[1])
    qq = qx * qx + qy * qy
    s = 0.0 if qq == 0.0 else min(1.0, max(0.0, -(px * qx + py * qy) / qq))
    return math.hypot(px + s * qx, py + s * qy)


def _shape(p, q):
    return shapely.Point(p) if tuple(p) == tuple(q) else shapely.LineString([p, q])


def _vertex(v) -> int:
    """A path entry as a vertex id: a whole number (not a bool, not a fraction, not text)."""
    import numbers

    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise TypeError(f"a vertex id must be a whole number, not {type(v).__name__} {v!r}")
    return int(v)


def _agent_errors(instance, paths, pos, edge_set, add) -> None:
    """Each path alone: its endpoints, its moves along edges, and (disk models) its disk inside
    the bounds and off the obstacles, at rest and swept along each move."""
    n = len(pos)
    model = instance.conflict_model
    ws = instance.workspace
    xmin, ymin, xmax, ymax = ws.bounds
    obstacles = ws.obstacle_union
    has_obstacles = not obstacles.is_empty
    for i, p in enumerate(paths):
        if not p:
            add(f"agent {i}: empty path")
            continue
        if any(v < 0 or v >= n for v in p):
            add(f"agent {i}: vertex out of range")
            continue
        if p[0] != int(instance.starts[i]):
            add(f"agent {i}: starts at {p[0]}, not at its start {int(instance.starts[i])}")
        if p[-1] != int(instance.goals[i]):
            add(f"agent {i}: ends at {p[-1]}, not at its goal {int(instance.goals[i])}")
        for t in range(1, len(p)):
            if p[t] != p[t - 1] and (p[t - 1], p[t]) not in edge_set:
                add(f"agent {i}: move {p[t - 1]}->{p[t]} at step {t} is not an edge")
        if model == "graph":
            continue
        r = float(instance.radii[i])
        for t, v in enumerate(p):
            x, y = pos[v]
            if x - r < xmin - TOL or x + r > xmax + TOL or y - r < ymin - TOL or y + r > ymax + TOL:
                add(f"agent {i}: disk at vertex {v} (time {t}) leaves the bounds")
            elif has_obstacles and obstacles.distance(shapely.Point(x, y)) < r - TOL:
                add(f"agent {i}: disk at vertex {v} (time {t}) hits an obstacle")
        for t in range(1, len(p)):
            if p[t] != p[t - 1] and has_obstacles:
                if obstacles.distance(shapely.LineString([pos[p[t - 1]], pos[p[t]]])) < r - TOL:
                    add(f"agent {i}: swept disk of move {p[t - 1]}->{p[t]} at step {t} hits an obstacle")


def _pair_conflicts(instance, paths, pos, add) -> None:
    """Every pair of agents at every time step up to the longest path (an agent stays at its
    goal after its path ends), under the instance's conflict model."""
    m = instance.num_agents
    radii = [float(r) for r in instance.radii]
    model = instance.conflict_model
    horizon = max(len(p) for p in paths) - 1

    def at(p, t):
        return p[t] if t < len(p) else p[-1]

    for i in range(m):
        for j in range(i + 1, m):
            pi, pj = paths[i], paths[j]
            rs = radii[i] + radii[j]
            if model == "graph":
                if pi[0] == pj[0]:
                    add(f"agents {i},{j}: same start vertex", (0, i, j))
            elif math.dist(pos[pi[0]], pos[pj[0]]) < rs:
                add(f"agents {i},{j}: overlap at time 0", (0, i, j))
            for t in range(1, horizon + 1):
                ui, vi, uj, vj = at(pi, t - 1), at(pi, t), at(pj, t - 1), at(pj, t)
                if model == "graph":
                    if vi == vj:
                        add(f"agents {i},{j}: both at vertex {vi} at time {t}", (t, i, j))
                    elif ui == vj and uj == vi and ui != vi:
                        add(f"agents {i},{j}: swap along edge {ui}-{vi} at step {t}", (t, i, j))
                    continue
                gap = math.dist(pos[vi], pos[vj])
                if gap < rs:
                    add(f"agents {i},{j}: disks overlap at time {t}", (t, i, j))
                elif gap >= rs + math.dist(pos[ui], pos[vi]) + math.dist(pos[uj], pos[vj]):
                    # no two points of the two moves are nearer than the ends' distance less
                    # both moves' lengths (triangle inequality): neither check below can fire
                    continue
                elif model == "swept":
                    if _shape(pos[ui], pos[vi]).distance(_shape(pos[uj], pos[vj])) < rs:
                        add(f"agents {i},{j}: swept disks overlap at step {t}", (t, i, j))
                elif _kinematic_distance(pos[ui], pos[vi], pos[uj], pos[vj]) < rs:
                    add(f"agents {i},{j}: disks touch while moving at step {t}", (t, i, j))


def validate(instance, paths, max_errors: int = 20) -> Report:
    """Check endpoints, moves along edges or waits, obstacles, and the inter-agent objective of
    the instance's conflict model; recompute flowtime and makespan."""
    from search.errors import InputError
    from search.instance import Instance

    if not isinstance(instance, Instance):
        raise InputError("instance", f"a search.Instance, not {type(instance).__name__}")
    errors: list[str] = []
    pos = [tuple(map(float, p)) for p in instance.roadmap.positions.tolist()]
    edge_set = {(int(u), int(v)) for u, v in instance.roadmap.edges.tolist()}
    m = instance.num_agents
    if paths is None or not hasattr(paths, "__len__") or isinstance(paths, (str, bytes)) or len(paths) != m:
        if paths is None:
            n: object = None
        elif hasattr(paths, "__len__") and not isinstance(paths, (str, bytes)):
            n = len(paths)
        else:
            n = f"a {type(paths).__name__}"
        return Report(False, [f"expected {m} paths, got {n}"])
    try:
        paths = [[_vertex(v) for v in p] for p in paths]
    except (TypeError, ValueError) as exc:
        return Report(False, [f"paths: {exc}"])
    inter: list[tuple[int, int, int]] = []

    def add(msg, tij=None):
        if tij is not None:
            inter.append(tij)
        if len(errors) < max_errors:
            errors.append(msg)

    _agent_errors(instance, paths, pos, edge_set, add)
    if errors:
        return Report(False, errors)
    _pair_conflicts(instance, paths, pos, add)
    flowtime = sum(arrival_time(p) for p in paths)
    makespan = max(arrival_time(p) for p in paths)
    return Report(not errors, errors, flowtime, makespan, sorted(inter))
