"""Importers for the formats MAPF users already have.

- MovingAI grid benchmarks: a ``.map`` file and a ``.scen`` file. Every passable cell becomes a
  vertex at (column, row); 4-connected moves are edges; the workspace is the grid with blocked
  cells as unit squares. Default conflict model ``graph``.
- libMultiRobotPlanning roadmap YAML: ``roadmap: {undirected, allow_wait_actions, edges,
  vertices (optional)}`` and ``agents: [{name, start, goal}]`` with string vertex names.
"""

from __future__ import annotations

import os

import numpy as np
import shapely
import yaml

from search.conflicts import ConflictModel
from search.environments import grid_obstacles
from search.errors import InputError, check_int
from search.instance import Instance, load_instance, read_json
from search.roadmap import Roadmap
from search.workspace import Workspace

PASSABLE = set(".GS")
GRID_RADIUS = 0.3  # < 0.35, where kinematic and graph conflicts coincide on unit grids


def _read_text(path: str) -> str:
    try:
        with open(path) as f:
            return f.read()
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (IsADirectoryError, NotADirectoryError):
        raise InputError(path, "a folder, not a file") from None
    except PermissionError:
        raise InputError(path, "not readable") from None
    except (UnicodeDecodeError, ValueError):  # ValueError: a path with a NUL byte
        raise InputError(path, "not a text file") from None


def read_movingai_map(path: str) -> np.ndarray:
    """`[H, W]` bool grid, True = blocked."""
    lines = _read_text(path).splitlines()
    header: dict[str, str] = {}
    k = 0
    while k < len(lines) and lines[k].strip().lower() != "map":
        parts = lines[k].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise InputError(f"{path}:{k + 1}", f"unexpected header line {lines[k]!r}")
        k += 1
    if k == len(lines):
        raise InputError(path, "missing 'map' line")
    try:
        h, w = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise InputError(path, "header needs integer 'height' and 'width'") from None
    rows = [ln.rstrip("\r\n") for ln in lines[k + 1 : k + 1 + h]]
    if len(rows) != h or any(len(r) < w for r in rows):
        raise InputError(path, f"truncated map: expected {h} rows of width {w}")
    wide = next((n for n, r in enumerate(rows) if len(r.rstrip()) > w), None)
    if wide is not None:
        raise InputError(f"{path}:{k + 2 + wide}", f"row wider than the declared width {w}")
    if any(ln.strip() for ln in lines[k + 1 + h :]):
        raise InputError(path, f"more rows than the declared height {h}")
    return np.array([[c not in PASSABLE for c in r[:w]] for r in rows], dtype=bool)


def read_movingai_scen(path: str, map_name: str | None = None, shape: tuple[int, int] | None = None):
    """List of (start_x, start_y, goal_x, goal_y). With ``map_name`` (a file name) and ``shape``
    (height, width), every line must name that map and size: a scenario of another map is
    refused."""
    out = []
    for k, ln in enumerate(_read_text(path).splitlines()):
        if not ln.strip() or ln.lower().startswith("version"):
            continue
        parts = ln.split()
        if len(parts) < 8:
            raise InputError(f"{path}:{k + 1}", "a scenario line needs 9 fields")
        try:
            sx, sy, gx, gy = (int(parts[i]) for i in (4, 5, 6, 7))
            sw, sh = int(parts[2]), int(parts[3])
        except ValueError:
            raise InputError(f"{path}:{k + 1}", "map size, start and goal must be integers") from None
        if map_name is not None and os.path.basename(parts[1].replace("\\", "/")) != map_name:
            raise InputError(f"{path}:{k + 1}", f"a scenario of map {parts[1]!r}, not of {map_name!r}")
        if shape is not None and (sh, sw) != tuple(shape):
            raise InputError(f"{path}:{k + 1}", f"a scenario of a {sw} x {sh} map, not {shape[1]} x {shape[0]}")
        out.append((sx, sy, gx, gy))
    return out


