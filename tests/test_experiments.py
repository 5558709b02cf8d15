"""Sweeps and figures: records, resume, optimality across planners, summaries, bad input."""

import gzip
import json
import os

import numpy as np
import pytest

from experiments import figures, sweep
from experiments.runs import RunFile, instance_recipe, load_runs
from jgt.model import ModelConfig

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CFG = ModelConfig(d_model=16, mp_layers=1, encoder_layers=1)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    from helpers import tiny_checkpoint

    return tiny_checkpoint(tmp_path_factory.mktemp("ck") / "model", CFG)


def _args(out, ck, *extra):
    return [
        "--env",
        "maze",
        "--agents",
        "2",
        "3",
        "--instances",
        "2",
        "--vertices",
        "200",
        "--time-limit",
        "10",
        "--planners",
        "cbs",
        "ecbs@1.1",
        "depth-random@inf",
        "gt@1.05",
        "--checkpoint",
        ck,
        "--warm-steps",
        "32",
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]


@pytest.fixture(scope="module")
def swept(tmp_path_factory, checkpoint):
    """One small sweep shared by the tests (each copies it before changing anything)."""
    out = tmp_path_factory.mktemp("swept") / "sweep"
    assert sweep.main(_args(out, checkpoint)) == 0
    return out


@pytest.mark.slow
def test_sweep_records_summary_resume_and_figures(tmp_path, checkpoint, swept):
    import shutil

    out = tmp_path / "sweep"
    shutil.copytree(swept, out)
    runs = {(r["spec"], r["agents"], r["k"]): r for r in load_runs(str(out))[1]}
    assert len(runs) == 4 * 2 * 2
    for (spec, m, k), r in runs.items():
        ref = runs[("cbs", m, k)]
        assert r["status"] in ("solved", "timeout")
        if r["status"] == "solved" and ref["status"] == "solved":
            assert r["flowtime"] >= ref["flowtime"]  # CBS is optimal
            if spec == "ecbs@1.1":
                assert r["flowtime"] <= 1.1 * ref["flowtime"]
            if spec == "gt@1.05":
                assert r["flowtime"] <= 1.05 * ref["flowtime"]
    s = json.loads((out / "summary.json").read_text())
    for spec, rows in s["table"].items():
        for m, row in rows.items():
            rs = [r for (sp, mm, _), r in runs.items() if sp == spec and mm == int(m)]
            assert row["success_rate"] == sum(r["status"] == "solved" for r in rs) / len(rs)
            curve = list(row["success_by_limit"].values())
            assert curve == sorted(curve) and curve[-1] == row["success_rate"]
            co = [
                r["flowtime"] / runs[("cbs", int(m), r["k"])]["flowtime"]
                for r in rs
                if r["status"] == "solved" and runs[("cbs", int(m), r["k"])]["status"] == "solved"
            ]
            if spec != "cbs" and co:
                assert row["flowtime_ratio_to_cbs"] == pytest.approx(np.mean(co)) and row["bound_violations"] == 0
    assert s["bound_violations"] == 0 and s["not_run"] == {}
    assert s["cpu_hours"]["search"] == pytest.approx(sum(r["time_s"] for r in runs.values()) / 3600)
    # every run records the options it ran with: plain cbs is the strongest preset
    assert all(r["options"]["preset"] == "strongest" for (spec, _, _), r in runs.items() if spec == "cbs")
    assert all(r["options"] is None for (spec, _, _), r in runs.items() if spec == "orca")
    # an interrupted sweep: one run lost, the last write torn; --resume redoes only that one
    before = runs[("ecbs@1.1", 3, 1)]
    kept = runs[("cbs", 2, 0)]
    _edit_runs(out, lambda rs: [r for r in rs if (r["spec"], r["agents"], r["k"]) != ("ecbs@1.1", 3, 1)])
    with open(out / "runs.jsonl.gz", "ab") as f:
        f.write(gzip.compress(b'{"spec": "cbs", "agents": 2, "k": 0, "status": "sol')[:-9])
    assert sweep.main(_args(out, checkpoint, "--resume")) == 0
    again = {(r["spec"], r["agents"], r["k"]): r for r in load_runs(str(out))[1]}
    assert len(again) == len(runs)
    new = again[("ecbs@1.1", 3, 1)]
    assert (new["status"], new["flowtime"], new["instance_seed"]) == (
        before["status"],
        before["flowtime"],
        before["instance_seed"],
    )
    assert again[("cbs", 2, 0)] == kept
    # one speed probe per invocation, kept on --resume: the same fixed work each time
    probes = json.loads((out / "sweep.json").read_text())["speed_probes"]
    assert len(probes) == 2 and probes[0]["nodes"] == probes[1]["nodes"] >= sweep.PROBE["node_limit"]
    assert all(p["seconds"] > 0 for p in probes)
    assert sweep.main(_args(out, checkpoint, "--resume", "--no-speed-probe")) == 0
    assert json.loads((out / "sweep.json").read_text())["speed_probes"] == probes
    assert figures.main([str(out)]) == 0
    assert "speed probe (fixed CBS work, best of 3)" in (out / "table.md").read_text()
    for name in ("overall.png", "runtime.png", "profile.png"):
        assert (out / name).stat().st_size > 1000


