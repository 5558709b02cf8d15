"""Workspaces: a bounded 2D region with polygonal obstacles, and vectorised free-space tests.

A disk of radius ``r`` centred at ``p`` is free when it lies inside the bounds and keeps a
distance greater than ``r`` from every obstacle. A segment is free when the segment swept by
the disk (the segment buffered by ``r``) is free. Both tests run on whole arrays at once through
shapely 2's vectorised predicates on a prepared obstacle union.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import numpy as np
import shapely

from search.errors import InputError


@dataclasses.dataclass(frozen=True, eq=False)
class Obstacle:
    """One polygon: exterior ring ``[[x, y], ...]`` and zero or more hole rings."""

    exterior: tuple[tuple[float, float], ...]
    holes: tuple[tuple[tuple[float, float], ...], ...] = ()

    def to_json(self) -> dict:
        return {"exterior": [list(p) for p in self.exterior], "holes": [[list(p) for p in h] for h in self.holes]}

    @staticmethod
    def from_polygon(poly: shapely.Polygon) -> Obstacle:
        ext = tuple((float(x), float(y)) for x, y in poly.exterior.coords)
        holes = tuple(tuple((float(x), float(y)) for x, y in ring.coords) for ring in poly.interiors)
        return Obstacle(ext, holes)


@dataclasses.dataclass(frozen=True, eq=False)
class Workspace:
    """Bounds ``(xmin, ymin, xmax, ymax)`` and obstacle polygons (kept exactly as given)."""

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self):
        xmin, ymin, xmax, ymax = self.bounds
        if not all(np.isfinite(self.bounds)) or not (xmin < xmax and ymin < ymax):
            raise InputError("workspace.bounds", f"need finite xmin < xmax and ymin < ymax, got {list(self.bounds)}")

    @functools.cached_property
    def obstacle_union(self) -> shapely.Geometry:
        polys = []
        for k, ob in enumerate(self.obstacles):
            try:
                poly = shapely.Polygon(ob.exterior, ob.holes)
            except Exception as exc:  # shapely raises several types for bad rings
                raise InputError(f"workspace.obstacles[{k}]", f"not a polygon ({exc})") from None
            if not poly.is_valid:
                poly = shapely.make_valid(poly)
            polys.append(poly)
        union = shapely.union_all(polys) if polys else shapely.GeometryCollection()
        shapely.prepare(union)
        return union

    def _inside_bounds(self, xy: np.ndarray, radius: float) -> np.ndarray:
        xmin, ymin, xmax, ymax = self.bounds
        x, y = xy[..., 0], xy[..., 1]
        return (x - radius >= xmin) & (x + radius <= xmax) & (y - radius >= ymin) & (y + radius <= ymax)

    def points_free(self, xy: np.ndarray, radius: float) -> np.ndarray:
        """``xy``: `[N, 2]` -> `[N]` bool: the disk of ``radius`` at each point is free."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        ok = self._inside_bounds(xy, radius) & np.isfinite(xy).all(axis=1)
        if self.obstacles and ok.any():
            pts = shapely.points(xy[ok])
            ok[ok] = ~shapely.dwithin(self.obstacle_union, pts, radius)
        return ok

    def segments_free(self, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
        """``a``, ``b``: `[N, 2]` segment ends -> `[N]` bool: the swept disk is free.

        Bounds are convex, so a segment stays inside them when both ends do.
        """
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        ok = self._inside_bounds(a, radius) & self._inside_bounds(b, radius)
        if self.obstacles and ok.any():
            lines = shapely.linestrings(np.stack([a[ok], b[ok]], axis=1))
            ok[ok] = ~shapely.dwithin(self.obstacle_union, lines, radius)
        return ok

    def to_json(self) -> dict:
        return {"bounds": list(self.bounds), "obstacles": [o.to_json() for o in self.obstacles]}

    @staticmethod
    def from_json(d: dict) -> Workspace:
        from search.jsonutil import get, ring

        bounds = get(d, "bounds", list, "workspace")
        if len(bounds) != 4:
            raise InputError("workspace.bounds", "need [xmin, ymin, xmax, ymax]")
        try:
            bounds = tuple(float(v) for v in bounds)
        except (TypeError, ValueError):
            raise InputError("workspace.bounds", "need four numbers") from None
        obs = []
        for k, o in enumerate(get(d, "obstacles", list, "workspace", default=[])):
            f = f"workspace.obstacles[{k}]"
            if not isinstance(o, dict):
                raise InputError(f, "need an object with 'exterior' and 'holes'")
            ext = ring(get(o, "exterior", list, f), f + ".exterior")
            holes = tuple(ring(h, f"{f}.holes[{i}]") for i, h in enumerate(get(o, "holes", list, f, default=[])))
            obs.append(Obstacle(ext, holes))
        return Workspace(bounds, tuple(obs))

    @staticmethod
    def from_geometry(bounds: Sequence[float], geom: shapely.Geometry) -> Workspace:
        """Workspace whose obstacles are the polygons of ``geom`` (a polygon or multipolygon)."""
        polys = [g for g in shapely.get_parts(geom) if isinstance(g, shapely.Polygon) and not g.is_empty]
        x0, y0, x1, y1 = (float(v) for v in bounds)
        return Workspace((x0, y0, x1, y1), tuple(Obstacle.from_polygon(p) for p in polys))
