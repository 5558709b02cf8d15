"""The solve command: exit codes, result files, validated solutions, bad input."""

import json
import os
import subprocess
import sys

import pytest

from experiments import COMMANDS
from search.instance import load_instance, random_instance
from search.options import PRESETS
from search.validate import validate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def solve(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "experiments.solve", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": ROOT},
    )


@pytest.mark.slow
def test_solve_writes_a_validated_result(tmp_path):
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    r = solve(
        "--env",
        "maze",
        "--agents",
        "4",
        "--seed",
        "3",
        "--vertices",
        "300",
        "--planner",
        "focal",
        "--w",
        "1.5",
        "--out",
        str(out),
        "--png",
        str(png),
        "--gif",
        str(tmp_path / "r.gif"),
    )
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.strip().splitlines()) == 1 and "solved" in r.stdout
    res = json.loads(out.read_text())
    assert set(res) >= {"status", "planner", "w", "flowtime", "makespan", "paths", "stats", "instance"}
    assert res["status"] == "solved" and res["w"] == 1.5 and "time_s" in res["stats"]
    (tmp_path / "inst.json").write_text(json.dumps(res["instance"]))
    inst = load_instance(str(tmp_path / "inst.json"))
    rep = validate(inst, res["paths"])
    assert rep.ok and rep.flowtime == res["flowtime"]
    assert png.exists() and (tmp_path / "r.gif").exists()


@pytest.mark.slow
def test_solve_reads_instance_files_and_reports_unsolved(tmp_path):
    inst = random_instance("box", 2, 4, num_vertices=300)
    inst.save(str(tmp_path / "i.json"))
    r = solve("--instance", str(tmp_path / "i.json"), "--planner", "ecbs")
    assert r.returncode == 0, r.stderr
    r = solve("--instance", str(tmp_path / "i.json"), "--planner", "ecbs", "--split", "standard")
    assert r.returncode == 0, r.stderr
    r = solve("--instance", str(tmp_path / "i.json"), "--planner", "ecbs", "--no-cat")
    assert r.returncode == 2 and "--cat: does not apply to ecbs" in r.stderr
    r = solve("--instance", str(tmp_path / "i.json"), "--planner", "ecbs", "--split", "biclique")
    assert r.returncode == 2 and "ecbs splits standard or disjoint" in r.stderr
    r = solve(
        "--instance",
        str(tmp_path / "i.json"),
        "--planner",
        "cbs",
        "--preset",
        "icbs",
        "--split",
        "biclique",
        "--target",
        "--out",
        str(tmp_path / "b.json"),
    )
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "b.json").read_text())
    assert res["status"] == "solved" and validate(inst, res["paths"]).ok
    assert res["options"] == {"preset": None, **PRESETS["icbs"].to_json(), "split": "biclique", "target": True}
    r = solve("--instance", str(tmp_path / "i.json"), "--planner", "cbs", "--out", str(tmp_path / "a.json"))
    assert r.returncode == 0, r.stderr
    strong = json.loads((tmp_path / "a.json").read_text())  # the default: the strongest preset
    assert strong["status"] == "solved" and strong["flowtime"] == res["flowtime"]
    assert strong["options"] == {"preset": "strongest", **PRESETS["strongest"].to_json()}
    r = solve(
        "--instance", str(tmp_path / "i.json"), "--planner", "cbs", "--node-limit", "1", "--conflicts", "kinematic"
    )
    assert r.returncode in (0, 3)
    # unreachable goal: bad input, exit 2, one line naming the agent
    d = inst.to_json()
    d["edges"] = []
    (tmp_path / "u.json").write_text(json.dumps(d))
    r = solve("--instance", str(tmp_path / "u.json"))
    assert r.returncode == 2 and "goals[0]: agent 0's goal" in r.stderr and len(r.stderr.splitlines()) == 1


@pytest.mark.slow
@pytest.mark.parametrize(
    "args,needle",
    [
        (["--env", "maze", "--agents", "2", "--w", "0.5", "--planner", "focal"], "--w"),
        (["--env", "maze", "--agents", "2", "--w", "abc", "--planner", "focal"], "--w"),
        (["--instance", "missing.json"], "no such file"),
        (["--env", "maze"], "--agents"),
        (["--env", "maze", "--agents", "2", "--planner", "magic"], "planner"),
        (["--env", "maze", "--agents", "2", "--time-limit", "-1"], "time-limit"),
    ],
)
def test_solve_bad_input_exits_2(args, needle, tmp_path):
    r = solve(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert needle in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_solve_movingai_and_yaml(tmp_path):
    from test_io import MAP, SCEN, YAML

    (tmp_path / "t.map").write_text(MAP)
    (tmp_path / "t.scen").write_text(SCEN)
    r = solve(
        "--instance",
        str(tmp_path / "t.map"),
        "--scen",
        str(tmp_path / "t.scen"),
        "--agents",
        "3",
        "--out",
        str(tmp_path / "r.json"),
    )
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "r.json").read_text())["flowtime"] >= 7 + 7 + 5
    (tmp_path / "r.yaml").write_text(YAML)
    r = solve("--instance", str(tmp_path / "r.yaml"), "--planner", "cbs")
    assert r.returncode == 0, r.stderr
    # prioritized planning is incomplete: agent 1 cannot get past agent 0 on the corridor
    r = solve("--instance", str(tmp_path / "r.yaml"), "--planner", "pp")
    assert r.returncode == 3 and "failed" in r.stdout


@pytest.mark.parametrize("command", COMMANDS)
def test_every_option_of_every_command_has_a_help_line(command, monkeypatch, capsys):
    """``--help`` of every command documents every option (its default shown where it has one);
    the parser is caught as the command builds it, so nothing runs."""
    import argparse
    import importlib

    caught = {}

    class Built(Exception):
        pass

    def grab(self, *args, **kwargs):
        caught["parser"] = self
        raise Built

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", grab)
    main = importlib.import_module(f"experiments.{command}").main
    with pytest.raises(Built):
        main(["--help"])
    parser = caught["parser"]
    actions = [a for a in parser._actions if a.dest != "help"]
    for sub in parser._subparsers._group_actions if parser._subparsers else []:
        for p in sub.choices.values():
            actions += [a for a in p._actions if a.dest != "help"]
    undocumented = [a.option_strings[-1] if a.option_strings else a.dest for a in actions if not a.help]
    assert undocumented == [], undocumented
