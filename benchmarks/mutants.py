"""Planted bugs that the quick test loop must catch.

    python -m benchmarks.mutants --json benchmarks/results/mutants.json   # every mutant
    python -m benchmarks.mutants --only focal-bound-return target-length   # a few (merged into --json)
    python -m benchmarks.mutants --list

Each mutant is a one-line change to one of jgt's guarantees (the bound of the bounded searches,
optimality's pruning rules, the validator, the conflict detector, the low level's tables). For
each, the checkout's files (tracked and untracked-but-not-ignored) are copied to a temporary
folder, the line is changed there (the compiled core rebuilt when the change is in
``search/_core.pyx``), and the quick loop, ``pytest -m "not slow" -x`` (less
``tests/test_mutants.py``, which checks this file), runs on the copy. A
mutant is *killed* when the loop fails; the report names the first failing test. The unchanged
copy runs first and must pass, or nothing is reported. Run it before changing a search's core;
a mutant that survives means a guarantee no quick test holds.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the quick loop, but for the checks of the mutant set itself (a planted line is, by design, no
# longer where its mutant says: that test would kill every mutant and prove nothing)
QUICK = ["-m", "pytest", "-m", "not slow", "-x", "-q", "-p", "no:cacheprovider", "--ignore=tests/test_mutants.py"]


@dataclasses.dataclass(frozen=True)
class Mutant:
    name: str
    path: str  # relative to the repository root
    old: str  # text that occurs exactly once in the file
    new: str
    breaks: str  # the guarantee it breaks


MUTANTS = (
    Mutant(
        "focal-bound-return",
        "search/highlevel.py",
        "if c.conflict is None and c.cost <= bound:",
        "if c.conflict is None and (c.cost <= bound or w > 1):",
        "focal search returns a conflict-free child above w x LB (focal CBS, ECBS)",
    ),
    Mutant(
        "focal-bound-admission",
        "search/highlevel.py",
        "            if c.cost <= bound:\n",
        "            if c.cost <= bound or w > 1:\n",
        "FOCAL admits children above w x LB (focal CBS, ECBS)",
    ),
    Mutant(
        "eecbs-bound",
        "search/ecbs.py",
        "from_focal = best_d is not None and best_d.cost <= w * lb",
        "from_focal = best_d is not None",
        "EECBS takes FOCAL's best whatever its cost",
    ),
    Mutant(
        "low-level-bound",
        "search/astar_epsilon.py",
        "succ, counts, fs, w * f_min, counter)",
        "succ, counts, fs, (w + 1.0) * f_min, counter)",
        "ECBS's low level (Python reference) accepts paths above w x f_min",
    ),
    Mutant(
        "low-level-bound-compiled",
        "search/_core.pyx",
        "        nt = t + 1\n        bound = w * f_min\n",
        "        nt = t + 1\n        bound = (w + 1.0) * f_min\n",
        "ECBS's low level (compiled) accepts paths above w x f_min",
    ),
    Mutant(
        "target-length",
        "search/splitting.py",
        "return [((LengthConstraint(a, t),), a), ((clear,), b)]",
        "return [((LengthConstraint(a, t + 1),), a), ((clear,), b)]",
        "target reasoning's length constraint one step too late: arrivals at t + 1 lost",
    ),
    Mutant(
        "disjoint-positive",
        "search/splitting.py",
        "pos = VertexConstraint(i, neg_i.v, neg_i.t, positive=True)",
        "pos = VertexConstraint(i, neg_i.v, neg_i.t + 1, positive=True)",
        "disjoint splitting's positive child one step off: the children miss solutions",
    ),
    Mutant(
        "wdg-cache-key",
        "search/wdg.py",
        "key = (i, j, owners[i].id, owners[j].id)",
        "key = (i, j, owners[i].id, owners[i].id)",
        "WDG's cache ignores j's constraints: stale, inadmissible h",
    ),
    Mutant(
        "validator-horizon",
        "search/validate.py",
        "horizon = max(len(p) for p in paths) - 1",
        "horizon = min(len(p) for p in paths) - 1",
        "the validator stops at the shorter path: agents resting at their goal never checked",
    ),
    Mutant(
        "detector-radius-compiled",
        "search/_core.pyx",
        "rs = self.radii[i] + self.radii[j]",
        "rs = self.radii[i]",
        "the compiled conflict detector's all-pairs table uses one radius, not the sum",
    ),
    Mutant(
        "detector-radius",
        "search/conflicts.py",
        "rsum = self.radii_np + self.radii_np[k]",
        "rsum = self.radii_np",
        "the Python conflict detector's rows use one radius, not the sum",
    ),
    Mutant(
        "cat-resting",
        "search/cat.py",
        "c += bisect.bisect_left(r, t)  # arrived before t, still there",
        "c += bisect.bisect_left(r, t - 1)",
        "the conflict-avoidance table misses agents that arrived at t - 1",
    ),
    Mutant(
        "mdd-levels",
        "search/mdd.py",
        "v in below and (u, v, t) not in motion and not (clear and table.blocked(u, v, t)) for v in adj[u] + [u]",
        "v in below and not (clear and table.blocked(u, v, t)) for v in adj[u] + [u]",
        "MDD levels keep vertices whose only way on is a forbidden move: cardinal conflicts misread",
    ),
)
BY_NAME = {m.name: m for m in MUTANTS}


def _files() -> list[str]:
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=ROOT,
        check=True,
        capture_output=True,
    ).stdout.decode()
    return [p for p in out.split("\0") if p and os.path.isfile(os.path.join(ROOT, p))]


def _copy(dst: str) -> None:
    for rel in _files():
        os.makedirs(os.path.join(dst, os.path.dirname(rel)), exist_ok=True)
        shutil.copy2(os.path.join(ROOT, rel), os.path.join(dst, rel))
    for name in os.listdir(os.path.join(ROOT, "search")):  # the built extension (ignored by git)
        if name.startswith("_core.") and name.endswith((".so", ".pyd")):
            shutil.copy2(os.path.join(ROOT, "search", name), os.path.join(dst, "search", name))


def apply(m: Mutant, root: str) -> None:
    path = os.path.join(root, m.path)
    with open(path) as f:
        text = f.read()
    if text.count(m.old) != 1:
        raise SystemExit(f"error: mutant {m.name}: {m.path} holds its line {text.count(m.old)} times, not once")
    with open(path, "w") as f:
        f.write(text.replace(m.old, m.new))


def _build(root: str) -> None:
    for name in os.listdir(os.path.join(root, "search")):
        if name.startswith("_core.") and name.endswith((".so", ".pyd", ".cpp")):
            os.remove(os.path.join(root, "search", name))
    subprocess.run(
        [sys.executable, "setup.py", "-q", "build_ext", "--inplace"], cwd=root, check=True, capture_output=True
    )


def run_quick(root: str, workers: str, timeout: float) -> tuple[int, str, float]:
    """The quick loop on the copy at ``root``: (return code, first failing test or '', seconds)."""
    env = dict(os.environ, PYTHONPATH=root)  # the copy's packages before the installed ones
    check = subprocess.run(
        [sys.executable, "-c", "import search, search._core; print(search.__file__, search._core.__file__)"],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
    )
    if check.returncode or any(not p.startswith(root) for p in check.stdout.split()):
        raise SystemExit(f"error: the copy's packages are not the ones imported: {check.stdout or check.stderr}")
    t = time.perf_counter()
    try:
        p = subprocess.run(
            [sys.executable, *QUICK, "-n", workers],
            cwd=root,
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        rc, out = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired:
        return -1, f"(the loop ran past {timeout:.0f} s)", time.perf_counter() - t
    first = re.search(r"^(?:FAILED|ERROR) (\S+)", out, re.M)
    return (
        rc,
        first.group(1) if first else ("" if rc == 0 else out.strip().splitlines()[-1][:200]),
        (time.perf_counter() - t),
    )


def run_one(m: Mutant | None, snapshot: str, workers: str, timeout: float) -> dict:
    """The quick loop on a copy of ``snapshot`` with ``m`` planted (None: unchanged)."""
    with tempfile.TemporaryDirectory(prefix="jgt-mutant-") as root:
        shutil.copytree(snapshot, root, dirs_exist_ok=True)
        if m is not None:
            apply(m, root)
            if m.path.endswith(".pyx"):
                _build(root)
        rc, first, seconds = run_quick(root, workers, timeout)
    return {"rc": rc, "killed": rc != 0, "first_failure": first, "seconds": round(seconds, 1)}


def _commit() -> dict:
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True).stdout
    return {"commit": head, "dirty": bool(dirty.strip())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", nargs="+", metavar="NAME", help="these mutants (default: all)")
    p.add_argument("--list", action="store_true", help="name every mutant and what it breaks, then stop")
    p.add_argument("--json", help="write (or, with --only, update) the report here")
    p.add_argument("--workers", default="auto", help="pytest-xdist workers for each run (default auto)")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds one quick loop may take (default 600)")
    a = p.parse_args(argv)
    if a.list:
        for m in MUTANTS:
            print(f"{m.name:26s} {m.path:24s} {m.breaks}")
        return 0
    unknown = sorted(set(a.only or ()) - set(BY_NAME))
    if unknown:
        print(f"error: --only: unknown mutant(s) {', '.join(unknown)}; see --list", file=sys.stderr)
        return 2
    if a.timeout <= 0:
        print("error: --timeout: must be > 0", file=sys.stderr)
        return 2
    chosen = [BY_NAME[n] for n in a.only] if a.only else list(MUTANTS)
    for m in chosen:  # a stale mutant (its line edited away) fails before anything runs
        with open(os.path.join(ROOT, m.path)) as f:
            if f.read().count(m.old) != 1:
                print(f"error: mutant {m.name}: its line is not in {m.path} exactly once", file=sys.stderr)
                return 2
    # one snapshot of the checkout for the whole run: edits made meanwhile change nothing
    commit = _commit()  # the state the snapshot is taken of
    with tempfile.TemporaryDirectory(prefix="jgt-snapshot-") as snapshot:
        _copy(snapshot)
        return _run(a, chosen, snapshot, commit)


def _run(a, chosen: list[Mutant], snapshot: str, commit: dict) -> int:
    base = run_one(None, snapshot, a.workers, a.timeout)
    print(
        f"unchanged      {'passes' if not base['killed'] else 'FAILS: ' + base['first_failure']} ({base['seconds']} s)"
    )
    if base["killed"]:
        print("error: the quick loop fails on the unchanged code; mutants would prove nothing", file=sys.stderr)
        return 1
    from benchmarks.common import machine, write_json

    report = {
        "command": "python -m benchmarks.mutants --json FILE",
        **commit,
        "machine": machine(),
        "baseline": base,
        "mutants": {},
    }
    if a.json and a.only and os.path.exists(a.json):
        with open(a.json) as f:
            report["mutants"] = json.load(f).get("mutants", {})
    for m in chosen:
        r = run_one(m, snapshot, a.workers, a.timeout)
        report["mutants"][m.name] = {"path": m.path, "breaks": m.breaks, **r}
        verdict = f"killed by {r['first_failure']}" if r["killed"] else "SURVIVED"
        print(f"{m.name:26s} {verdict} ({r['seconds']} s)", flush=True)
    report["mutants"] = {n: report["mutants"][n] for n in BY_NAME if n in report["mutants"]}
    if a.json:
        write_json(a.json, report)
    survived = [n for n, r in report["mutants"].items() if not r["killed"]]
    print(f"{len(report['mutants']) - len(survived)} of {len(report['mutants'])} killed", end="")
    print(f"; survived: {', '.join(survived)}" if survived else "")
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
