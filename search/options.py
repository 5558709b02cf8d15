"""Every option of the CBS family of planners, declared once.

``CBSOptions`` holds each option with its default and its help line; the presets name the
configurations an experiment reports. Each planner's declaration (``search.registry``) says
which preset it runs when nothing is given and which fields it may change:

- ``paper``: the paper's CBS (no conflict-avoidance tie-break, no prioritisation, no bypass,
  standard splitting);
- ``icbs``: CBS with conflict-avoidance tie-breaking, ICBS prioritisation, bypass and disjoint
  splitting (the default of optimal CBS before ``strongest``; the default of focal CBS);
- ``strongest``: ``icbs`` with the WDG heuristic, target reasoning, adaptive splitting and
  deeper ties: the strongest optimal CBS measured (``docs/planners.md``), the default of
  ``plan(instance, "cbs")``;
- ``ecbs``: what ECBS and EECBS run (their focal low level avoids conflicts itself; MDD
  prioritisation, bypass and target reasoning assume an optimal low level).

Command-line flags, the checks of what applies to which planner and the record written beside
every result all come from the dataclass's fields (``resolve``, ``flags``, ``to_json``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from search import registry
from search.errors import InputError

PlannerName = str  # a name of search.registry.PLANNERS
SplitMode = Literal["standard", "disjoint", "biclique", "hybrid", "adaptive"]
SPLITS: tuple[str, ...] = get_args(SplitMode)
LowLevel = Literal["sipp", "astar"]
DetectorBackend = Literal["numpy", "jax", "auto"]
Core = Literal["compiled", "python"]


def _opt(default, help: str, choices=None):
    # which planners may change a field: each planner's declaration (search.registry) says
    return field(default=default, metadata={"help": help, "choices": choices})


@dataclass(frozen=True)
class CBSOptions:
    """The options of CBS, focal CBS, ECBS and EECBS (``search.cbs.ConflictBasedSearch``)."""

    cat: bool = _opt(True, "low level: among cost-optimal paths, the fewest conflicts with the other agents' paths")
    prioritize: bool = _opt(True, "split on a cardinal conflict first, then a semi-cardinal one (ICBS, by MDDs)")
    bypass: bool = _opt(True, "adopt a child's path when it keeps the cost and has fewer conflicts (ICBS)")
    split: SplitMode = _opt(
        "disjoint",
        "how a conflict is split: standard (two negative constraints), disjoint (a positive and a negative "
        "constraint), biclique (sets of places on both sides), hybrid (disjoint; biclique for a pair split "
        "on often), adaptive (disjoint; biclique for a pair whose WDG two-agent search ran out of nodes; "
        "needs wdg)",
        SPLITS,
    )
    target: bool = _opt(False, "target reasoning: split a conflict with an agent at its goal on its arrival time")
    wdg: bool = _opt(False, "the weighted-dependency-graph heuristic at the high level (optimal CBS)")
    deeper: bool = _opt(False, "ties in OPEN (equal f, equal conflicts) to the deeper node (optimal CBS)")
    wdg_reuse: bool = _opt(True, "WDG: answer a pair from an ancestor's pair of paths where they still fit")
    wdg_pair_cat: bool = _opt(False, "WDG: the conflict-avoidance tie-break inside two-agent searches")
    merge: int = _opt(
        0,
        "meta-agents (MA-CBS, merge and restart): two agents (or an agent and a pair) that have been split "
        "on more than this many times are planned jointly from then on, and the search restarts (0: never)",
    )
    conflict_ranker: str = _opt(
        "",
        "the conflict to split on chosen by a learned ranker (search.selection): a shipped ranker's name or a "
        "JSON file, in place of ICBS's rule (empty: ICBS's rule; needs prioritize)",
    )
    sipp_cache: bool = _opt(True, "keep SIPP's answers and MDDs by the constraints' content (same tree)")
    low_level: LowLevel = _opt(
        "sipp", "the optimal low level: sipp, or space-time A* (the reference)", choices=get_args(LowLevel)
    )
    core: Core = _opt(
        "compiled",
        "the low level's implementation: compiled (search._core) or python (the reference); the same "
        "search either way, node for node",
        get_args(Core),
    )
    detector_backend: DetectorBackend = _opt(
        "numpy", "conflict rows computed by numpy, jax (vmapped kernels) or auto", get_args(DetectorBackend)
    )

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            choices = f.metadata["choices"]
            if choices is not None and v not in choices:
                raise InputError(f.name, f"{v!r} is not one of {', '.join(choices)}")
            if _is_count(f):
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise InputError(f.name, f"must be a whole number >= 0, got {v!r}")
            elif _is_text(f):
                if not isinstance(v, str):
                    raise InputError(f.name, f"must be a name or a path, got {v!r}")
            elif choices is None and not isinstance(v, bool):
                raise InputError(f.name, f"must be true or false, got {v!r}")
        if self.conflict_ranker and not self.prioritize:
            raise InputError(
                "conflict_ranker", "replaces prioritize's rule of which conflict to split on: it needs prioritize"
            )
        if self.split == "adaptive" and not self.wdg:
            raise InputError("split", "adaptive splitting reads WDG's two-agent searches: it needs wdg")

    def replace(self, **changes) -> CBSOptions:
        unknown = set(changes) - set(FIELDS)
        if unknown:
            raise InputError("options", f"unknown {sorted(unknown)}; choose from {list(FIELDS)}")
        return dataclasses.replace(self, **changes)

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, d: dict, base: CBSOptions | None = None) -> CBSOptions:
        """The options a record names: ``base`` (default ``icbs``) with the record's fields.
        Records written before ``split`` was one field name it by four booleans (``disjoint``,
        ``biclique``, ``hybrid``, ``adaptive``; the first of biclique, adaptive, hybrid that is
        set won, else disjoint, else standard; ``disjoint`` was on unless switched off). Records
        written before ``core`` existed ran the Python low level: they read ``core="python"``."""
        if not isinstance(d, dict):
            raise InputError("options", f"not a mapping: {d!r}")
        d = {k: v for k, v in d.items() if k != "preset"}
        d.setdefault("core", "python")
        legacy = {k: bool(d.pop(k)) for k in _LEGACY_SPLITS if k in d}
        if legacy:
            on = [k for k in ("biclique", "adaptive", "hybrid") if legacy.get(k)]
            d["split"] = on[0] if on else ("disjoint" if legacy.get("disjoint", True) else "standard")
        return (base or cls()).replace(**d)

    @property
    def preset(self) -> str | None:
        """The name of the preset these options equal, or None."""
        return next((name for name, p in PRESETS.items() if p == self), None)

    def label(self) -> str:
        """The preset's name, or the fields that differ from the closest preset, ``icbs+wdg``."""
        if self.preset is not None:
            return self.preset
        best = min(PRESETS, key=lambda n: len(_diff(PRESETS[n], self)))
        return best + "".join(f"+{k}={v}" for k, v in _diff(PRESETS[best], self).items())