@pytest.mark.slow
def test_sequential_design_runs_more_instances_only_where_the_first_pass_is_mixed(tmp_path, checkpoint, swept):
    import shutil

    out = tmp_path / "sweep"
    shutil.copytree(swept, out)
    status = {(r["spec"], r["agents"], r["k"]): r["status"] for r in load_runs(str(out))[1]}
    # make one point mixed: the first pass of CBS at 3 agents becomes solved + timed out
    flipped = "solved" if status[("cbs", 3, 1)] != "solved" else "timeout"

    def flip(rs):
        return [{**r, "status": flipped} if (r["spec"], r["agents"], r["k"]) == ("cbs", 3, 1) else r for r in rs]

    _edit_runs(out, flip)
    status[("cbs", 3, 1)] = flipped
    args = _args(out, checkpoint, "--resume", "--first-pass", "2")
    args[args.index("--instances") + 1] = "3"
    assert sweep.main(args) == 0
    cfg = json.loads((out / "sweep.json").read_text())
    for spec in ("cbs", "ecbs@1.1", "depth-random@inf", "gt@1.05"):
        for m in (2, 3):
            mixed = len({status[(spec, m, 0)] == "solved", status[(spec, m, 1)] == "solved"}) == 2
            ran = (spec, m, 2) in {(r["spec"], r["agents"], r["k"]) for r in load_runs(str(out))[1]}
            assert ran == mixed, (spec, m)
            assert (m in cfg["settled"].get(spec, [])) == (not mixed)
    assert figures.main([str(out)]) == 0
    assert "2 runs only at" in (out / "table.md").read_text()
    # the first pass alone: two runs at every point, in OUT/first-2/
    assert figures.main([str(out), "--first", "2"]) == 0
    first = json.loads((out / "first-2" / "summary.json").read_text())
    assert {row["runs"] for rows in first["table"].values() for row in rows.values()} == {2}
    assert json.loads((out / "summary.json").read_text())["table"]["cbs"]["3"]["runs"] == 3
    assert (out / "first-2" / "overall.png").stat().st_size > 1000


def test_one_invocation_with_a_first_pass_runs_past_it_only_where_it_is_mixed(tmp_path):
    """From an empty folder: the first pass runs, and its runs decide the rest in the same
    invocation. With N0 = 1 every point is settled (one run is all solved or all failed), so
    nothing past the first instance runs."""
    out = tmp_path / "sweep"
    args = ["--env", "maze", "--agents", "2", "3", "--instances", "3", "--vertices", "200"]
    args += ["--time-limit", "10", "--planners", "cbs", "--out", str(out), "--quiet", "--no-speed-probe"]
    assert sweep.main([*args, "--first-pass", "1"]) == 0
    assert sorted((r["agents"], r["k"]) for r in load_runs(str(out))[1]) == [(2, 0), (3, 0)]
    assert json.loads((out / "sweep.json").read_text())["settled"] == {"cbs": [2, 3]}


@pytest.mark.slow
def test_recheck_revalidates_runs_from_the_files_alone(tmp_path, swept, capsys):
    import shutil

    from experiments import recheck

    out = tmp_path / "sweep"
    shutil.copytree(swept, out)
    runs = load_runs(str(out))[1]
    solved = [r for r in runs if r["status"] == "solved"]
    assert solved and all(len(r["paths"]) == r["agents"] for r in solved)
    res = recheck.recheck(str(out))
    assert res == {"checked": len(solved), "without_paths": 0, "failures": []}
    assert recheck.main([str(out)]) == 0
    # a solved run: teleport an agent (skip a step of its path); another claims a lower flowtime
    first = {}
    for r in runs:
        if r["spec"] in ("depth-random@inf", "ecbs@1.1") and r.get("paths") and r["spec"] not in first:
            first[r["spec"]] = (r["agents"], r["k"])

    def tamper(rs):
        out_ = []
        for r in rs:
            key = (r["agents"], r["k"])
            if r["spec"] == "depth-random@inf" and key == first["depth-random@inf"]:
                r = json.loads(json.dumps(r))
                longest = max(range(len(r["paths"])), key=lambda i: len(r["paths"][i]))
                assert len(r["paths"][longest]) >= 3
                del r["paths"][longest][1]
            elif r["spec"] == "ecbs@1.1" and key == first["ecbs@1.1"]:
                r = {**r, "flowtime": r["flowtime"] - 1}
            elif (r["spec"], *key) == ("cbs", 2, 0):  # and one run from before runs kept paths
                r = {k: v for k, v in r.items() if k not in ("paths", "instance")}
            out_.append(r)
        return out_

    _edit_runs(out, tamper)
    capsys.readouterr()
    assert recheck.main([str(out)]) == 1
    text = capsys.readouterr().out
    assert "2 failed" in text and "1 written without paths" in text
    assert "depth-random@inf" in text and "recorded flowtime" in text
    assert recheck.main([str(tmp_path / "nothing")]) == 2


