"""MAPF instances on roadmaps and the ``jgt-instance/1`` JSON format."""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from typing import Any

import numpy as np

from search.conflicts import MODELS, ConflictModel
from search.environments import make_environment
from search.errors import InputError, check_int
from search.jsonutil import get, int_list, point
from search.roadmap import ROADMAP_DEFAULTS, Roadmap, build_roadmap
from search.workspace import Workspace

FORMAT = "jgt-instance/1"
CONFLICT_MODELS = MODELS  # the conflict models (``search.conflicts``)
# Generated starts and goals keep this much more than 2 * radius apart, so that float32
# conflict checks (see search.conflicts.EPS) never see two resting agents as touching.
SEPARATION_MARGIN = 1e-5


@dataclasses.dataclass(frozen=True, eq=False)
class Instance:
    """``starts``, ``goals``: `[M]` vertex ids; ``radii``: `[M]` agent radii."""

    roadmap: Roadmap
    workspace: Workspace
    starts: np.ndarray
    goals: np.ndarray
    radii: np.ndarray
    conflict_model: ConflictModel = "swept"
    meta: dict = dataclasses.field(default_factory=dict)

    @property
    def num_agents(self) -> int:
        return len(self.starts)

    @property
    def radius(self) -> float:
        return float(self.radii.max())

    def with_conflict_model(self, model: str) -> Instance:
        if model not in CONFLICT_MODELS:
            raise InputError("conflict_model", f"unknown {model!r}; choose from {list(CONFLICT_MODELS)}")
        return dataclasses.replace(self, conflict_model=model)

    def with_agents(self, m: int) -> Instance:
        """The first ``m`` agents."""
        return dataclasses.replace(self, starts=self.starts[:m], goals=self.goals[:m], radii=self.radii[:m])

    def with_agent_subset(self, agents) -> Instance:
        """The given agents, in the given order (agent k of the result is ``agents[k]``)."""
        idx = np.asarray(agents, dtype=np.int64)
        return dataclasses.replace(self, starts=self.starts[idx], goals=self.goals[idx], radii=self.radii[idx])

    # ---- checks -------------------------------------------------------------------------
    def check(self, reachable: bool = False) -> Instance:
        """Raise InputError naming the field when the instance cannot be planned on (with
        ``reachable``, also when an agent's goal cannot be reached from its start)."""
        for name in ("starts", "goals", "radii"):
            arr = getattr(self, name)
            if not isinstance(arr, np.ndarray) or arr.ndim != 1:
                raise InputError(name, f"must be a one-dimensional NumPy array, got {type(arr).__name__}")
            if name != "radii" and not np.issubdtype(arr.dtype, np.integer):
                raise InputError(name, f"vertex ids must be integers, got {arr.dtype}")
        m, n = self.num_agents, self.roadmap.num_vertices
        if m == 0:
            raise InputError("starts", "zero agents")
        if len(self.goals) != m:
            raise InputError("goals", f"{len(self.goals)} goals for {m} starts")
        if len(self.radii) != m or not np.all(np.isfinite(self.radii)) or np.any(self.radii <= 0):
            raise InputError("radius", "need a positive finite radius per agent")
        if self.conflict_model not in CONFLICT_MODELS:
            raise InputError("conflict_model", f"unknown {self.conflict_model!r}; choose from {list(CONFLICT_MODELS)}")
        for name, arr in (("starts", self.starts), ("goals", self.goals)):
            bad = np.nonzero((arr < 0) | (arr >= n))[0]
            if len(bad):
                raise InputError(f"{name}[{bad[0]}]", f"vertex {arr[bad[0]]} out of range [0, {n})")
        if not np.all(np.isfinite(self.roadmap.positions)):
            raise InputError("vertices", "non-finite coordinate")
        pos = self.roadmap.positions
        if self.conflict_model != "graph":
            for name, arr in (("starts", self.starts), ("goals", self.goals)):
                for i, v in enumerate(arr):
                    if not self.workspace.points_free(pos[v][None], float(self.radii[i]))[0]:
                        raise InputError(f"{name}[{i}]", f"the disk of agent {i} at vertex {v} is not free")
        for name, arr in (("starts", self.starts), ("goals", self.goals)):
            i, j = _first_overlap(pos[arr], self.radii, arr, self.conflict_model)
            if i >= 0:
                raise InputError(f"{name}[{j}]", f"agents {i} and {j} overlap at their {name[:-1]}s")
        if reachable:
            cut = self.unreachable_agents()
            if cut:
                i = cut[0]
                raise InputError(
                    f"goals[{i}]",
                    f"agent {i}'s goal {int(self.goals[i])} cannot be reached from its start {int(self.starts[i])}",
                )
        return self

    def unreachable_agents(self) -> list[int]:
        """Agents whose goal cannot be reached from their start (planners report infeasible)."""
        return [
            i for i in range(self.num_agents) if not self.roadmap.reachable(int(self.starts[i]), int(self.goals[i]))
        ]

    # ---- JSON ---------------------------------------------------------------------------
    def to_json(self) -> dict:
        r = self.radii
        radius: Any = float(r[0]) if np.all(r == r[0]) else [float(x) for x in r]
        return {
            "format": FORMAT,
            "vertices": self.roadmap.positions.tolist(),
            "edges": self.roadmap.edges.tolist(),
            "starts": self.starts.tolist(),
            "goals": self.goals.tolist(),
            "radius": radius,
            "conflict_model": self.conflict_model,
            "workspace": self.workspace.to_json(),
            "meta": self.meta,
        }

    @staticmethod
    def from_json(d: dict, check: bool = True) -> Instance:
        if not isinstance(d, dict):
            raise InputError("", "an instance must be a JSON object")
        fmt = d.get("format")
        if fmt != FORMAT:
            raise InputError("format", f"expected {FORMAT!r}, got {fmt!r}")
        verts = get(d, "vertices", list)
        pos = np.array([point(p, f"vertices[{i}]") for i, p in enumerate(verts)], dtype=np.float64).reshape(-1, 2)
        n = len(pos)
        edges = get(d, "edges", list)
        e = []
        for k, uv in enumerate(edges):
            e.append(int_list(uv, f"edges[{k}]", 2, n))
        starts = np.array(int_list(get(d, "starts", list), "starts", upper=n), dtype=np.int32)
        goals = np.array(int_list(get(d, "goals", list), "goals", upper=n), dtype=np.int32)
        rad = d.get("radius")
        if isinstance(rad, list):
            if len(rad) != len(starts):
                raise InputError("radius", f"{len(rad)} radii for {len(starts)} agents")
            radii = np.array([get({"r": x}, "r", float, "radius") for x in rad])
        else:
            radii = np.full(len(starts), get(d, "radius", float))
        model = get(d, "conflict_model", str, default="swept")
        ws = Workspace.from_json(get(d, "workspace", dict))
        meta = get(d, "meta", dict, default={})
        inst = Instance(
            Roadmap.from_edges(pos, np.array(e, dtype=np.int64).reshape(-1, 2), n),
            ws,
            starts,
            goals,
            radii,
            model,
            meta,
        )
        return inst.check() if check else inst

    def save(self, path: str) -> None:
        write_json_atomic(path, self.to_json())


