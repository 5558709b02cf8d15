"""Nothing lost, nothing unbounded. Run files survive damage: a damaged gzip member in the middle
is reported with its position and skipped, never taken for the end of the file; the intact
members after it are read and kept when a sweep resumes (the file rewritten from them, the
damaged one kept beside it); readers refuse a damaged file unless told to go on. Outputs never
overwrite inputs; one writer per output folder; counts have ceilings; the library door checks
types; a damaged checkpoint is one line."""

import gzip
import json
import os

import pytest

from experiments import compare, figures, recheck, sweep
from experiments.runs import RunFile, Scan, load_runs
from search.errors import InputError


def _record(spec, m, k, status="solved", **extra):
    return {"spec": spec, "agents": m, "k": k, "status": status, "time_s": 1.0, "flowtime": 3, "stats": {}, **extra}


def _six_members(folder):
    f = RunFile(str(folder))
    for k in range(6):
        f.append([_record("pp", 2, k)])  # one gzip member each, as a sweep writes them
    return f


def _member_starts(data: bytes) -> list[int]:
    scan, starts, pos = Scan(data), [], 0
    assert not scan.damaged and not scan.torn
    while pos < len(data):
        starts.append(pos)
        pos = data.index(b"\x1f\x8b\x08", pos + 1) if data.find(b"\x1f\x8b\x08", pos + 1) >= 0 else len(data)
    return starts


def _zero_in_member(path, member, nbytes=8):
    data = bytearray(open(path, "rb").read())
    start = _member_starts(bytes(data))[member]
    data[start + 12 : start + 12 + nbytes] = bytes(nbytes)  # inside its deflate stream
    open(path, "wb").write(bytes(data))
    return bytes(data)


def test_a_damaged_middle_member_loses_only_its_own_runs(tmp_path):
    f = _six_members(tmp_path)
    damaged = _zero_in_member(f.path, 1)
    runs, problems = RunFile(str(tmp_path)).read()
    assert [r["k"] for r in runs] == [0, 2, 3, 4, 5]
    assert len(problems) == 1 and "gzip member 2" in problems[0] and "bytes" in problems[0]
    # the next append rewrites the file from the intact runs; the damaged file is kept beside it
    g = RunFile(str(tmp_path))
    g.append([_record("pp", 2, 1)])
    assert open(f.path + ".damaged-1", "rb").read() == damaged
    runs, problems = RunFile(str(tmp_path)).read()
    assert sorted(r["k"] for r in runs) == [0, 1, 2, 3, 4, 5] and problems == []


def test_a_torn_end_is_still_cut_off_and_kept_nowhere(tmp_path):
    f = _six_members(tmp_path)
    good = open(f.path, "rb").read()
    with open(f.path, "ab") as out:
        out.write(gzip.compress(json.dumps(_record("pp", 2, 6)).encode())[:-5])
    g = RunFile(str(tmp_path))
    assert "torn" in g.read()[1][0] and g.skipped == 0
    g.append([_record("pp", 2, 6)])
    assert open(f.path, "rb").read().startswith(good) and not os.path.exists(f.path + ".damaged-1")
    assert len(RunFile(str(tmp_path)).read()[0]) == 7


def test_a_plain_jsonl_file_in_its_place_is_read_and_rewritten_not_truncated(tmp_path):
    path = tmp_path / "runs.jsonl.gz"
    lines = [json.dumps(_record("pp", 2, k)) for k in range(4)]
    path.write_text("\n".join(lines) + "\n")
    runs, problems = RunFile(str(tmp_path)).read()
    assert len(runs) == 4 and "not gzip" in problems[0]
    RunFile(str(tmp_path)).append([_record("pp", 2, 4)])
    assert len(RunFile(str(tmp_path)).read()[0]) == 5 and RunFile(str(tmp_path)).read()[1] == []
    assert (tmp_path / "runs.jsonl.gz.damaged-1").read_text() == "\n".join(lines) + "\n"


def test_record_fields_are_checked_by_type(tmp_path):
    f = RunFile(str(tmp_path))
    f.append([_record("pp", 2, 0), _record("pp", "2", 1), _record("pp", 2, True), _record("pp", 2, 3, flowtime="x")])
    runs, problems = RunFile(str(tmp_path)).read()
    assert [r["k"] for r in runs] == [0]
    assert len(problems) == 3 and "agents is str" in problems[0] and "k is bool" in problems[1]