@pytest.mark.slow  # pays the module's trained checkpoint
@pytest.mark.parametrize(
    "change, needle",
    [
        (["--planners", "nosuch"], "unknown planner"),
        (["--planners", "cbs@1.1"], "takes no bound"),
        (["--planners", "gt:other@inf"], "no --checkpoint named"),
        (["--planners", "ecbs@0.5"], "bound"),
    ],
)
def test_sweep_bad_specs_exit_2(tmp_path, checkpoint, change, needle, capsys):
    args = _args(tmp_path / "o", checkpoint)
    i = args.index("--planners")
    args = args[:i] + change + args[i + 5 :]
    assert sweep.main(args) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_sweep_refuses_a_non_empty_directory_and_bad_checkpoints(tmp_path, checkpoint, capsys):
    out = tmp_path / "full"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert sweep.main(_args(out, checkpoint)) == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "mine"
    bad = tmp_path / "bad"
    bad.mkdir()
    assert sweep.main(_args(tmp_path / "o2", str(bad))) == 2
    assert "checkpoint" in capsys.readouterr().err
    assert figures.main([str(tmp_path)]) == 2


def test_sweep_names_checkpoints_without_machine_paths(tmp_path, capsys):
    """Shipped models by name; others relative to the root of the checkout that holds them (a
    worktree's ``.git`` is a file); outside any checkout, the folder's name and a warning."""
    from jgt.pretrained import resolve

    assert sweep.portable(resolve("maze")) == "maze"
    clone, tree = tmp_path / "clone", tmp_path / "tree"
    (clone / ".git").mkdir(parents=True)
    tree.mkdir()
    (tree / ".git").write_text("gitdir: elsewhere\n")
    for root in (clone, tree):
        ck = root / "experiments" / "results" / "ck"
        ck.mkdir(parents=True)
        assert sweep.portable(str(ck)) == os.path.join("experiments", "results", "ck")
    loose = tmp_path / "loose" / "ck"
    loose.mkdir(parents=True)
    if sweep.repository_root(str(loose)) is None:  # tmp_path may itself lie inside a checkout
        assert sweep.portable(str(loose)) == "ck"
        assert "outside any repository" in capsys.readouterr().err


def test_sigterm_stops_a_parallel_run_and_its_workers():
    """SIGTERM (as Ctrl-C) during ``map_tasks``: the finished results were yielded, the pending
    tasks cancelled, the running workers terminated (not left to finish their 60 s tasks)."""
    import multiprocessing
    import signal
    import threading

    from helpers import sleep_and_return

    from experiments.runner import Interrupted, map_tasks

    before = {p.pid for p in multiprocessing.active_children()}  # other tests' processes, if any
    got = []
    workers = []
    with pytest.raises(Interrupted):
        for r in map_tasks(sleep_and_return, [0.0, 0.0] + [60.0] * 4, workers=2, progress=False):
            got.append(r)
            if len(got) == 2:
                workers = [p.pid for p in multiprocessing.active_children() if p.pid not in before]
                threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGTERM)).start()
    assert got == [0.0, 0.0] and len(workers) == 2
    assert [pid for pid in workers if _running(pid)] == []


def test_sigterm_swallowed_where_it_landed_still_stops_the_run():
    """The SIGTERM handler's exception can land where exceptions are swallowed (a GC callback):
    the run stops anyway, in-process after the task then running, and with a pool at once
    (not after the 60 s tasks still running)."""
    import multiprocessing
    import signal

    from helpers import sleep_and_return, swallow_own_sigterm

    from experiments.runner import Interrupted, map_tasks

    old = signal.getsignal(signal.SIGTERM)
    got = []
    with pytest.raises(Interrupted, match="SIGTERM"):
        for r in map_tasks(swallow_own_sigterm, [1, 2, 3], workers=1, progress=False):
            got.append(r)
    assert got == [1]
    assert signal.getsignal(signal.SIGTERM) is old  # the caller's handler is back

    before = {p.pid for p in multiprocessing.active_children()}
    got, workers = [], []
    with pytest.raises(Interrupted, match="SIGTERM"):
        for r in map_tasks(sleep_and_return, [0.0, 0.0] + [60.0] * 4, workers=2, progress=False):
            got.append(r)
            if len(got) == 2:
                workers = [p.pid for p in multiprocessing.active_children() if p.pid not in before]
                swallow_own_sigterm(None)  # the consumer's code swallows it this time
    assert got == [0.0, 0.0] and len(workers) == 2
    assert [pid for pid in workers if _running(pid)] == []


def _running(pid: int) -> bool:
    """The process exists and is not a zombie (ask the OS: the pool's thread may have reaped it)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
    except OSError:
        return True


def test_wilson_interval_known_values():
    from experiments.runs import wilson

    lo, hi = wilson(5, 10)
    assert abs(lo - 0.2366) < 1e-4 and abs(hi - 0.7634) < 1e-4
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and abs(hi - 0.2775) < 1e-4
    lo, hi = wilson(30, 30)
    assert abs(lo - 0.8865) < 1e-4 and hi == 1.0
    # the ends are exact at every n (an error bar of -1e-16 makes matplotlib refuse the figure)
    assert all(wilson(n, n)[1] == 1.0 and wilson(0, n)[0] == 0.0 for n in range(1, 200))


def _record(spec, m, k, status, t=1.0, **extra):
    return {"spec": spec, "agents": m, "k": k, "status": status, "time_s": t, "flowtime": None, "stats": {}, **extra}


def _write_runs(root, spec, m, outcomes):
    """Run records of ``spec`` at ``m`` agents: one per (status, time) in ``outcomes``, k = 0, 1, ..."""
    RunFile(str(root)).append([_record(spec, m, k, status, t) for k, (status, t) in enumerate(outcomes)])


def _edit_runs(out, fn):
    """Rewrite a sweep's packed runs with ``fn(list of records)``."""
    runs, _ = RunFile(str(out)).read()
    RunFile(str(out)).write_all(fn(runs))


