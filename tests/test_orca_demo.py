"""ORCA (through pyrvo) and the demo's comparison table."""

import numpy as np
import pytest
import shapely
from helpers import grid_instance_open, line_instance

from search.orca import orca
from search.workspace import Obstacle, Workspace


def _min_gap(traj, radii):
    """Smallest distance between two agents' disks over the sampled steps (negative: overlap)."""
    p = np.asarray(traj)  # [M, T + 1, 2]
    gap = np.inf
    for i in range(len(p)):
        for j in range(i + 1, len(p)):
            d = np.linalg.norm(p[i] - p[j], axis=1) - (radii[i] + radii[j])
            gap = min(gap, float(d.min()))
    return gap


def test_orca_swaps_two_agents_in_the_open_without_overlap():
    # a 7 x 5 open grid; the two agents swap opposite corners, their shortest paths crossing.
    # (A perfectly symmetric head-on swap along one row is ORCA's classic deadlock: both stop.)
    inst = grid_instance_open(7, 5, [0, 34], [34, 0], radius=0.3, model="swept")
    r = orca(inst, time_limit=600)
    assert r.status == "solved", r.failure
    traj = np.asarray(r.trajectories)
    assert traj.shape[0] == 2 and traj.shape[2] == 2
    goals = inst.roadmap.positions[inst.goals]
    assert np.all(np.linalg.norm(traj[:, -1] - goals, axis=1) <= 2.05 * 0.3)
    assert _min_gap(traj, inst.radii) >= 0.0
    assert r.flowtime is not None and r.flowtime >= 2 * 7  # at most about one edge (length 1) per step
    assert r.to_json()["trajectories"] == r.trajectories


def test_orca_reports_a_blocked_corridor_as_failed():
    # a corridor 0.3 wide between two walls; the agents (radius 0.1, together 0.4) cannot pass
    inst = line_instance([0.0, 1.0, 2.0, 3.0, 4.0], [0, 4], [4, 0], radius=0.1)
    box = shapely.box
    walls = [box(-1.0, 0.15, 5.0, 1.0), box(-1.0, -1.0, 5.0, -0.15)]
    inst = type(inst)(
        inst.roadmap,
        Workspace((-1.0, -1.0, 5.0, 1.0), tuple(Obstacle.from_polygon(w) for w in walls)),
        inst.starts,
        inst.goals,
        inst.radii,
        inst.conflict_model,
    )
    r = orca(inst, time_limit=600, horizon=40)
    assert r.status == "failed" and r.paths is None and r.flowtime is None
    traj = np.asarray(r.trajectories)
    # stopped, not pushed through each other: no collision recorded, no overlap along the way,
    # and neither agent got past the other
    assert r.failure is None
    assert _min_gap(traj, inst.radii) >= -1e-6
    assert traj[0, -1, 0] < traj[1, -1, 0]


@pytest.mark.slow
def test_demo_prints_one_row_per_planner(tmp_path, capsys):
    from experiments import demo

    png = tmp_path / "d.png"
    assert demo.main(["--agents", "3", "--seed", "1", "--time-limit", "20", "--png", str(png)]) == 0
    out = capsys.readouterr().out.splitlines()
    head = next(k for k, line in enumerate(out) if line.startswith("planner"))
    rows = [line for line in out[head + 1 :] if line.strip() and not line.startswith(str(png))]
    # the two closing lines: the proved optimum and each bound kept, then who failed
    assert any(line.startswith("Optimal flowtime") for line in out), out
    assert any(line.startswith("Every planner solved it.") for line in out), out
    labels = [label for _, _, label in demo.RUNS]
    for label in labels:
        row = next(r for r in rows if r.startswith(label))
        cells = row[len(label) :].split()
        assert cells[0] == "solved", row  # three agents on the default Maze: every planner solves it
        assert row.rstrip().endswith(("yes", "own check")), row  # validated independently (ORCA: its own check)
    assert png.exists()