def _is_count(f) -> bool:
    """A whole-number option (``merge``), not a switch or a choice."""
    return type(f.default) is int


def _is_text(f) -> bool:
    """A free-text option (``conflict_ranker``: a name or a path), not one of fixed choices."""
    return type(f.default) is str and f.metadata["choices"] is None


_LEGACY_SPLITS = ("disjoint", "biclique", "hybrid", "adaptive")
FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(CBSOptions))


def _diff(a: CBSOptions, b: CBSOptions) -> dict:
    return {k: getattr(b, k) for k in FIELDS if getattr(a, k) != getattr(b, k)}


PRESETS: dict[str, CBSOptions] = {
    "paper": CBSOptions(cat=False, prioritize=False, bypass=False, split="standard"),
    "icbs": CBSOptions(),
    "strongest": CBSOptions(wdg=True, target=True, split="adaptive", deeper=True),
    "ecbs": CBSOptions(cat=False, prioritize=False, bypass=False, split="disjoint"),
}
PresetName = Literal["paper", "icbs", "strongest", "ecbs"]


def default_preset() -> dict[str, str]:
    """Each constraint-tree planner's default preset (``search.registry``)."""
    return {n: s.preset for n, s in registry.PLANNERS.items() if s.preset is not None}


def applies(name: str, planner: str) -> bool:
    """Whether option ``name`` may differ from the planner's default for ``planner``."""
    return name in registry.get(planner).option_fields


def check(options: CBSOptions, planner: str) -> CBSOptions:
    """``options`` if ``planner`` can run them, else InputError naming the first field that does
    not apply (planners without a constraint tree take none)."""
    spec = registry.get(planner)
    if spec.preset is None:
        if options != PRESETS["icbs"]:
            raise InputError("options", f"{planner} has no constraint tree: it takes no CBS option")
        return options
    base = PRESETS[spec.preset]
    for k in _diff(base, options):
        _must_apply(k, planner)
    if spec.splits is not None and options.split not in spec.splits:
        if options.split == "adaptive":
            raise InputError("split", "adaptive needs wdg, which is for optimal CBS only")
        raise InputError("split", f"{planner} splits {' or '.join(spec.splits)}, not {options.split}")
    return options


def _must_apply(name: str, planner: str) -> None:
    if not applies(name, planner):
        only = ", ".join(n for n, s in registry.PLANNERS.items() if name in s.option_fields)
        raise InputError(name, f"does not apply to {planner} (only to {only})")