SWEEP = ["--env", "maze", "--agents", "2", "--instances", "6", "--vertices", "200", "--time-limit", "10"]
SWEEP += ["--planners", "pp", "--quiet", "--no-speed-probe", "--workers", "1"]


def test_a_resumed_sweep_keeps_every_intact_run_and_readers_refuse_damage(tmp_path, capsys):
    out = tmp_path / "s"
    assert sweep.main(SWEEP + ["--out", str(out)]) == 0
    before = {r["k"]: r for r in load_runs(str(out))[1]}
    assert len(before) == 6
    _zero_in_member(out / "runs.jsonl.gz", 1)
    lost = next(k for k in range(6) if k not in {r["k"] for r in RunFile(str(out)).read()[0]})
    # readers: one line, exit 2, naming the damage; --skip-damaged reads the five intact runs
    capsys.readouterr()
    assert recheck.main([str(out)]) == 2
    err = capsys.readouterr().err
    assert "gzip member 2" in err and "--skip-damaged" in err and len(err.strip().splitlines()) == 1
    assert figures.main([str(out)]) == 2
    assert compare.main(["--run", str(out), "pp", "--run", str(out), "pp"]) == 2
    assert recheck.main([str(out), "--skip-damaged"]) == 0
    with pytest.raises(InputError, match="damaged"):
        load_runs(str(out))
    assert len(load_runs(str(out), skip_damaged=True)[1]) == 5
    # resume: the five intact runs kept as they were, only the lost one run again
    assert sweep.main(SWEEP + ["--out", str(out), "--resume"]) == 0
    after = {r["k"]: r for r in load_runs(str(out))[1]}
    assert sorted(after) == list(range(6))
    for k in range(6):
        if k != lost:
            assert after[k] == before[k]
    assert after[lost]["flowtime"] == before[lost]["flowtime"]
    assert os.path.exists(out / "runs.jsonl.gz.damaged-1")
    assert recheck.main([str(out)]) == 0


def test_an_output_never_overwrites_an_input(tmp_path, capsys):
    """``solve --instance i.json --out i.json`` (or a link to it, or a picture over it) is refused
    before any work, one line and exit 2, the input left as it was; the same for the other
    commands' outputs against their inputs."""
    from experiments import grid, instances, solve

    inst = tmp_path / "i.json"
    assert instances.main(["--env", "maze", "--agents", "3", "--seed", "0", "--out", str(inst)]) == 0
    before = inst.read_bytes()
    (tmp_path / "link.json").symlink_to(inst)
    for argv in (
        ["--out", str(inst)],
        ["--out", str(tmp_path / "link.json")],
        ["--out", str(tmp_path / "." / "i.json")],
    ):
        capsys.readouterr()
        assert solve.main(["--instance", str(inst), "--planner", "pp", *argv]) == 2
        err = capsys.readouterr().err
        assert "is also the input --instance" in err and len(err.strip().splitlines()) == 1
        assert inst.read_bytes() == before
    # a comparison grid over one of its own inputs
    cmp_file = tmp_path / "c.json"
    cmp_file.write_text("{}")
    assert grid.main([str(cmp_file), "--json", str(cmp_file)]) == 2
    assert cmp_file.read_text() == "{}"
    # a sweep folder that holds a checkpoint it reads
    out = tmp_path / "s"
    ck = out / "ck"
    ck.mkdir(parents=True)
    (ck / "marker").write_text("x")
    assert sweep.main(SWEEP + ["--out", str(out), "--checkpoint", str(ck)]) == 2
    assert "holds the input --checkpoint" in capsys.readouterr().err
    assert sorted(os.listdir(out)) == ["ck"]


HOLD = """
from experiments.cli import lock_output
lock_output({folder!r})
print("held", flush=True)
import time
time.sleep(120)
"""


