"""Instance files: our JSON round trip, MovingAI and libMultiRobotPlanning importers, bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from search.errors import InputError
from search.formats import load_any, load_lmrp_yaml, load_movingai
from search.instance import load_instance, random_instance

ROOT = __import__("os").path.dirname(__import__("os").path.dirname(__import__("os").path.abspath(__file__)))

MAP = """type octile
height 4
width 5
map
.....
.@@..
.@...
.....
"""
SCEN = """version 1
0\tt.map\t5\t4\t0\t0\t4\t3\t7.0
0\tt.map\t5\t4\t4\t0\t0\t3\t7.0
0\tt.map\t5\t4\t3\t2\t0\t0\t5.0
"""
YAML = """roadmap:
  undirected: True
  allow_wait_actions: True
  edges:
    - [A, B]
    - [B, C]
    - [C, D]
    - [B, E]
  vertices:
    A: [0, 0]
    B: [1, 0]
    C: [2, 0]
    D: [3, 0]
    E: [1, 1]
agents:
  - name: agent0
    start: A
    goal: D
  - name: agent1
    start: D
    goal: E
"""


def test_json_round_trip_is_identity(tmp_path):
    for env in ("maze", "box"):
        inst = random_instance(env, 4, 7, num_vertices=300)
        p = tmp_path / f"{env}.json"
        inst.save(str(p))
        text = p.read_text()
        back = load_instance(str(p))
        back.save(str(tmp_path / "again.json"))
        assert (tmp_path / "again.json").read_text() == text
        np.testing.assert_array_equal(back.roadmap.positions, inst.roadmap.positions)
        np.testing.assert_array_equal(back.roadmap.edges, inst.roadmap.edges)
        assert back.to_json() == json.loads(text)
        d = json.loads(text)
        assert d["format"] == "jgt-instance/1" and d["conflict_model"] == "swept"
        assert set(d) >= {"vertices", "edges", "starts", "goals", "radius", "workspace", "meta"}


def test_movingai_import(tmp_path):
    (tmp_path / "t.map").write_text(MAP)
    (tmp_path / "t.scen").write_text(SCEN)
    inst = load_movingai(str(tmp_path / "t.map"), str(tmp_path / "t.scen"), 2)
    assert inst.conflict_model == "graph" and inst.num_agents == 2
    assert inst.roadmap.num_vertices == 17
    pos = inst.roadmap.positions
    assert pos[inst.starts[0]].tolist() == [0, 0] and pos[inst.goals[0]].tolist() == [4, 3]
    assert pos[inst.starts[1]].tolist() == [4, 0] and pos[inst.goals[1]].tolist() == [0, 3]
    # 4-connected: vertex (2, 2) has neighbours (3, 2) and (2, 3) only
    v = int(np.nonzero((pos == [2, 2]).all(1))[0][0])
    assert sorted(map(tuple, pos[inst.roadmap.neighbors(v)].tolist())) == [(2.0, 3.0), (3.0, 2.0)]
    assert inst.roadmap.num_edges == 2 * 21  # 11 horizontal + 10 vertical neighbour pairs
    with pytest.raises(InputError, match="only 3 agents"):
        load_movingai(str(tmp_path / "t.map"), str(tmp_path / "t.scen"), 4)
    (tmp_path / "bad.scen").write_text("version 1\n0\tt.map\t5\t4\t1\t1\t4\t3\t7.0\n")
    with pytest.raises(InputError, match="blocked"):
        load_movingai(str(tmp_path / "t.map"), str(tmp_path / "bad.scen"), 1)
    (tmp_path / "trunc.map").write_text(MAP[:-12])
    with pytest.raises(InputError, match="truncated"):
        load_movingai(str(tmp_path / "trunc.map"), str(tmp_path / "t.scen"), 1)


def test_lmrp_yaml_import(tmp_path):
    (tmp_path / "r.yaml").write_text(YAML)
    inst = load_lmrp_yaml(str(tmp_path / "r.yaml"))
    names = inst.meta["vertex_names"]
    assert names == ["A", "B", "C", "D", "E"]
    assert [names[s] for s in inst.starts] == ["A", "D"] and [names[g] for g in inst.goals] == ["D", "E"]
    assert inst.roadmap.num_edges == 8 and inst.roadmap.is_symmetric
    assert inst.meta["agent_names"] == ["agent0", "agent1"]
    # without positions: graph model only, vertices named by first appearance
    no_pos = YAML.split("  vertices:")[0] + "agents:" + YAML.split("agents:")[1]
    (tmp_path / "n.yaml").write_text(no_pos)
    inst2 = load_any(str(tmp_path / "n.yaml"))
    assert inst2.conflict_model == "graph" and inst2.meta["vertex_names"] == ["A", "B", "C", "D", "E"]
    (tmp_path / "u.yaml").write_text(YAML.replace("goal: E", "goal: Z"))
    with pytest.raises(InputError, match="unknown vertex name 'Z'"):
        load_lmrp_yaml(str(tmp_path / "u.yaml"))


def _bad(tmp_path, mutate):
    d = random_instance("maze", 3, 0, num_vertices=200).to_json()
    mutate(d)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    return str(p)


@pytest.mark.parametrize(
    "mutate,field",
    [
        (lambda d: d.update(starts=[]), "zero agents"),
        (lambda d: d["starts"].__setitem__(0, 10**6), "starts[0]"),
        (lambda d: d["edges"].append([0, 999]), "edges["),
        (lambda d: d["vertices"].__setitem__(0, [1e400, 0]), "vertices[0]"),
        (lambda d: d.update(goals=[d["goals"][0]] * 3), "goals[1]"),
        (lambda d: d.update(starts=[d["starts"][0], d["starts"][0], d["starts"][2]]), "starts[1]"),
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.update(conflict_model="fuzzy"), "conflict_model"),
        (lambda d: d.pop("radius"), "radius"),
        (lambda d: d["vertices"].__setitem__(d["starts"][0], [-0.99, -0.99]), "starts[0]"),
    ],
)
def test_bad_instance_files_name_the_field(tmp_path, mutate, field):
    path = _bad(tmp_path, mutate)
    with pytest.raises(InputError) as exc:
        load_instance(path)
    assert field in str(exc.value)


def test_truncated_and_missing_files(tmp_path):
    inst = random_instance("maze", 2, 0, num_vertices=100)
    p = tmp_path / "t.json"
    inst.save(str(p))
    p.write_text(p.read_text()[:500])
    with pytest.raises(InputError, match="malformed JSON"):
        load_instance(str(p))
    with pytest.raises(InputError, match="no such file"):
        load_instance(str(tmp_path / "nope.json"))


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "experiments.instances", *args], cwd=ROOT, capture_output=True, text=True
    )


@pytest.mark.slow
def test_cli_writes_instance_and_picture(tmp_path):
    out, png = tmp_path / "i.json", tmp_path / "i.png"
    r = run_cli(
        "--env", "box", "--agents", "3", "--seed", "2", "--vertices", "300", "--out", str(out), "--png", str(png)
    )
    assert r.returncode == 0, r.stderr
    inst = load_instance(str(out))
    assert inst.num_agents == 3 and inst.meta["env"] == "box"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    same = random_instance("box", 3, 2, num_vertices=300)
    assert json.dumps(same.to_json()) == out.read_text()
    r = run_cli(
        "--env",
        "maze",
        "--agents",
        "2",
        "--seed",
        "5",
        "--vertices",
        "150",
        "--count",
        "3",
        "--out-dir",
        str(tmp_path / "set"),
    )
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "set").iterdir())) == 3


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [
        ["--env", "maze", "--agents", "0", "--out", "x.json"],
        ["--env", "lava", "--agents", "2", "--out", "x.json"],
        ["--env", "maze", "--agents", "2"],
        ["--env", "box", "--agents", "400", "--vertices", "100", "--out", "x.json"],
    ],
)
def test_cli_bad_arguments_exit_2_with_one_line(args, tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "experiments.instances", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "PYTHONPATH": ROOT},
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.json").exists()