def _first_overlap(xy: np.ndarray, radii: np.ndarray, verts: np.ndarray, model: str) -> tuple[int, int]:
    m = len(xy)
    for j in range(1, m):
        if model == "graph":
            hit = np.nonzero(verts[:j] == verts[j])[0]
        else:
            d = np.linalg.norm(xy[:j] - xy[j], axis=1)
            hit = np.nonzero(d < radii[:j] + radii[j])[0]
        if len(hit):
            return int(hit[0]), j
    return -1, -1


def write_bytes_atomic(path: str, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it over ``path``: a reader
    (or a killed run) never sees a partial file."""
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:  # name the user's path, not the temporary file
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise OSError(exc.errno, exc.strerror, path) from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json_atomic(path: str, obj) -> None:
    write_bytes_atomic(path, json.dumps(obj).encode())


def write_text_atomic(path: str, text: str) -> None:
    write_bytes_atomic(path, text.encode())


def read_json(path: str):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (IsADirectoryError, NotADirectoryError):
        raise InputError(path, "a folder, not a file") from None
    except PermissionError:
        raise InputError(path, "not readable") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(path, f"malformed JSON ({exc})") from None
    except ValueError as exc:  # a path with a NUL byte
        raise InputError(repr(path), f"not a file name ({exc})") from None


def load_instance(path: str) -> Instance:
    return Instance.from_json(read_json(path))


def random_agents(
    roadmap: Roadmap, radius: float, m: int, rng: np.random.Generator, max_tries: int = 10_000
) -> tuple[np.ndarray, np.ndarray]:
    """Draw ``m`` (start, goal) pairs: distinct vertices, goal reachable from start, and from the
    second agent on both more than ``2 * radius`` from every earlier start and goal."""
    pos = roadmap.positions
    n = roadmap.num_vertices
    if m <= 0:
        raise InputError("agents", "need at least one agent")
    starts: list[int] = []
    goals: list[int] = []
    sep = 2 * radius + SEPARATION_MARGIN
    for i in range(m):
        for _ in range(max_tries):
            s, g = (int(x) for x in rng.choice(n, size=2, replace=False))
            if starts:
                taken = pos[np.array(starts + goals)]
                if np.any(np.linalg.norm(taken - pos[s], axis=1) <= sep):
                    continue
                if np.any(np.linalg.norm(taken - pos[g], axis=1) <= sep):
                    continue
            if not roadmap.reachable(s, g):
                continue
            starts.append(s)
            goals.append(g)
            break
        else:
            raise InputError("agents", f"could not place agent {i} after {max_tries} tries")
    return np.array(starts, dtype=np.int32), np.array(goals, dtype=np.int32)


def random_instance(
    env: str,
    num_agents: int,
    seed: int,
    num_vertices: int = 1000,
    conflict_model: ConflictModel = "swept",
    sampler: str = "halton",
) -> Instance:
    """The seeded instance (workspace, roadmap, agents) of environment ``env``."""
    if not isinstance(env, str) or env not in ROADMAP_DEFAULTS:
        raise InputError("env", f"unknown environment {env!r}; choose from {sorted(ROADMAP_DEFAULTS)}")
    num_agents = check_int(num_agents, "num_agents", lo=1, hi=100_000)
    seed = check_int(seed, "seed", lo=0)
    num_vertices = check_int(num_vertices, "num_vertices", lo=2, hi=1_000_000)
    if conflict_model not in CONFLICT_MODELS:
        raise InputError("conflict_model", f"unknown {conflict_model!r}; choose from {', '.join(CONFLICT_MODELS)}")
    ss = np.random.SeedSequence(seed)
    env_seed, road_seed, agent_seed = (int(s.generate_state(1)[0]) for s in ss.spawn(3))
    e = make_environment(env, env_seed)
    rm = build_roadmap(
        e.workspace,
        e.radius,
        num_vertices,
        rng=np.random.default_rng(road_seed),
        sampler=sampler,
        **ROADMAP_DEFAULTS[env],
    )
    starts, goals = random_agents(rm, e.radius, num_agents, np.random.default_rng(agent_seed))
    meta = {
        "env": env,
        "seed": int(seed),
        "num_vertices": num_vertices,
        "sampler": sampler,
        **{k: v for k, v in e.meta.items() if k not in ("env", "seed")},
    }
    inst = Instance(rm, e.workspace, starts, goals, np.full(num_agents, e.radius), conflict_model, meta)
    return inst.with_conflict_model(conflict_model)