def test_one_writer_per_output_folder(tmp_path, capsys):
    """A second writer of a folder is refused before it writes anything, naming the holder; the
    lock goes with the holder however it ends (here: killed)."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "s"
    assert sweep.main(SWEEP + ["--out", str(out)]) == 0
    runs_before = (out / "runs.jsonl.gz").read_bytes()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD.format(folder=str(out))],
        cwd=root,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        more = SWEEP[: SWEEP.index("6")] + ["12"] + SWEEP[SWEEP.index("6") + 1 :]
        capsys.readouterr()
        assert sweep.main(more + ["--out", str(out), "--resume"]) == 2
        err = capsys.readouterr().err
        assert f"being written by process {holder.pid}" in err and len(err.strip().splitlines()) == 1
        assert (out / "runs.jsonl.gz").read_bytes() == runs_before  # nothing written
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    time.sleep(0.1)
    assert sweep.main(more + ["--out", str(out), "--resume"]) == 0  # the lock died with its holder
    assert len(load_runs(str(out))[1]) == 12


def test_label_resume_refuses_changed_settings_as_the_others_do(tmp_path, capsys):
    from experiments import conflict_ranker

    out = tmp_path / "labels"
    args = ["label", "--env", "maze", "--agents", "3", "4", "--instances", "2", "--nodes", "2"]
    args += ["--node-limit", "30", "--vertices", "200", "--quiet", "--out", str(out)]
    assert conflict_ranker.main(args) == 0
    shrink = [x if x != "2" or i != args.index("--instances") + 1 else "1" for i, x in enumerate(args)]
    assert conflict_ranker.main(shrink + ["--resume"]) == 2
    assert "instances 2 -> 1 (may grow, not shrink)" in capsys.readouterr().err
    drop = [x for i, x in enumerate(args) if not (x == "4" and i == args.index("--agents") + 2)]
    assert conflict_ranker.main(drop + ["--resume"]) == 2
    assert "missing agents 4" in capsys.readouterr().err
    assert conflict_ranker.main(args + ["--resume", "--seed", "5"]) == 2
    assert "seed 0 -> 5" in capsys.readouterr().err


@pytest.mark.slow  # trains a tiny model (JAX compiles)
def test_a_damaged_checkpoint_shard_is_one_line_three_ways(tmp_path, capsys):
    import shutil

    from helpers import tiny_checkpoint

    from experiments import solve
    from jgt.heuristic import load_heuristic
    from jgt.model import ModelConfig

    good = tiny_checkpoint(tmp_path / "good", ModelConfig(d_model=16, mp_layers=1, encoder_layers=1, arch="linear"))
    for how in ("deleted", "truncated", "zeroed"):
        ck = tmp_path / how
        shutil.copytree(good, ck)
        shards = sorted(p for p in ck.rglob("*") if p.is_file() and p.parent.name == "d")
        assert shards, list(ck.rglob("*"))
        for shard in shards:
            if how == "deleted":
                shard.unlink()
            elif how == "truncated":
                shard.write_bytes(shard.read_bytes()[: len(shard.read_bytes()) // 2])
            else:
                shard.write_bytes(bytes(len(shard.read_bytes())))
        with pytest.raises(InputError, match="checkpoint"):
            load_heuristic(str(ck))
        capsys.readouterr()
        argv = ["--env", "maze", "--agents", "3", "--planner", "gt", "--checkpoint", str(ck)]
        assert solve.main(argv) == 2, how
        err = capsys.readouterr().err
        assert err.startswith("error: checkpoint:") and len(err.strip().splitlines()) == 1, (how, err)
    with pytest.raises(InputError, match="checkpoint"):
        load_heuristic(None)


LIBRARY_DOOR = [
    (dict(time_limit="5"), "time_limit"),
    (dict(w="1.1"), "w"),
    (dict(w=True), "w"),
    (dict(w=float("nan")), "w"),
    (dict(node_limit="10"), "node_limit"),
    (dict(node_limit=1.5), "node_limit"),
    (dict(node_limit=True), "node_limit"),
    (dict(seed=1.5), "seed"),
    (dict(seed=-1), "seed"),
    (dict(heuristic=object()), "heuristic"),
    (dict(record_tree="yes"), "record_tree"),
]


@pytest.mark.parametrize("kw,field", LIBRARY_DOOR, ids=[f"{f}-{n}" for n, (_, f) in enumerate(LIBRARY_DOOR)])
def test_the_library_door_checks_types(kw, field):
    from search.instance import random_instance
    from search.planners import plan

    inst = random_instance("maze", 3, 0, num_vertices=200)
    planner = "focal" if "w" in kw or "heuristic" in kw else "cbs"
    with pytest.raises(InputError) as e:
        plan(inst, planner, **kw)
    assert e.value.field == field


class FewKeys:
    name = "few-keys"

    def warm_up(self, instance):
        pass

    def reset(self, instance, rng):
        pass

    def score(self, candidates):
        return [(0,)] * (len(candidates) - 1)


def test_a_psi_that_scores_too_few_candidates_is_named():
    from search.instance import random_instance
    from search.planners import plan

    inst = random_instance("maze", 6, 2, num_vertices=200)
    with pytest.raises(InputError, match="few-keys.score gave 0 keys for 1 candidates"):
        plan(inst, "focal", heuristic=FewKeys())


@pytest.mark.parametrize(
    "args,field",
    [
        (("maze", 2.5, 0), "num_agents"),
        (("maze", 3, -1), "seed"),
        ((3, 3, 0), "env"),
        (("maze", True, 0), "num_agents"),
    ],
)
def test_random_instance_checks_types(args, field):
    from search.instance import random_instance

    with pytest.raises(InputError) as e:
        random_instance(*args)
    assert e.value.field == field


def test_loaders_take_path_like_and_refuse_other_types(tmp_path):
    import pathlib

    from experiments import instances
    from search.formats import load_any

    out = tmp_path / "i.json"
    assert instances.main(["--env", "maze", "--agents", "3", "--seed", "0", "--out", str(out)]) == 0
    assert load_any(pathlib.Path(out)).num_agents == 3
    with pytest.raises(InputError, match="path"):
        load_any(3)


@pytest.mark.parametrize(
    "cmd,argv",
    [
        (
            "sweep",
            ["--env", "maze", "--agents", "2", "--instances", "10000000000", "--planners", "pp", "--out", "{d}/s"],
        ),
        ("generate_data", ["--env", "maze", "--agents", "2", "3", "--instances", "1e11", "--out", "{d}/g"]),
        ("instances", ["--env", "maze", "--agents", "2", "--count", "1000000000000", "--out-dir", "{d}/i"]),
        ("solve", ["--env", "maze", "--agents", "2", "--node-limit", "10000000000000"]),
    ],
)
def test_counts_have_ceilings_checked_before_any_work(cmd, argv, tmp_path, capsys):
    import importlib

    mod = importlib.import_module(f"experiments.{cmd}")
    argv = [a.format(d=tmp_path) for a in argv]
    with pytest.raises(SystemExit) as e:
        mod.main(argv)
    assert e.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert os.listdir(tmp_path) == []  # nothing written


MAP = "type octile\nheight 2\nwidth 3\nmap\n...\n...\n"
SCEN = "version 1\n0\tt.map\t3\t2\t0\t0\t2\t1\t3.0\n"


@pytest.mark.parametrize(
    "map_text,scen_text,needle",
    [
        (MAP.replace("...\n...\n", "....\n...\n"), SCEN, "wider than the declared width"),
        (MAP + "...\n", SCEN, "more rows than the declared height"),
        (MAP, SCEN.replace("t.map", "other.map"), "a scenario of map 'other.map'"),
        (MAP, SCEN.replace("\t3\t2\t", "\t4\t2\t"), "a scenario of a 4 x 2 map"),
    ],
)
def test_movingai_files_that_disagree_are_refused(tmp_path, map_text, scen_text, needle):
    from search.formats import load_movingai

    (tmp_path / "t.map").write_text(map_text)
    (tmp_path / "t.scen").write_text(scen_text)
    with pytest.raises(InputError, match=needle):
        load_movingai(str(tmp_path / "t.map"), str(tmp_path / "t.scen"), 1)


@pytest.mark.parametrize("key", ["undirected", "allow_wait_actions"])
def test_yaml_strings_where_booleans_belong_are_refused(tmp_path, key):
    from search.formats import load_lmrp_yaml

    doc = f"roadmap:\n  {key}: 'no'\n  edges: [[a, b]]\nagents:\n  - {{name: r, start: a, goal: b}}\n"
    (tmp_path / "r.yaml").write_text(doc)
    with pytest.raises(InputError, match=f"roadmap.{key}"):
        load_lmrp_yaml(str(tmp_path / "r.yaml"))


@pytest.mark.parametrize(
    "change,needle",
    [
        ({"env": "mars"}, "env 'mars'"),
        ({"time_limit": float("nan")}, "time_limit"),
        ({"time_limit": "60"}, "time_limit"),
        ({"agents": [2, "3"]}, "agents"),
        ({"agents": 2}, "agents"),
        ({"planners": "pp"}, "planners"),
        ({"instances": 0}, "instances"),
    ],
)
def test_a_hand_edited_sweep_configuration_is_checked(tmp_path, change, needle, capsys):
    out = tmp_path / "s"
    assert sweep.main(SWEEP + ["--out", str(out)]) == 0
    cfg = json.loads((out / "sweep.json").read_text())
    cfg.update(change)
    (out / "sweep.json").write_text(json.dumps(cfg))
    capsys.readouterr()
    for cmd in (figures.main, recheck.main):
        assert cmd([str(out)]) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1


def test_a_failed_unpack_leaves_nothing_in_the_cache(tmp_path, monkeypatch):
    from jgt.pretrained import unpacked

    monkeypatch.setenv("JGT_CACHE", str(tmp_path / "cache"))
    bad = tmp_path / "m.tar.gz"
    bad.write_bytes(b"\x1f\x8b\x08" + bytes(40))
    with pytest.raises(InputError, match="not a readable checkpoint archive"):
        unpacked(str(bad))
    left = list((tmp_path / "cache" / "checkpoints").iterdir())
    assert left == []


def test_a_picture_that_fails_to_write_leaves_no_partial_file(tmp_path, monkeypatch):
    from search import plotting
    from search.instance import random_instance
    from search.pp import prioritized_planning

    inst = random_instance("maze", 2, 0, num_vertices=100)
    paths = prioritized_planning(inst).paths
    target = tmp_path / "r.gif"

    def full_disk(tmp):
        with open(tmp, "wb") as f:
            f.write(b"GIF89a partial")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError) as e:
        plotting.save_atomic(str(target), full_disk)
    assert e.value.filename == str(target) and "No space left" in str(e.value)
    assert list(tmp_path.iterdir()) == []
    plotting.animate_solution(inst, paths, str(target))
    assert target.read_bytes().startswith(b"GIF8") and [p.name for p in tmp_path.iterdir()] == ["r.gif"]


def _anything():
    from hypothesis import strategies as st

    return st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-5, 5),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=4),
        st.lists(st.integers(), max_size=2),
        st.dictionaries(st.text(max_size=2), st.integers(), max_size=1),
    )


def test_plan_takes_any_argument_types_without_a_traceback():
    """For every planner and any value of each argument, ``plan`` either solves or raises
    InputError naming the field: never TypeError, AttributeError or IndexError."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from search.instance import random_instance
    from search.planners import plan
    from search.registry import PLANNERS

    inst = random_instance("maze", 2, 1, num_vertices=100)
    fields = ("w", "heuristic", "time_limit", "node_limit", "seed", "record_tree", "options")

    @settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
    @given(st.sampled_from(sorted(PLANNERS)), st.sampled_from(fields), _anything())
    def check(planner, field, value):
        kw = {field: value}
        if field == "time_limit" and value is not None:
            kw["node_limit"] = 50  # a huge time limit: the node limit ends the run
        try:
            r = plan(inst, planner, **kw)
        except InputError as exc:
            assert exc.field, exc
        else:
            assert r.status in ("solved", "node_limit", "timeout", "failed")

    check()