def test_third_stage_picks_the_two_best_planners_where_their_intervals_overlap(tmp_path):
    """Ranked by successes (settled planners by their n0 runs, mixed ones by n1), then by median
    time; chosen only where the two intervals overlap and one is mixed; pending until every
    planner's runs below n1 are on disk."""
    S, T = "solved", "timeout"
    planners = [{"spec": s} for s in ("a", "b", "c", "d")]
    # 4 agents: a 3/4 fast, b 3/4 slow, c 2/4, d settled 0/2: the two best are a, then b
    _write_runs(tmp_path, "a", 4, [(S, 1.0), (T, 60.0), (S, 1.0), (S, 2.0)])
    _write_runs(tmp_path, "b", 4, [(S, 5.0), (T, 60.0), (S, 6.0), (S, 7.0)])
    _write_runs(tmp_path, "c", 4, [(S, 1.0), (T, 60.0), (T, 60.0), (S, 1.0)])
    _write_runs(tmp_path, "d", 4, [(T, 60.0), (T, 60.0)])
    # 6 agents: a and b settled solved (2/2), c mixed 1/4: a and b lead but both are settled
    for spec in "ab":
        _write_runs(tmp_path, spec, 6, [(S, 1.0), (S, 1.0)])
    _write_runs(tmp_path, "c", 6, [(S, 1.0), (T, 60.0), (T, 60.0), (T, 60.0)])
    _write_runs(tmp_path, "d", 6, [(T, 60.0), (T, 60.0)])
    # 8 agents: a settled 2/2 and c mixed 1/4 lead; b and d settled unsolved
    _write_runs(tmp_path, "a", 8, [(S, 1.0), (S, 1.0)])
    _write_runs(tmp_path, "c", 8, [(T, 60.0), (S, 1.0), (T, 60.0), (T, 60.0)])
    for spec in "bd":
        _write_runs(tmp_path, spec, 8, [(T, 60.0), (T, 60.0)])
    # 10 agents: c's third run missing: pending
    for spec in "abd":
        _write_runs(tmp_path, spec, 10, [(S, 1.0), (S, 1.0)])
    _write_runs(tmp_path, "c", 10, [(S, 1.0), (T, 60.0)])
    chosen, pending = sweep.leaders(str(tmp_path), planners, [4, 6, 8, 10], 2, 4, {})
    # wilson(2, 2) = (0.34, 1) and wilson(1, 4) = (0.05, 0.70) overlap at 8 agents
    assert chosen == {4: ["a", "b"], 8: ["a", "c"]} and pending == [10]
    # a planner not run at a count takes no part there
    chosen, pending = sweep.leaders(str(tmp_path), planners, [4, 10], 2, 4, {"a": [4], "c": [10]})
    assert chosen == {4: ["b", "c"]} and pending == []
    # intervals apart: a settled 2/2 against c 0 of 4 solved past its first pass (1/2 there)
    _write_runs(tmp_path, "b", 12, [(T, 60.0), (T, 60.0)])
    _write_runs(tmp_path, "d", 12, [(T, 60.0), (T, 60.0)])
    _write_runs(tmp_path, "c", 12, [(S, 1.0), (T, 60.0), (T, 60.0), (T, 60.0)] + [(T, 60.0)] * 16)
    _write_runs(tmp_path, "a", 12, [(S, 1.0)] * 2)
    assert sweep.leaders(str(tmp_path), planners, [12], 2, 20, {})[0] == {}


def test_sweep_estimates_cpu_hours_from_the_runs_on_disk(tmp_path):
    _write_runs(tmp_path, "a", 4, [("solved", 30.0), ("timeout", 60.0)])
    tasks = [{"planner": {"spec": s}, "agents": m, "k": k} for s, m, k in (("a", 4, 2), ("a", 4, 3), ("b", 4, 0))]
    # two runs of a at its mean, 45 s; b has none: the 60 s limit
    assert sweep.estimate_hours(str(tmp_path), tasks, 60.0) == pytest.approx((45 + 45 + 60) / 3600)