def resolve(planner: str, options: CBSOptions | str | None = None, **changes) -> CBSOptions:
    """The options ``planner`` runs: ``options`` (a preset's name, a ``CBSOptions``, or None for
    the planner's default preset) with ``changes`` applied, checked against what applies."""
    spec = registry.get(planner)
    if spec.preset is None and (changes or options is not None):
        field_ = next(iter(changes), "options")
        raise InputError(field_, f"does not apply to {planner}: it has no constraint tree, so it takes no CBS option")
    if options is None:
        if spec.preset is None:
            return PRESETS["icbs"]
        options = spec.preset
    if isinstance(options, str):
        if options not in PRESETS:
            raise InputError("preset", f"unknown {options!r}; choose from {', '.join(PRESETS)}")
        options = PRESETS[options]
    if not isinstance(options, CBSOptions):
        raise InputError("options", f"a preset's name or a CBSOptions, not {type(options).__name__}")
    for k in changes:  # asked for by name: refused where it does not apply, even at its default
        if k in FIELDS:
            _must_apply(k, planner)
    return check(options.replace(**changes) if changes else options, planner)


def record(options: CBSOptions, planner: str) -> dict | None:
    """What a result records of its options: None for planners without a constraint tree."""
    if not registry.get(planner).has_tree:
        return None
    return {"preset": options.preset, **options.to_json()}


# ---- command-line flags ------------------------------------------------------------------
def add_flags(p, planners: tuple[str, ...] | None = None, preset: bool = True) -> None:
    """``--preset`` (with ``preset``) and one flag per option (``--split MODE``, ``--cat/--no-cat``,
    ...), each defaulting to None ("as the preset says"), for the options that apply to any of
    ``planners`` (default: every planner with a constraint tree)."""
    import argparse

    presets = default_preset()
    planners = tuple(presets) if planners is None else planners
    g = p.add_argument_group(
        "CBS options (default: each planner's preset, " + ", ".join(f"{k} {v}" for k, v in presets.items()) + ")"
    )
    if preset:
        g.add_argument("--preset", choices=list(PRESETS), help="the named configuration to start from")
    for f in dataclasses.fields(CBSOptions):
        if not any(applies(f.name, n) for n in planners):
            continue
        flag = "--" + f.name.replace("_", "-")
        preset_says = ", ".join(f"{n} {getattr(o, f.name)}" for n, o in PRESETS.items() if n != "ecbs")
        help_ = f"{f.metadata['help']} [{preset_says}]"
        if _is_count(f):
            g.add_argument(flag, type=int, metavar="N", default=None, help=help_)
        elif _is_text(f):
            g.add_argument(flag, metavar="NAME", default=None, help=help_)
        elif f.metadata["choices"] is None:
            g.add_argument(flag, action=argparse.BooleanOptionalAction, default=None, help=help_)
        else:
            g.add_argument(flag, choices=list(f.metadata["choices"]), default=None, help=help_)
    if preset:
        g.add_argument(
            "--paper-cbs",
            action="store_true",
            help="the paper's CBS (the same as --preset paper; kept for old scripts)",
        )


def option_from_text(name: str, text: str):
    """One option's value from text (``"merge", "3"`` -> 3; switches take true/false, on/off,
    yes/no or 1/0); InputError for an unknown option or a value of the wrong kind."""
    if name not in FIELDS:
        raise InputError(name, f"no such CBS option; choose from {', '.join(FIELDS)}")
    f = CBSOptions.__dataclass_fields__[name]
    if _is_count(f):
        try:
            return int(text)
        except ValueError:
            raise InputError(name, f"a whole number expected, got {text!r}") from None
    if _is_text(f):
        return text
    if f.metadata["choices"] is None:
        low = text.lower()
        if low in ("true", "on", "yes", "1"):
            return True
        if low in ("false", "off", "no", "0"):
            return False
        raise InputError(name, f"true or false expected, got {text!r}")
    if text not in f.metadata["choices"]:
        raise InputError(name, f"{text!r} is not one of {', '.join(f.metadata['choices'])}")
    return text


def changes(a) -> dict:
    """The option fields the flags of ``add_flags`` set (those left at None are not)."""
    return {k: getattr(a, k) for k in FIELDS if getattr(a, k, None) is not None}


def from_flags(a, planner: str, default: str | None = None) -> CBSOptions | None:
    """The options the flags of ``add_flags`` give ``planner`` (``default``: the preset without
    ``--preset``, else the planner's own); InputError naming the flag that does not apply."""
    preset = getattr(a, "preset", None)
    if getattr(a, "paper_cbs", False):
        if preset not in (None, "paper"):
            raise InputError("--paper-cbs", f"contradicts --preset {preset}")
        preset = "paper"
    preset = preset or default
    spec = registry.PLANNERS.get(planner)
    if spec is not None and not spec.has_tree and preset is None and not changes(a):
        return None  # PP and ORCA: nothing given, nothing to pass on
    try:
        return resolve(planner, preset, **changes(a))
    except InputError as exc:
        flag = "--" + exc.field.replace("_", "-") if exc.field in FIELDS else "--preset"
        raise InputError(flag, exc.message) from None


__all__ = [
    "CBSOptions",
    "FIELDS",
    "PRESETS",
    "SPLITS",
    "PlannerName",
    "PresetName",
    "SplitMode",
    "add_flags",
    "applies",
    "changes",
    "check",
    "default_preset",
    "from_flags",
    "option_from_text",
    "record",
    "resolve",
]