def test_random_instance_and_loaders_take_any_argument_types_without_a_traceback():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from search.formats import load_any
    from search.instance import random_instance

    @settings(max_examples=80, deadline=None, derandomize=True)
    @given(st.sampled_from(["env", "num_agents", "seed", "num_vertices", "conflict_model"]), _anything())
    def check(field, value):
        kw = {"env": "maze", "num_agents": 2, "seed": 0, "num_vertices": 60, field: value}
        try:
            random_instance(**kw)
        except InputError as exc:
            assert exc.field
        try:
            load_any(value)
        except InputError:
            pass

    check()
    for name in ("tests", ".", "", "no\x00such"):  # a folder, the empty name, a NUL byte
        with pytest.raises(InputError):
            load_any(name)


@pytest.mark.parametrize(
    "paths,needle",
    [
        ("ab", "got a str"),
        (3, "got a int"),
        (None, "got None"),
        ([["a"], [1]], "whole number"),
        ([[1.5], [1]], "float"),
    ],
)
def test_the_validator_reports_paths_of_the_wrong_type(paths, needle):
    from search.instance import random_instance
    from search.validate import validate

    rep = validate(random_instance("maze", 2, 0, num_vertices=100), paths)
    assert not rep.ok and needle in rep.errors[0]
    with pytest.raises(InputError, match="instance"):
        validate("not an instance", [[0], [1]])
