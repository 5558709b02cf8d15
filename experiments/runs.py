"""Run files and instance recipes: what sweeps write and what figures, comparisons, rechecks and
benchmarks read back. A library module (no command line of its own).

A sweep folder holds ``sweep.json`` (its configuration) and ``runs.jsonl.gz``: every run as one
JSON line, gzip-compressed. Runs are appended as gzip members (one per write, flushed and synced
before the next), so a run killed mid-write leaves at most a torn last member: readers drop it
(``RunFile.read`` reports it), and the next append cuts it off first. A member damaged in the
middle is skipped with its position and the members after it read; the next append rewrites
the file from its intact records, keeping the damaged file beside it. Records with the wrong
shape or field types are reported and treated as not done (a resumed sweep runs them again).

Sweeps written before runs were packed kept one JSON file per run under ``runs/SPEC/``;
``pack_folder`` turns such a folder into the packed form (``python -m experiments.pack_runs``).
"""

from __future__ import annotations

import glob
import gzip
import json
import math
import os
import shutil
import sys
import zlib

import numpy as np

from search.errors import InputError

RUNS_FILE = "runs.jsonl.gz"
SWEEP_FILE = "sweep.json"
RUN_KEYS = frozenset({"spec", "agents", "k", "status", "flowtime", "time_s", "stats"})
# the type each run record field must have (bool is not a count)
RUN_TYPES: dict[str, tuple[type, ...]] = {
    "spec": (str,),
    "agents": (int,),
    "k": (int,),
    "status": (str,),
    "flowtime": (int, type(None)),
    "time_s": (int, float),
    "stats": (dict,),
}
GZIP_MAGIC = b"\x1f\x8b\x08"


def _wrong_type(rec: dict, types: dict) -> str | None:
    for k, allowed in types.items():
        v = rec.get(k)
        if (isinstance(v, bool) and bool not in allowed) or not isinstance(v, allowed):
            return f"{k} is {type(v).__name__}"
    return None


class Scan:
    """What a run file's bytes hold: the text of its intact gzip members, the damaged members
    found between them (index, first byte, last byte + 1), a torn end (bytes that no member
    follows: a write cut short), and whether the file was not gzip at all (read as plain text)."""

    def __init__(self, data: bytes):
        self.size = len(data)
        self.damaged: list[tuple[int, int, int]] = []
        self.torn = 0
        self.good_end = 0  # the end of the last intact member
        self.plain = bool(data) and not data.startswith(GZIP_MAGIC[:2])
        if self.plain:
            self.text = data.decode("utf-8", errors="replace")
            return
        parts, pos, index = [], 0, 0
        while pos < len(data):
            d = zlib.decompressobj(31)
            try:
                out = d.decompress(data[pos:])
                whole = d.eof
            except zlib.error:
                whole = False
            if whole:
                parts.append(out)
                pos = len(data) - len(d.unused_data)
                self.good_end = pos
                index += 1
                continue
            nxt = data.find(GZIP_MAGIC, pos + 1)  # the next member's header, if any
            while nxt >= 0 and not _member_at(data, nxt):
                nxt = data.find(GZIP_MAGIC, nxt + 1)
            if nxt < 0:  # nothing intact follows: a write cut short
                self.torn = len(data) - pos
                break
            self.damaged.append((index, pos, nxt))
            index += 1
            pos = nxt
        self.text = b"".join(parts).decode("utf-8", errors="replace")


def _member_at(data: bytes, pos: int) -> bool:
    d = zlib.decompressobj(31)
    try:
        d.decompress(data[pos:])
    except zlib.error:
        return False
    return d.eof


