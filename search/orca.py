"""ORCA baseline through the ``pyrvo`` bindings of RVO2.

Each agent follows the waypoints of its own shortest roadmap path (Euclidean edge lengths); ORCA
avoids the other agents, and the obstacles are given to the simulator as polygons (exteriors
counter-clockwise, holes clockwise, as RVO2 expects). The maximum speed is the mean roadmap edge
length per time step, so one edge takes about one step; each step is simulated in ``substeps``
sub-steps. Success: every agent within ``goal_tolerance`` of its goal by the horizon, and no
collision (two disks overlapping, or a disk touching an obstacle) at any simulated sub-step.
The result has no roadmap paths; it reports the trajectories sampled once per time step, and the
flowtime as the sum of the steps at which each agent last reached its goal.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse.csgraph
import shapely

from search.result import FAILED, INFEASIBLE, SOLVED, TIMEOUT, PlanResult, Stats


def _waypoints(instance, agent: int, pred: np.ndarray) -> list[np.ndarray]:
    pos = instance.roadmap.positions
    g = int(instance.goals[agent])
    v = int(instance.starts[agent])
    out = []
    while v != g:
        v = int(pred[v])
        out.append(pos[v])
    return out


def _routes(instance) -> tuple[list, float]:
    """Each agent's waypoints along its Euclidean shortest roadmap path (Dijkstra from its goal
    on the reversed graph), and the speed: the mean edge length per step."""
    rm = instance.roadmap
    lengths = np.linalg.norm(rm.edge_features, axis=1)
    w = rm.csr.copy()
    w.data = lengths
    reverse = w.T.tocsr()
    waypoints = []
    for a in range(instance.num_agents):
        _, pred = scipy.sparse.csgraph.dijkstra(reverse, indices=int(instance.goals[a]), return_predecessors=True)
        waypoints.append(_waypoints(instance, a, pred))
    return waypoints, float(lengths.mean())


def _simulator(pyrvo, instance, dt: float, speed: float, safety: float):
    """The RVO2 simulator with the agents at their starts (radii enlarged by ``safety``) and the
    workspace's obstacles."""
    pos = instance.roadmap.positions
    radii = np.asarray(instance.radii, dtype=np.float64)
    rmax = float(radii.max())
    sim = pyrvo.RVOSimulator(dt, 10 * rmax + 2 * speed, 10, 2.0, 1.0, rmax * safety, speed)
    for a in range(instance.num_agents):
        sim.add_agent(tuple(map(float, pos[instance.starts[a]])))
        sim.set_agent_radius(a, float(radii[a]) * safety)
    for ob in instance.workspace.obstacles:
        poly = shapely.geometry.polygon.orient(shapely.Polygon(ob.exterior, ob.holes), 1.0)
        sim.add_obstacle([tuple(p) for p in list(poly.exterior.coords)[:-1]])
        for ring in poly.interiors:
            sim.add_obstacle([tuple(p) for p in list(ring.coords)[:-1]])
    sim.process_obstacles()
    return sim


def _collision(cur, iu, ju, rs, obstacles, radii, step: int) -> str | None:
    """Why the real disks at ``cur`` collide (two of them, or one with an obstacle), or None."""
    if len(iu):
        dd = np.linalg.norm(cur[iu] - cur[ju], axis=1)
        if np.any(dd < rs - 1e-6):
            k = int(np.argmax(dd < rs - 1e-6))
            return f"agents {iu[k]} and {ju[k]} collide at step {step}"
    if obstacles is not None:
        hit = shapely.dwithin(obstacles, shapely.points(cur), radii - 1e-6)
        if hit.any():
            return f"agent {int(np.argmax(hit))} hits an obstacle at step {step}"
    return None


def orca(
    instance,
    time_limit: float = 60.0,
    substeps: int = 10,
    horizon: int | None = None,
    goal_tolerance: float | None = None,
    safety: float = 1.1,
    **_,
) -> PlanResult:
    """``safety``: the simulator's agents are this much larger than the real ones, which keeps
    ORCA's small overlaps in crowds from becoming collisions of the real disks."""
    import pyrvo

    instance.check()  # bad input raises InputError here, before the clock
    t0 = time.perf_counter()
    stats = Stats()
    rm = instance.roadmap
    if instance.unreachable_agents():
        return PlanResult(INFEASIBLE, "orca", None, stats)
    pos = rm.positions
    m = instance.num_agents
    waypoints, speed = _routes(instance)
    dt = 1.0 / substeps
    radii = np.asarray(instance.radii, dtype=np.float64)
    tol = 2.05 * float(radii.min()) if goal_tolerance is None else goal_tolerance
    horizon = horizon or 2 * max(len(wp) for wp in waypoints) + 20
    sim = _simulator(pyrvo, instance, dt, speed, safety)
    goals = pos[instance.goals]
    nxt = [0] * m
    traj = [pos[instance.starts].copy()]
    arrived_at = np.full(m, -1)
    obstacles = instance.workspace.obstacle_union
    has_obs = not obstacles.is_empty
    iu, ju = np.triu_indices(m, 1)
    rs = radii[iu] + radii[ju]
    status = FAILED
    collision = None
    for step in range(1, horizon + 1):
        for _sub in range(substeps):
            cur = np.array([sim.get_agent_position(a).to_tuple() for a in range(m)])
            for a in range(m):
                wp = waypoints[a]
                while nxt[a] < len(wp) - 1 and np.linalg.norm(wp[nxt[a]] - cur[a]) < max(radii[a], speed * dt):
                    nxt[a] += 1
                target = wp[nxt[a]] if wp else goals[a]
                d = target - cur[a]
                dist = float(np.hypot(*d))
                v = d / dist * speed if dist > speed * dt else d / dt
                sim.set_agent_pref_velocity(a, (float(v[0]), float(v[1])))
            sim.do_step()
            cur = np.array([sim.get_agent_position(a).to_tuple() for a in range(m)])
            collision = _collision(cur, iu, ju, rs, obstacles if has_obs else None, radii, step)
            if collision:
                break
        if collision:
            break
        traj.append(cur)
        at_goal = np.linalg.norm(cur - goals, axis=1) <= tol
        arrived_at = np.where(at_goal, np.where(arrived_at < 0, step, arrived_at), -1)
        if at_goal.all():
            status = SOLVED
            break
        if time.perf_counter() - t0 > time_limit:
            status = TIMEOUT
            break
    stats.time_s = time.perf_counter() - t0
    stats.time_other_s = stats.time_s
    res = PlanResult(
        status, "orca", None, stats, trajectories=np.stack(traj).transpose(1, 0, 2).tolist(), failure=collision
    )
    if status == SOLVED:
        res.flowtime = int(arrived_at.sum())
        res.makespan = int(arrived_at.max())
    return res
