"""How a planner is drawn in every figure: one colour, marker and line style per planner family
(a library module: ``experiments.figures`` and ``benchmarks.report`` share it)."""

from __future__ import annotations

# one colour, marker and line style per planner family, the same in every figure
_FAMILIES = [
    "cbs",
    "ecbs",
    "eecbs",
    "depth-conflicts",
    "depth-random",
    "conflicts",
    "gt",
    "gt-phi",
    "paper",
    "linear",
    "pp",
    "orca",
    "lacam",
]
_MARKERS = "osD^v<>ph*XPd"


_COLORS = [
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#393b79",
    "#637939",
    "#000000",
]  # one per family in _FAMILIES
_EXTRA = ["#e7298a", "#66a61e", "#a6761d", "#1b9e77", "#d95f02", "#7570b3", "#e6ab02", "#666666"]


def planner_style(spec: str) -> dict:
    """Matplotlib style of a sweep spec (``name@w``, ``name`` possibly ``family:model``): the
    colour by name (fixed for the known ones, else a stable hash into a second palette), the
    marker by family, a dashed line and a lighter colour for a finite bound w."""
    import zlib

    from matplotlib.colors import to_rgb

    name, _, w = spec.partition("@")
    fam = name.split(":")[0]
    if name in _FAMILIES or fam == "cbs":  # CBS under any preset keeps CBS's colour
        color = _COLORS[_FAMILIES.index(fam if fam == "cbs" else name)]
    else:
        color = _EXTRA[zlib.crc32(name.encode()) % len(_EXTRA)]
    m = _FAMILIES.index(fam) if fam in _FAMILIES else zlib.crc32(fam.encode())
    finite = w.split(":")[0] not in ("", "inf")
    rgb = to_rgb(color)
    if finite and fam != "ecbs" and fam != "eecbs":  # the same planner at a finite w: lighter, dashed
        rgb = tuple(0.55 * c + 0.45 for c in rgb)
    return {"color": rgb, "marker": _MARKERS[m % len(_MARKERS)], "linestyle": "--" if finite else "-", "markersize": 4}