class RunFile:
    """The packed runs of one sweep folder (or other records kept the same way: ``name`` the
    file in ``folder``, ``keys`` what every record must hold, ``types`` the type of each field
    checked).

    Each gzip member is read on its own: a damaged member is reported with its position and
    skipped, and the intact members after it are read; a torn end (a write cut short) is
    dropped. ``read`` lists the problems; ``skipped`` says how many of them lost records (all
    but a torn end, which held no complete one). The first ``append`` of a damaged file
    rewrites it from its intact records atomically, keeping the damaged file beside it."""

    def __init__(
        self, folder: str, name: str = RUNS_FILE, keys: frozenset | set | None = None, types: dict | None = None
    ):
        self.folder = folder
        self.path = os.path.join(folder, name)
        self.keys = RUN_KEYS if keys is None else keys
        self.types = (RUN_TYPES if keys is None else {}) if types is None else types
        self._checked = False  # the file checked for damage (once per RunFile)
        self.skipped = 0

    def _records(self, scan: Scan) -> tuple[list[dict], list[str]]:
        runs: list[dict] = []
        problems: list[str] = []
        if scan.plain:
            problems.append(f"{self.path}: not gzip-compressed; read as plain JSON lines")
        for index, start, end in scan.damaged:
            problems.append(
                f"{self.path}: gzip member {index + 1} (bytes {start}-{end}) is damaged; its runs skipped, "
                "the members after it read"
            )
        if scan.torn:
            problems.append(f"{self.path}: a torn last write ({scan.torn} bytes) dropped")
        for n, line in enumerate(scan.text.splitlines(), 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except ValueError:
                problems.append(f"{self.path}: line {n} is not JSON; treated as not done")
                continue
            missing = self.keys - set(rec) if isinstance(rec, dict) else self.keys
            if missing:
                problems.append(f"{self.path}: line {n} lacks {', '.join(sorted(missing))}; treated as not done")
                continue
            wrong = _wrong_type(rec, self.types)
            if wrong:
                problems.append(f"{self.path}: line {n}: {wrong}; treated as not done")
                continue
            runs.append(rec)
        self.skipped = len(problems) - bool(scan.torn)
        return runs, problems

    def read(self) -> tuple[list[dict], list[str]]:
        """Every readable run record (in the order written), and one line per problem met: a
        damaged member, a torn last write, a line that is not JSON, a record missing keys or
        with a field of the wrong type."""
        if not os.path.exists(self.path):
            self.skipped = 0
            return [], []
        with open(self.path, "rb") as f:
            return self._records(Scan(f.read()))

    def repair(self) -> None:
        """Before the first append: a torn end is cut off; a damaged member or a plain-text file
        is rewritten from the intact records (atomically), the damaged file kept beside it."""
        with open(self.path, "rb") as f:
            data = f.read()
        scan = Scan(data)
        if scan.damaged or scan.plain:
            runs, _ = self._records(scan)
            n = 1
            while os.path.exists(f"{self.path}.damaged-{n}"):
                n += 1
            keep = f"{self.path}.damaged-{n}"
            shutil.copy2(self.path, keep)
            self.write_all(runs)
            print(
                f"warning: {self.path}: damaged; rewritten from its {len(runs)} intact records, "
                f"the damaged file kept as {keep}",
                file=sys.stderr,
            )
        elif scan.torn:
            with open(self.path, "r+b") as f:
                f.truncate(scan.good_end)
        self._checked = True

    def append(self, records: list[dict]) -> None:
        """Append ``records`` as one gzip member, synced to disk (the file repaired first,
        ``repair``)."""
        if not records:
            return
        if not self._checked and os.path.exists(self.path):
            self.repair()
        payload = "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in records).encode()
        with open(self.path, "ab") as f:
            f.write(gzip.compress(payload, compresslevel=9, mtime=0))
            f.flush()
            os.fsync(f.fileno())
        self._checked = True  # from here on this RunFile's own writes are whole

    def write_all(self, records: list[dict]) -> None:
        """Replace the file with ``records`` in one member (atomically: a temporary file, then
        a rename)."""
        payload = "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in records).encode()
        tmp = self.path + ".tmp"
        with open(tmp, "wb") as f:
            f.write(gzip.compress(payload, compresslevel=9, mtime=0))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)