def grid_instance(
    blocked: np.ndarray,
    agents: list[tuple[int, int, int, int]],
    radius: float = GRID_RADIUS,
    conflict_model: ConflictModel = "graph",
    meta: dict | None = None,
    source: str = "agents",
) -> Instance:
    h, w = blocked.shape
    vid = -np.ones((h, w), dtype=np.int64)
    free_r, free_c = np.nonzero(~blocked)
    vid[free_r, free_c] = np.arange(len(free_r))
    pos = np.stack([free_c, free_r], axis=1).astype(np.float64)
    edges = []
    for dr, dc in ((0, 1), (1, 0)):
        a = ~blocked[: h - dr, : w - dc] & ~blocked[dr:, dc:]
        r, c = np.nonzero(a)
        u, v = vid[r, c], vid[r + dr, c + dc]
        edges += [np.stack([u, v], 1), np.stack([v, u], 1)]
    rm = Roadmap.from_edges(pos, np.concatenate(edges) if edges else np.zeros((0, 2)), len(pos))
    geom = grid_obstacles(blocked, 1.0, (-0.5, -0.5)) if blocked.any() else shapely.GeometryCollection()
    ws = Workspace.from_geometry((-0.5, -0.5, w - 0.5, h - 0.5), geom)

    def cell(x: int, y: int, field: str) -> int:
        if not (0 <= x < w and 0 <= y < h):
            raise InputError(field, f"cell ({x}, {y}) outside the {w} x {h} map")
        if vid[y, x] < 0:
            raise InputError(field, f"cell ({x}, {y}) is blocked")
        return int(vid[y, x])

    starts = [cell(a[0], a[1], f"{source}[{i}].start") for i, a in enumerate(agents)]
    goals = [cell(a[2], a[3], f"{source}[{i}].goal") for i, a in enumerate(agents)]
    inst = Instance(
        rm,
        ws,
        np.array(starts, dtype=np.int32),
        np.array(goals, dtype=np.int32),
        np.full(len(agents), radius),
        conflict_model,
        {"y_down": True, **(meta or {})},
    )
    return inst.check()


def load_movingai(map_path: str, scen_path: str, num_agents: int, **kw) -> Instance:
    blocked = read_movingai_map(map_path)
    agents = read_movingai_scen(scen_path, os.path.basename(map_path), blocked.shape)
    if num_agents <= 0:
        raise InputError("agents", "need at least one agent")
    if num_agents > len(agents):
        raise InputError("agents", f"the scenario has only {len(agents)} agents, asked for {num_agents}")
    meta = {"source": "movingai", "map": os.path.basename(map_path), "scen": os.path.basename(scen_path)}
    return grid_instance(blocked, agents[:num_agents], meta=meta, source=os.path.basename(scen_path), **kw)


def _yaml_agents(agents, vid) -> tuple[list[int], list[int], list[str]]:
    """The agents' start and goal vertices (``vid``: a vertex name's index) and names."""
    if not isinstance(agents, list) or not agents:
        raise InputError("agents", "need a non-empty list of {name, start, goal}")
    starts, goals, names = [], [], []
    for i, a in enumerate(agents):
        if not isinstance(a, dict) or "start" not in a or "goal" not in a:
            raise InputError(f"agents[{i}]", "needs 'start' and 'goal'")
        starts.append(vid(a["start"], f"agents[{i}].start"))
        goals.append(vid(a["goal"], f"agents[{i}].goal"))
        names.append(str(a.get("name", f"agent{i}")))
    return starts, goals, names


def _yaml_positions(coords, n: int, radius: float) -> np.ndarray:
    """`[n, 2]` the given coordinates, or, without any, the vertices laid on a circle wide enough
    for disks of ``radius`` (only the graph conflict model is meaningful there)."""
    if coords is not None:
        return np.array(coords, dtype=np.float64).reshape(-1, 2)
    ang = 2 * np.pi * np.arange(n) / max(n, 1)
    return np.stack([np.cos(ang), np.sin(ang)], 1) * max(1.0, n * 4 * radius / (2 * np.pi))


