"""One entry point for every planner: ``plan(instance, "cbs" | "focal" | "ecbs" | "pp" | "orca", ...)``."""

from __future__ import annotations

import math

from search.errors import InputError
from search.heuristics import FocalHeuristic, make_heuristic
from search.result import PlanResult

PLANNERS = ("cbs", "focal", "ecbs", "eecbs", "pp", "orca")
DEFAULT_W = {"focal": math.inf, "ecbs": 1.1, "eecbs": 1.1}
# the CBS options each planner takes beyond CBS and focal CBS (which take them all)
TAKES_ONLY = {"ecbs": ("disjoint",), "eecbs": ("disjoint",), "pp": (), "orca": ()}


def plan(
    instance,
    planner: str = "cbs",
    w: float | None = None,
    heuristic: str | FocalHeuristic = "depth-conflicts",
    time_limit: float = 60.0,
    node_limit: int | None = None,
    seed: int = 0,
    record_tree: bool = False,
    **options,
) -> PlanResult:
    """Solve ``instance`` with ``planner``. ``options``: the CBS improvements to switch
    (``cat``, ``prioritize``, ``bypass``, ``disjoint``, ``target``, ``biclique``, ``hybrid``, and
    ``wdg``, ``adaptive`` and ``deeper`` for cbs only; see ``search.cbs.ConflictBasedSearch``),
    for cbs and focal; ecbs and eecbs take ``disjoint``."""
    from search.cbs import OPTIONS

    unknown = set(options) - set(OPTIONS)
    if unknown:
        raise InputError("options", f"unknown {sorted(unknown)}; choose from {list(OPTIONS)}")
    if planner in TAKES_ONLY and set(options) - set(TAKES_ONLY[planner]):
        taken = TAKES_ONLY[planner]
        raise InputError(
            "options", f"{planner} takes {'only ' + repr(list(taken)) if taken else 'none'} of {list(OPTIONS)}"
        )
    for k in ("wdg", "deeper", "adaptive"):
        if options.get(k) and planner != "cbs":
            raise InputError("options", f"{k} is for optimal CBS only")
    if options.get("adaptive") and not options.get("wdg"):
        raise InputError("options", "adaptive reads WDG's two-agent searches: it needs wdg")
    if planner not in PLANNERS:
        raise InputError("planner", f"unknown {planner!r}; choose from {list(PLANNERS)}")
    if w is not None and not (w >= 1):
        raise InputError("w", f"must be >= 1 (or inf), got {w}")
    if time_limit <= 0:
        raise InputError("time_limit", "must be positive")
    kw = dict(time_limit=time_limit, node_limit=node_limit, seed=seed, record_tree=record_tree)
    if planner == "cbs":
        from search.cbs import cbs

        return cbs(instance, **kw, **options)
    if planner == "focal":
        from search.cbs import focal_cbs

        psi = make_heuristic(heuristic) if isinstance(heuristic, str) else heuristic
        return focal_cbs(instance, w=DEFAULT_W["focal"] if w is None else w, psi=psi, **kw, **options)
    if planner == "ecbs":
        from search.ecbs import ecbs

        return ecbs(instance, w=DEFAULT_W["ecbs"] if w is None else w, **kw, **options)
    if planner == "eecbs":
        from search.ecbs import eecbs

        return eecbs(instance, w=DEFAULT_W["eecbs"] if w is None else w, **kw, **options)
    if planner == "pp":
        from search.pp import prioritized_planning

        return prioritized_planning(instance, time_limit=time_limit)
    from search.orca import orca

    return orca(instance, time_limit=time_limit)