@pytest.mark.slow
def test_third_stage_runs_the_last_instances_only_for_the_leaders(tmp_path, checkpoint, swept):
    import shutil

    out = tmp_path / "sweep"
    shutil.copytree(swept, out)
    # at 3 agents: CBS and ECBS mixed in the first pass (k = 1 lost), the two others 0 of 2
    lost = {
        ("cbs", 1),
        ("ecbs@1.1", 1),
        ("depth-random@inf", 0),
        ("depth-random@inf", 1),
        ("gt@1.05", 0),
        ("gt@1.05", 1),
    }

    def time_out(rs):
        out_ = []
        for r in rs:
            if r["agents"] == 3 and (r["spec"], r["k"]) in lost:
                r = {**{key: v for key, v in r.items() if key != "paths"}, "status": "timeout", "flowtime": None}
                r["makespan"] = None
            out_.append(r)
        return out_

    _edit_runs(out, time_out)
    args = _args(out, checkpoint, "--resume", "--first-pass", "2", "--second-pass", "3", "--no-speed-probe")
    args[args.index("--instances") + 1] = "4"

    def ran():
        return sorted((r["spec"], r["agents"], r["k"]) for r in load_runs(str(out))[1] if r["k"] >= 2)

    # one invocation runs the stages in turn: the second (the mixed points' next instance), then,
    # planned from what it left, the third (the two leaders at 3 agents, nobody else anything)
    assert sweep.main(args) == 0
    assert ran() == [("cbs", 3, 2), ("cbs", 3, 3), ("ecbs@1.1", 3, 2), ("ecbs@1.1", 3, 3)]
    assert sweep.main(args) == 0  # and a resumed one finds nothing left
    assert len(ran()) == 4
    cfg = json.loads((out / "sweep.json").read_text())
    assert sorted(cfg["leaders"]["3"]) == ["cbs", "ecbs@1.1"] and set(cfg["leaders"]) == {"3"}
    assert all(3 not in ms for s, ms in cfg["settled"].items() if s in ("cbs", "ecbs@1.1"))
    assert figures.main([str(out)]) == 0
    assert "the two best at 3 agents after 3 runs" in (out / "table.md").read_text()
    with pytest.raises(SystemExit):
        sweep.parse(
            [
                "--env",
                "maze",
                "--agents",
                "2",
                "--instances",
                "4",
                "--planners",
                "cbs",
                "--out",
                "x",
                "--first-pass",
                "2",
                "--second-pass",
                "4",
            ]
        )


def test_sweep_drops_a_planner_after_two_counts_with_no_success(tmp_path):
    """0 of n at two consecutive counts: larger counts are not run (nor anything above a dropped
    count); one success, or a count not yet complete, keeps it running."""
    n = 2
    outcomes = {"a": {2: "timeout", 4: "timeout", 6: None}, "b": {2: "timeout", 4: "solved", 6: "timeout"}}
    for spec, by_m in outcomes.items():
        for m, status in by_m.items():
            if status is not None:
                _write_runs(tmp_path, spec, m, [(status, 1.0)] * n)
    planners = [{"spec": "a"}, {"spec": "b"}]
    got = sweep.hopeless(str(tmp_path), planners, [2, 4, 6, 8, 10], n)
    assert got == {"a": [6, 8, 10], "b": []}
    # one of the two runs at 4 missing: the count is not complete, nothing is dropped
    _edit_runs(tmp_path, lambda rs: [r for r in rs if (r["spec"], r["agents"], r["k"]) != ("a", 4, 1)])
    assert sweep.hopeless(str(tmp_path), planners, [2, 4, 6, 8, 10], n)["a"] == []


def test_sweep_drops_a_planner_whose_first_pass_failed_at_two_counts(tmp_path):
    """With a first pass of n0, 0 of the first n0 at two consecutive counts drops the larger
    counts, though the later instances were never run there; a success among them keeps it."""
    for m in (2, 4):
        _write_runs(tmp_path, "a", m, [("timeout", 1.0)] * 3)
    planners = [{"spec": "a"}]
    assert sweep.hopeless(str(tmp_path), planners, [2, 4, 6, 8], 10, 3)["a"] == [6, 8]
    assert sweep.hopeless(str(tmp_path), planners, [2, 4, 6, 8], 10)["a"] == []
    RunFile(str(tmp_path)).append([_record("a", 4, 7, "solved")])
    assert sweep.hopeless(str(tmp_path), planners, [2, 4, 6, 8], 10, 3)["a"] == []


def test_mcnemar_exact_known_values():
    from experiments.runs import mcnemar_exact

    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(0, 3) == 0.25  # 2 x (1/2)^3
    assert abs(mcnemar_exact(1, 7) - 18 / 256) < 1e-12  # 2 x (1 + 8) / 2^8
    assert abs(mcnemar_exact(7, 1) - 18 / 256) < 1e-12
    assert mcnemar_exact(5, 5) == 1.0
    assert abs(mcnemar_exact(2, 10) - 2 * (1 + 12 + 66) / 4096) < 1e-12


def test_paired_difference_interval_has_its_closed_form_and_covers_at_its_level():
    from experiments.runs import paired_difference_interval

    z = 1.959964
    # no discordant pair: the score statistic is n d / sqrt(n d (1 - d)), so the ends are +-z^2 / (n + z^2)
    for n in (10, 100, 1000):
        lo, hi = paired_difference_interval(n, 0, 0)
        assert abs(hi - z * z / (n + z * z)) < 1e-9 and abs(lo + hi) < 1e-9
    # swapping A and B negates the interval; it holds the estimate; all discordant one way reaches 1
    lo, hi = paired_difference_interval(100, 2, 9)
    assert lo < 0.07 < hi and paired_difference_interval(100, 9, 2) == pytest.approx((-hi, -lo))
    assert paired_difference_interval(30, 0, 30)[1] == 1.0 and paired_difference_interval(30, 30, 0)[0] == -1.0
    with pytest.raises(ValueError):
        paired_difference_interval(10, 6, 6)
    # coverage: paired outcomes with P(only B) = 0.06, P(only A) = 0.02 (difference 0.04), n = 100
    rng = np.random.default_rng(0)
    draws = rng.multinomial(100, [0.06, 0.02, 0.92], size=2000)
    covered = [lo <= 0.04 <= hi for lo, hi in (paired_difference_interval(100, int(c), int(b)) for b, c, _ in draws)]
    assert 0.92 <= np.mean(covered) <= 0.975