def load_lmrp_yaml(path: str, radius: float = 0.1, conflict_model: ConflictModel | None = None) -> Instance:
    """libMultiRobotPlanning roadmap YAML. Without vertex positions the vertices are laid on a
    circle and only the ``graph`` conflict model is meaningful."""
    try:
        doc = yaml.safe_load(_read_text(path))
    except yaml.YAMLError as exc:
        raise InputError(path, f"malformed YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("roadmap"), dict):
        raise InputError("roadmap", "missing")
    rmd = doc["roadmap"]
    if not isinstance(rmd.get("allow_wait_actions", True), bool):
        raise InputError("roadmap.allow_wait_actions", f"true or false, not {rmd.get('allow_wait_actions')!r}")
    if rmd.get("allow_wait_actions", True) is False:
        raise InputError("roadmap.allow_wait_actions", "planners here always allow waits; false is not supported")
    undirected = rmd.get("undirected", True)
    if not isinstance(undirected, bool):
        raise InputError("roadmap.undirected", f"true or false, not {undirected!r}")
    raw_edges = rmd.get("edges")
    if not isinstance(raw_edges, list):
        raise InputError("roadmap.edges", "expected a list of [A, B]")
    verts = rmd.get("vertices")
    names: list[str] = []
    index: dict[str, int] = {}
    coords = []
    if verts is not None:
        if not isinstance(verts, dict):
            raise InputError("roadmap.vertices", "expected a mapping name: [x, y]")
        for name, xy in verts.items():
            if (
                not isinstance(xy, (list, tuple))
                or len(xy) != 2
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in xy)
                or not np.all(np.isfinite(xy))
            ):
                raise InputError(f"roadmap.vertices.{name}", "expected two finite numbers [x, y]")
            index[str(name)] = len(names)
            names.append(str(name))
            coords.append([float(xy[0]), float(xy[1])])

    def vid(name, field: str) -> int:
        key = str(name)
        if key not in index:
            if verts is not None:
                raise InputError(field, f"unknown vertex name {key!r}")
            index[key] = len(names)
            names.append(key)
        return index[key]

    edges = []
    for k, e in enumerate(raw_edges):
        if not isinstance(e, (list, tuple)) or len(e) != 2:
            raise InputError(f"roadmap.edges[{k}]", "expected [A, B]")
        u, v = vid(e[0], f"roadmap.edges[{k}]"), vid(e[1], f"roadmap.edges[{k}]")
        edges.append((u, v))
        if undirected:
            edges.append((v, u))
    starts, goals, agent_names = _yaml_agents(doc.get("agents"), vid)
    n = len(names)
    pos = _yaml_positions(coords if verts is not None else None, n, radius)
    model = conflict_model or "graph"
    if verts is None and model != "graph":
        raise InputError("roadmap.vertices", f"conflict model {model!r} needs vertex positions")
    lo, hi = pos.min(0) - 2 * radius, pos.max(0) + 2 * radius
    ws = Workspace((float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))
    meta = {
        "source": "libMultiRobotPlanning",
        "vertex_names": names,
        "agent_names": agent_names,
        "undirected": undirected,
    }
    inst = Instance(
        Roadmap.from_edges(pos, np.array(edges, dtype=np.int64).reshape(-1, 2), n),
        ws,
        np.array(starts, dtype=np.int32),
        np.array(goals, dtype=np.int32),
        np.full(len(starts), radius),
        model,
        meta,
    )
    return inst.check()


def load_any(path: str, scen: str | None = None, num_agents: int | None = None) -> Instance:
    """Our JSON, a libMultiRobotPlanning YAML, or a MovingAI map (with ``scen`` and ``num_agents``);
    paths may be ``str`` or ``os.PathLike``."""
    import os

    if not isinstance(path, (str, os.PathLike)):
        raise InputError("path", f"a file path, not {type(path).__name__} {path!r}")
    path = os.fspath(path)
    if scen is not None:
        if not isinstance(scen, (str, os.PathLike)):
            raise InputError("scen", f"a file path, not {type(scen).__name__} {scen!r}")
        scen = os.fspath(scen)
    if num_agents is not None:
        num_agents = check_int(num_agents, "num_agents", lo=1)
    low = path.lower()
    if low.endswith(".map"):
        if scen is None or num_agents is None:
            raise InputError("scen", "a MovingAI .map needs --scen FILE and --agents N")
        return load_movingai(path, scen, num_agents)
    if low.endswith((".yaml", ".yml")):
        return load_lmrp_yaml(path)
    return Instance.from_json(read_json(path))


__all__ = [
    "load_any",
    "load_movingai",
    "load_lmrp_yaml",
    "load_instance",
    "read_movingai_map",
    "read_movingai_scen",
    "grid_instance",
]