def read_config(folder: str) -> dict:
    from search.instance import read_json

    path = os.path.join(folder, SWEEP_FILE)
    if not os.path.exists(path):
        raise InputError("OUT", f"{folder}: no {SWEEP_FILE} (not a sweep folder)")
    cfg = read_json(path)
    if not isinstance(cfg, dict) or not {"env", "agents", "planners"} <= set(cfg):
        raise InputError("OUT", f"{path}: not a sweep configuration")
    from search.environments import ENV_NAMES

    # a hand-edited configuration is checked, not trusted
    if cfg["env"] not in ENV_NAMES:
        raise InputError("OUT", f"{path}: env {cfg['env']!r} is none of {', '.join(ENV_NAMES)}")
    counts = cfg["agents"]
    if not isinstance(counts, list) or not all(
        isinstance(m, int) and not isinstance(m, bool) and m >= 1 for m in counts
    ):
        raise InputError("OUT", f"{path}: agents must be a list of counts >= 1")
    if not isinstance(cfg["planners"], list) or not all(isinstance(p, str) for p in cfg["planners"]):
        raise InputError("OUT", f"{path}: planners must be a list of specs")
    t = cfg.get("time_limit", 1.0)
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not (0 < t < math.inf):
        raise InputError("OUT", f"{path}: time_limit must be a positive number of seconds, got {t!r}")
    n = cfg.get("instances", 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError("OUT", f"{path}: instances must be a count >= 1, got {n!r}")
    return cfg


def load_runs(folder: str, skip_damaged: bool = False) -> tuple[dict, list[dict]]:
    """``(sweep configuration, runs)`` of a sweep folder; a run recorded twice counts once (the
    last). Problems with the run file are printed to stderr, one line each. A problem that lost
    records (a damaged member, a malformed record: all but a torn last write) is an InputError
    naming it, unless ``skip_damaged`` (the commands' ``--skip-damaged``); so is a folder with no
    readable run."""
    cfg, runs, problems, skipped = _read(folder)
    if problems and not runs:
        raise InputError("OUT", f"{folder}: no readable runs ({problems[0]})")
    if skipped and not skip_damaged:
        first = next(p for p in problems if "torn last write" not in p)
        raise InputError(
            "OUT", f"{first} ({skipped} problem(s) in all; --skip-damaged reads the {len(runs)} intact runs)"
        )
    for p in problems:
        print(f"warning: {p}", file=sys.stderr)
    return cfg, runs


def _read(folder: str) -> tuple[dict, list[dict], list[str], int]:
    cfg = read_config(folder)
    if os.path.isdir(os.path.join(folder, "runs")) and not os.path.exists(os.path.join(folder, RUNS_FILE)):
        raise InputError(
            "OUT", f"{folder}: per-run files of an older sweep; pack them: python -m experiments.pack_runs {folder}"
        )
    store = RunFile(folder)
    runs, problems = store.read()
    last = {(r["spec"], r["agents"], r["k"]): r for r in runs}
    return cfg, list(last.values()), problems, store.skipped


def read_runs(folder: str) -> tuple[dict, list[dict], list[str]]:
    """``(sweep configuration, runs, problems)`` (see ``load_runs``), whatever the problems."""
    return _read(folder)[:3]


def optimal_spec(spec: str) -> bool:
    """Whether a sweep spec names optimal CBS (``cbs`` or ``cbs:PRESET``): the optimum the other
    planners' flowtimes and bounds are measured against."""
    return spec.partition("@")[0].partition(":")[0] == "cbs"


def instance_recipe(run: dict, cfg: dict) -> tuple[str, int, int, int]:
    """``(env, agents, seed, vertices)``: what rebuilds a sweep run's instance with
    ``search.instance.random_instance`` (the run's own record first, the sweep's settings for
    runs written before runs kept one)."""
    meta = run.get("instance") or {}
    return (
        meta.get("env", cfg["env"]),
        int(meta.get("agents", run["agents"])),
        int(meta.get("seed", run["instance_seed"])),
        int(meta.get("vertices", cfg.get("vertices", 1000))),
    )


def instance_seed(seed: int, agents: int, k: int) -> int:
    """The seed of a sweep's test instance k at ``agents`` agents ("test" in the entropy keeps
    these apart from the training data's ``task_seed``)."""
    return int(np.random.SeedSequence([seed, agents, k, 0x7E57]).generate_state(1)[0])


def task_seed(seed: int, index: int) -> int:
    """The seed of training instance ``index`` of a dataset generated with ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95% by default) of a success rate k / n."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    # at 0 or n of n the interval ends at the rate itself (exactly, not up to rounding)
    return (0.0 if k == 0 else max(0.0, c - h)), (1.0 if k == n else min(1.0, c + h))


def paired_difference_interval(n: int, only_a: int, only_b: int, z: float = 1.959964) -> tuple[float, float]:
    """Tango's score interval (95% by default) of B's success rate minus A's on ``n`` paired runs
    with ``only_a`` and ``only_b`` discordant pairs: every difference d whose restricted-maximum-
    likelihood score statistic (only_b - only_a - n d) / sd(d) stays within +-z. Unlike a Wald
    interval it does not collapse to a point when no pair is discordant (0 of 100 discordant
    still admits a difference of z^2 / (n + z^2), 3.7 points)."""
    if n <= 0:
        return -1.0, 1.0
    if not (0 <= only_a and 0 <= only_b and only_a + only_b <= n):
        raise ValueError(f"discordant pairs {only_a} + {only_b} do not fit in {n} paired runs")
    b, c = only_b, only_a  # B yes A no, A yes B no

    def score(d: float) -> float:
        # restricted MLE of P(A yes, B no) given the difference d, then the score statistic
        big_b = -b - c + (2 * n - b + c) * d
        q = (math.sqrt(max(0.0, big_b * big_b + 8 * n * c * d * (1 - d))) - big_b) / (4 * n)
        var = n * (2 * q + d * (1 - d))
        return (b - c - n * d) / math.sqrt(var) if var > 1e-300 else math.copysign(math.inf, b - c - n * d)

    est = (b - c) / n

    def edge(lo: float, hi: float) -> float:
        # bisection from est (inside) towards an end (outside): |score| grows away from est
        for _ in range(100):
            mid = (lo + hi) / 2
            if abs(score(mid)) <= z:
                lo = mid
            else:
                hi = mid
        return (lo + hi) / 2

    lower = -1.0 if abs(score(-1.0 + 1e-12)) <= z else edge(est, -1.0)
    upper = 1.0 if abs(score(1.0 - 1e-12)) <= z else edge(est, 1.0)
    return max(-1.0, min(lower, est)), min(1.0, max(upper, est))


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value for ``b`` and ``c`` discordant pairs (binomial, p = 1/2)."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2**n
    return min(1.0, 2 * tail)


def machine() -> dict:
    """What a result was measured on: Python, JAX and its device, the CPUs."""
    import platform

    import jax

    return {
        "python": platform.python_version(),
        "jax": jax.__version__,
        "device": str(jax.devices()[0]),
        "cpus": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }


def pack_folder(folder: str, relabel: dict[str, str] | None = None, options: dict[str, dict] | None = None) -> int:
    """Turn a sweep folder's per-run files (``runs/SPEC/AGENTS-K.json``) into ``runs.jsonl.gz``
    and remove them; returns the runs packed. ``relabel``: old spec -> new spec (in the runs
    and in ``sweep.json``), for a spec whose meaning a changed default would otherwise alter;
    ``options``: old spec -> the options record its runs ran with. Unreadable files are
    reported and left in place."""
    from search.instance import read_json, write_json_atomic

    relabel = relabel or {}
    options = options or {}
    cfg_path = os.path.join(folder, SWEEP_FILE)
    cfg = read_json(cfg_path)
    runs, bad = [], []
    for path in sorted(glob.glob(os.path.join(folder, "runs", "*", "*.json"))):
        try:
            rec = read_json(path)
        except (OSError, ValueError, InputError):
            bad.append(path)
            continue
        if not isinstance(rec, dict) or RUN_KEYS - set(rec):
            bad.append(path)
            continue
        old = rec["spec"]
        if old in options and "options" not in rec:
            rec["options"] = options[old]
        rec["spec"] = relabel.get(old, old)
        runs.append(rec)
    runs.sort(key=lambda r: (r["spec"], r["agents"], r["k"]))
    existing, _ = RunFile(folder).read()
    RunFile(folder).write_all(existing + runs)
    if relabel:
        cfg["planners"] = [relabel.get(s, s) for s in cfg["planners"]]
        for key in ("not_run", "settled"):
            if isinstance(cfg.get(key), dict):
                cfg[key] = {relabel.get(s, s): v for s, v in cfg[key].items()}
        if isinstance(cfg.get("leaders"), dict):
            cfg["leaders"] = {m: [relabel.get(s, s) for s in specs] for m, specs in cfg["leaders"].items()}
        cfg["relabelled"] = {**cfg.get("relabelled", {}), **relabel}
        write_json_atomic(cfg_path, cfg)
    for path in bad:
        print(f"warning: {path}: unreadable run file, not packed", file=sys.stderr)
    if not bad:
        shutil.rmtree(os.path.join(folder, "runs"))
    else:
        for rec_dir in glob.glob(os.path.join(folder, "runs", "*")):
            for p in glob.glob(os.path.join(rec_dir, "*.json")):
                if p not in bad:
                    os.remove(p)
    return len(runs)


def code_version() -> str | None:
    """The git commit of the code that runs (``-dirty`` when the tree has changes), or None
    outside a git checkout: each sweep run and each ``benchmarks.lacam success`` cell records it."""
    import subprocess

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        head = subprocess.run(
            ["git", "-C", root, "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("-dirty" if dirty else "")