def _fake_sweep(root, spec, outcomes, **cfg):
    """``outcomes``: {(agents, instance seed): (status, time)}; runs in the order given."""
    root.mkdir(parents=True)
    config = {"env": "box", "seed": 0, "vertices": 1000, "time_limit": 60.0, "planners": [spec], **cfg}
    config["agents"] = sorted({m for m, _ in outcomes})
    (root / "sweep.json").write_text(json.dumps(config))
    runs = []
    for k, ((m, s), (status, t)) in enumerate(outcomes.items()):
        run = {"spec": spec, "agents": m, "k": k, "instance_seed": s, "status": status, "time_s": t}
        run.update(flowtime=10 if status == "solved" else None, stats={"nodes_expanded": 1})
        runs.append(run)
    RunFile(str(root)).append(runs)
    return str(root)


def test_compare_pairs_runs_by_instance_across_sweeps(tmp_path, capsys):
    from experiments import compare

    a = _fake_sweep(
        tmp_path / "a",
        "x@inf",
        {(8, 1): ("solved", 2.0), (8, 2): ("timeout", 60.1), (8, 3): ("solved", 4.0), (10, 4): ("timeout", 60.0)},
    )
    # B in another order, one instance A never ran, one A ran that B did not
    b = _fake_sweep(
        tmp_path / "b",
        "y@inf",
        {(8, 3): ("solved", 1.0), (8, 2): ("solved", 30.0), (10, 4): ("solved", 5.0), (10, 9): ("solved", 1.0)},
    )
    r = compare.compare([(a, "x@inf"), (b, "y@inf")])
    (o,) = r["against"]
    assert o["by_agents"]["8"]["paired"] == 2 and o["by_agents"]["8"]["only"] == [0, 1]
    assert o["by_agents"]["8"]["solved"] == [1, 2]
    assert o["by_agents"]["8"]["median_time_s"] == [32.0, 15.5]  # (4, 60) and (1, 30)
    assert o["by_agents"]["8"]["median_time_ratio"] == 0.25 and o["by_agents"]["8"]["both_solved"] == 1
    assert o["pooled"]["paired"] == 3 and o["pooled"]["only"] == [0, 2] and o["pooled"]["mcnemar_p"] == 0.5
    assert compare.main(["--run", a, "x@inf", "--run", b, "y@inf"]) == 0
    text = capsys.readouterr().out
    assert "| y@inf | all | 3 | 1 (6-79%) | 3 (44-100%) | 0 / 2 | 0.500 | 1.000 |" in text and "no speed probe" in text
    assert r["tests"] == 2 and o["by_agents"]["8"]["mcnemar_p_bonferroni"] == 1.0  # 2 x 1.0, capped
    # probes 2x apart: the times are flagged as not comparable; within 25%: no note
    for root, sec in ((tmp_path / "a", 0.2), (tmp_path / "b", 0.4)):
        cfg = json.loads((root / "sweep.json").read_text())
        (root / "sweep.json").write_text(json.dumps({**cfg, "speed_probes": [{"seconds": sec, "nodes": 21}]}))
    assert "differ 2.0x" in compare.compare([(a, "x@inf"), (b, "y@inf")])["against"][0]["speed_note"]
    assert compare.compare([(a, "x@inf"), (a, "x@inf")])["against"][0]["speed_note"] is None
    # other instances (another time limit), a missing spec, a single run: one-line errors, exit 2
    c = _fake_sweep(tmp_path / "c", "y@inf", {(8, 3): ("solved", 1.0)}, time_limit=30.0)
    for argv, needle in (
        (["--run", a, "x@inf", "--run", c, "y@inf"], "time_limit differ"),
        (["--run", a, "x@inf", "--run", b, "z@inf"], "no runs of 'z@inf'"),
        (["--run", a, "x@inf"], "at least two"),
    ):
        assert compare.main(argv) == 2
        assert needle in capsys.readouterr().err


