"""The one door for instances, as properties: however an instance is made (a user's constructor
call, a mutated JSON, YAML or MovingAI file), no loader or planner raises anything but
``InputError``, and no "solved" result fails the independent validator."""

import dataclasses
import functools
import json
import os
import tempfile

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_io import MAP, SCEN, YAML

from search.errors import InputError
from search.formats import load_any
from search.instance import Instance, random_instance
from search.planners import plan
from search.validate import validate

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
PLANNERS = ("cbs", "focal", "ecbs", "pp")


@functools.cache
def base() -> Instance:
    return random_instance("maze", 3, 5, num_vertices=150)


def _solve_or_refuse(inst) -> None:
    for planner in PLANNERS:
        try:
            r = plan(inst, planner, time_limit=30, node_limit=30)
        except InputError:
            return  # refused at the door (the same for every planner)
        if r.status == "solved":
            rep = validate(inst, r.paths)
            assert rep.ok and rep.flowtime == r.flowtime, (planner, rep.errors[:1])


vertex = st.integers(-3, 160)
number = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5).map(float))


@SETTINGS
@given(
    starts=st.lists(vertex, min_size=0, max_size=4),
    goals=st.lists(vertex, min_size=0, max_size=4),
    radius=number,
    model=st.sampled_from(["swept", "kinematic", "graph", "nonsense"]),
)
def test_hand_built_instances_are_refused_or_solved_validly(starts, goals, radius, model):
    b = base()
    m = len(starts)
    inst = dataclasses.replace(
        b,
        starts=np.array(starts, dtype=np.int64),
        goals=np.array(goals, dtype=np.int64),
        radii=np.full(m, radius, dtype=np.float64),
        conflict_model=model,
    )
    _solve_or_refuse(inst)


json_value = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-5, 200), st.floats(allow_nan=False), st.text(max_size=4)),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=6,
)


def _load(text: str, suffix: str, scen: str | None = None, agents: int | None = None):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "x" + suffix)
        with open(path, "w") as f:
            f.write(text)
        scen_path = None
        if scen is not None:
            scen_path = os.path.join(d, "x.scen")
            with open(scen_path, "w") as f:
                f.write(scen)
        try:
            return load_any(path, scen_path, agents)
        except InputError:
            return None


@SETTINGS
@given(
    key=st.sampled_from(["vertices", "edges", "starts", "goals", "radius", "conflict_model", "workspace", "format"]),
    value=json_value,
    drop=st.booleans(),
)
def test_mutated_json_files_load_cleanly_or_are_refused(key, value, drop):
    d = base().to_json()
    if drop:
        d.pop(key)
    else:
        d[key] = value
    inst = _load(json.dumps(d), ".json")
    if inst is not None:
        _solve_or_refuse(inst)


@SETTINGS
@given(cut=st.integers(0, len(YAML)), junk=st.text(max_size=6))
def test_truncated_or_garbled_yaml_is_refused_or_loads(cut, junk):
    inst = _load(YAML[:cut] + junk, ".yaml")
    if inst is not None:
        _solve_or_refuse(inst)


@SETTINGS
@given(
    map_cut=st.integers(0, len(MAP)),
    scen_cut=st.integers(0, len(SCEN)),
    junk=st.text(alphabet=".@GST\n\t 0123456789", max_size=8),
    agents=st.integers(-1, 4),
)
def test_truncated_or_garbled_movingai_is_refused_or_loads(map_cut, scen_cut, junk, agents):
    inst = _load(MAP[:map_cut] + junk, ".map", SCEN[:scen_cut].replace("t.map", "x.map"), agents)
    if inst is not None:
        _solve_or_refuse(inst)