def test_compare_counts_bound_violations_cost_differences_and_learned_share(tmp_path):
    from experiments import compare

    outcomes = {(6, s): ("solved", 1.0) for s in range(4)}
    a = _fake_sweep(tmp_path / "a", "ecbs@1.1", outcomes)
    b = _fake_sweep(tmp_path / "b", "ecbs:m@1.1", outcomes)
    sides = ((a, [10, 10, 10, 10], [10, 9, 9, 10], [4, 1, 1, 1]), (b, [10, 11, 12, 9], [9, 10, 10, 9], [1, 8, 2, 1]))
    for root, flows, lbs, expanded in sides:
        folder = tmp_path / os.path.basename(root)
        runs = [json.loads(x) for x in gzip.open(folder / "runs.jsonl.gz", "rt")]
        for r, f, lb, nodes in zip(runs, flows, lbs, expanded):
            r.update(flowtime=f, lower_bound=lb, w=1.1)
            r["stats"] = {"nodes_expanded": nodes, "time_s": 2.0, "time_heuristic_s": 0.5, "time_ranker_s": 0.0}
        (folder / "runs.jsonl.gz").unlink()
        RunFile(str(folder)).append(runs)
    (o,) = compare.compare([(a, "ecbs@1.1"), (b, "ecbs:m@1.1")])["against"]
    r = o["pooled"]
    # the better lower bound of each pair: 10: B's 12 exceeds 1.1 x 10; A's none
    assert r["bound_violations"] == [0, 1]
    assert r["flowtime"] == {"higher": 2, "equal": 1, "lower": 1}
    assert r["median_nodes_ratio"] == 1.5  # B / A: 1/4, 8, 2, 1
    assert r["nodes"] == {"fewer": 1, "equal": 1, "more": 2}
    assert r["total_nodes"] == [7, 12] and r["total_time_s"] == [4.0, 4.0]
    small, middle, large = r["by_tree_size"]  # A's trees: 4, 1, 1, 1 nodes, all under 10
    assert small["both_solved"] == 4 and middle["both_solved"] == large["both_solved"] == 0
    assert (
        abs(small["geomean_nodes_ratio"] - (0.25 * 8 * 2 * 1) ** 0.25) < 1e-12 and large["geomean_nodes_ratio"] is None
    )
    assert r["share"] == {"time_ranker_s": 0.0, "time_heuristic_s": 0.25}
    lo, hi = r["wilson"][0]
    assert lo < 1.0 and hi == 1.0  # 4 of 4


def test_compare_sums_eecbs_expansions_by_list_over_both_and_neither_solved(tmp_path):
    from experiments import compare

    outcomes = {(6, 0): ("solved", 1.0), (6, 1): ("solved", 1.0), (6, 2): ("timeout", 60.0), (6, 3): ("solved", 1.0)}
    counters = {  # (FOCAL, OPEN, CLEANUP) of each run; instance 3 is solved by A only
        "eecbs@1.1": [(1, 1, 2), (3, 0, 1), (0, 5, 5), (9, 9, 9)],
        "eecbs:m@1.1": [(2, 0, 2), (4, 4, 0), (1, 1, 2), (9, 9, 9)],
    }
    dirs = {}
    for spec, counts in counters.items():
        dirs[spec] = _fake_sweep(tmp_path / spec.replace(":", "-"), spec, outcomes)
        folder = tmp_path / spec.replace(":", "-")
        runs = [json.loads(x) for x in gzip.open(folder / "runs.jsonl.gz", "rt")]
        for r, (f, o, c) in zip(runs, counts):
            r["stats"].update(eecbs_focal=f, eecbs_open=o, eecbs_cleanup=c)
        runs[3]["status"] = "solved" if spec == "eecbs@1.1" else "timeout"
        (folder / "runs.jsonl.gz").unlink()
        RunFile(str(folder)).append(runs)
    (o,) = compare.compare([(dirs["eecbs@1.1"], "eecbs@1.1"), (dirs["eecbs:m@1.1"], "eecbs:m@1.1")])["against"]
    lists = o["pooled"]["expansions_by_list"]
    assert lists["both_solved"] == [[4 / 8, 1 / 8, 3 / 8], [6 / 12, 4 / 12, 2 / 12]]  # instances 0 and 1
    assert lists["neither_solved"] == [[0.0, 0.5, 0.5], [0.25, 0.25, 0.5]] and lists["neither"] == 1
    assert compare._by_list([{"stats": {"nodes_expanded": 3}}]) is None  # not an EECBS run


def test_hard_core_grows_clusters_by_pair_cost():
    from benchmarks.hard_core import grow

    extra = {(0, 2): 5, (1, 2): 3, (2, 3): 4, (3, 4): 10, (0, 1): 0, (4, 5): None}
    pairs = [{"agents": list(k), "extra": v} for k, v in extra.items()]
    # the costliest pair, then the agent adding most to the cluster: 2 (4), 0 (5 against 1's 3), 1
    assert grow(pairs) == [[3, 4], [2, 3, 4], [0, 2, 3, 4], [0, 1, 2, 3, 4]]
    assert grow([{"agents": [0, 1], "extra": 0}]) == []


def test_hard_core_rejects_bad_arguments(capsys):
    from benchmarks.hard_core import main

    with pytest.raises(SystemExit) as e:
        main(["--agents", "1", "--seed", "0"])
    assert e.value.code == 2 and "at least 2" in capsys.readouterr().err


def test_run_file_drops_a_torn_write_reports_bad_lines_and_appends_after_them(tmp_path):
    """Runs appended as gzip members: a member cut short by a kill is dropped on read and cut
    off before the next append; a line that is not a run record is reported and skipped."""
    f = RunFile(str(tmp_path))
    f.append([_record("a", 2, 0, "solved"), _record("a", 2, 1, "timeout")])
    good = open(f.path, "rb").read()
    with open(f.path, "ab") as out:  # a run killed mid-write
        out.write(gzip.compress(json.dumps(_record("a", 2, 2, "solved")).encode() + b"\n")[:-7])
    runs, problems = RunFile(str(tmp_path)).read()
    assert [r["k"] for r in runs] == [0, 1] and len(problems) == 1 and "torn" in problems[0]
    RunFile(str(tmp_path)).append([_record("a", 2, 2, "solved")])
    member = gzip.compress(
        (json.dumps(_record("a", 2, 2, "solved"), separators=(",", ":")) + "\n").encode(), 9, mtime=0
    )
    assert open(f.path, "rb").read() == good + member  # the torn bytes cut off, the rest kept
    runs, problems = RunFile(str(tmp_path)).read()
    assert [r["k"] for r in runs] == [0, 1, 2] and problems == []
    with open(f.path, "ab") as out:  # a line that is JSON but not a run, and one that is not JSON
        out.write(gzip.compress(b'{"spec": "a"}\nnot json\n'))
    runs, problems = RunFile(str(tmp_path)).read()
    assert len(runs) == 3 and len(problems) == 2 and all("not done" in p for p in problems)


@pytest.mark.parametrize("folder", ["paper-maze", "paper-box"])
def test_committed_sweeps_solutions_validate_on_the_instances_rebuilt_today(folder):
    """The committed sweeps name their instances by recipe: the generators must still build the
    same maps, roadmaps, starts and goals, or the stored paths stop fitting them."""
    from search.instance import random_instance
    from search.validate import validate

    cfg, runs = load_runs(os.path.join(ROOT, "experiments", "results", folder))
    solved = [r for r in runs if r["status"] == "solved" and r["agents"] >= 4 and "paths" in r]
    for r in solved[:: max(1, len(solved) // 6)][:6]:
        env, m, seed, vertices = instance_recipe(r, cfg)
        inst = random_instance(env, m, seed, vertices)
        rep = validate(inst, r["paths"])
        assert rep.ok and rep.flowtime == r["flowtime"], (folder, r["spec"], r["agents"], r["k"], rep.errors[:1])


def test_speed_probes_compare_one_workload():
    """The probe times one workload (icbs on the Python core); a probe that ran another (the
    compiled core's, which times the code rather than the machine) is left out of the spread."""
    from experiments.summary import PROBE_WORKLOAD, probe_seconds
    from experiments.sweep import speed_probe

    probes = [
        {"seconds": 0.12},
        {"seconds": 0.02, "workload": "icbs/compiled"},
        {"seconds": 0.13, "workload": PROBE_WORKLOAD},
    ]
    assert probe_seconds(probes) == [0.12, 0.13]
    p = speed_probe()
    assert p["workload"] == PROBE_WORKLOAD and p["nodes"] == 21 and p["seconds"] > 0  # as every probe recorded


def test_grid_corrects_over_every_cell_and_calls_a_win_only_past_ten_points(tmp_path, capsys):
    from experiments import compare, grid

    # 20 instances at each of two counts: at 8 B solves 12 that A does not (p = 2^-11), at 10 the same
    a_out = {(m, s): ("timeout", 60.0) if s < 12 else ("solved", 1.0) for m in (8, 10) for s in range(20)}
    b_out = {(m, s): ("solved", 2.0) if m == 8 or s >= 12 else ("timeout", 60.0) for m in (8, 10) for s in range(20)}
    a = _fake_sweep(tmp_path / "a", "ecbs@1.1", a_out)
    b = _fake_sweep(tmp_path / "b", "ecbs:m@1.1", b_out)
    files = []
    for name in ("one", "two"):  # the same comparison twice: four cells in all
        files.append(str(tmp_path / f"{name}.json"))
        assert compare.main(["--run", a, "ecbs@1.1", "--run", b, "ecbs:m@1.1", "--json", files[-1]]) == 0
    capsys.readouterr()
    cells = grid.cells(files)
    assert [(c["agents"], c["only"]) for c in cells] == [(8, [0, 12]), (10, [0, 0])] * 2
    assert cells[0]["mcnemar_p"] == 2 / 2**12 and cells[0]["p_grid"] == 4 * 2 / 2**12
    assert cells[0]["points"] == 60.0 and cells[0]["b_wins"] and not cells[0]["a_wins"]
    assert cells[1]["p_grid"] == 1.0 and not cells[1]["b_wins"]
    assert cells[0]["points_interval"][0] > 30 and cells[1]["points_interval"][0] < 0 < cells[1]["points_interval"][1]
    out = tmp_path / "grid.json"
    assert grid.main([*files, "--json", str(out)]) == 0
    assert "B wins" in capsys.readouterr().out and len(json.loads(out.read_text())["cells"]) == 4
    # a missing file, a file that is not a comparison: one-line errors, exit 2, nothing written
    (tmp_path / "other.json").write_text('{"runs": []}')
    for bad, needle in (("none.json", "no such file"), ("other.json", "not a comparison")):
        out.unlink(missing_ok=True)
        assert grid.main([files[0], str(tmp_path / bad), "--json", str(out)]) == 2
        assert needle in capsys.readouterr().err and not out.exists()
