"""Conflict selection (search.selection): a ranker only reorders conflicts, so CBS stays optimal;
ICBS's rule as a ranker grows ICBS's own trees; the oracle's scores agree with cardinality; the
linear ranker learns a rule it is shown; bad rankers are refused in one line."""

import json
import math
import os

import numpy as np
import pytest
from oracle import optimal_flowtime
from test_planners import independent_lower_bound, tiny_cases

from search.cbs import ConflictBasedSearch, cbs
from search.choice import ConflictLabels
from search.errors import InputError
from search.instance import random_instance
from search.options import CBSOptions
from search.selection import (
    FEATURES,
    LinearConflictRanker,
    agreement,
    fit_linear_ranker,
    icbs_ranker,
    load_ranker,
    oracle_choice,
    oracle_key,
    ranking_pairs,
)
from search.validate import validate


def _same(a, b):
    """Two results of the same search: status, paths, bound and every counter alike."""
    sa, sb = a.stats.to_json(), b.stats.to_json()
    counters = [k for k in sa if not k.startswith("time_")]
    return (
        a.status == b.status
        and a.paths == b.paths
        and a.lower_bound == b.lower_bound
        and {k: sa[k] for k in counters} == {k: sb[k] for k in counters}
    )


@pytest.mark.parametrize("preset", ["icbs", "strongest"])
def test_icbs_rule_as_a_ranker_grows_the_same_trees(tmp_path, preset):
    path = str(tmp_path / "icbs.json")
    icbs_ranker().save(path)
    grown = 0
    for env, m, seed in (("maze", 12, 5), ("maze", 12, 7), ("box", 6, 1), ("maze", 10, 3)):
        inst = random_instance(env, m, seed)
        kw = dict(options=preset, time_limit=600, node_limit=150)
        a = ConflictBasedSearch(inst, **kw).solve()
        b = ConflictBasedSearch(inst, conflict_ranker=path, **kw).solve()
        assert _same(a, b), (env, m, seed)
        grown += a.stats.nodes_expanded
    assert grown > 100  # trees big enough to have chosen among many conflicts


@pytest.mark.parametrize("model", ["swept", "kinematic", "graph"])
def test_any_ranker_keeps_cbs_optimal_against_joint_state_oracle(tmp_path, model):
    rng = np.random.default_rng(7)
    paths = []
    for k in range(3):  # random weights, the reverse of ICBS's rule among them
        w = rng.normal(size=len(FEATURES)) if k else -icbs_ranker().weights
        p = str(tmp_path / f"r{k}.json")
        LinearConflictRanker(w).save(p)
        paths.append(p)
    paths += ["oracle", "oracle-f", "maze-f"]  # the oracles themselves as the selector; the shipped ranker
    solved = 0
    for inst in tiny_cases(model, 10):
        opt = optimal_flowtime(inst)
        if opt is None or opt - independent_lower_bound(inst) > 5:
            continue
        for p in paths:
            for preset in ("icbs", "strongest"):
                r = cbs(inst, time_limit=600, node_limit=20000, options=preset, conflict_ranker=p)
                assert r.status == "solved" and r.flowtime == opt, (model, p, preset)
                assert validate(inst, r.paths).ok
        solved += 1
    assert solved >= 4


def test_oracle_scores_agree_with_cardinality_under_standard_splits():
    """Standard splitting, an optimal low level: a cardinal conflict raises the cost of both
    children, one that is cardinal for neither agent raises neither (each agent has another
    optimal path), and a semi-cardinal one raises exactly one."""
    seen = set()
    for seed in (5, 7):
        labels = ConflictLabels(40)
        s = ConflictBasedSearch(
            random_instance("maze", 12, seed), options="icbs", split="standard", cat=False, node_limit=40, labels=labels
        )
        s.solve()
        assert labels.records
        for rec in labels.records:
            x, keys = rec["features"], rec["oracle"]
            assert x.shape == (len(keys), len(FEATURES)) and keys.shape == (len(keys), 2)
            for row, (lo, hi) in zip(x, keys):
                card, semi = row[FEATURES.index("cardinal")], row[FEATURES.index("semi_cardinal")]
                if card:
                    assert lo >= 1, (seed, rec["node"])
                elif semi:
                    assert lo == 0 and hi >= 1
                else:
                    assert lo == 0 and hi == 0
                seen.add((card, semi))
    assert len(seen) >= 2


@pytest.mark.parametrize("model", ["swept", "graph"])
def test_lower_bound_oracle_never_claims_more_than_the_optimum(model):
    """The "f" oracle scores a conflict by its children's f (cost, or the agents' bounds plus
    WDG's h). Splitting keeps every solution in some child, so at the root, for every conflict,
    the root's f plus the smaller child's increase is at most the optimal flowtime (the
    joint-state oracle's); and it is never below the cost of the same children (the cost
    oracle's view)."""
    checked = 0
    for inst in tiny_cases(model, 24, agents=(3,)):
        opt = optimal_flowtime(inst)
        if opt is None:
            continue
        logs = {}
        for mode in ("f", "cost"):
            labels = ConflictLabels(1, mode)
            ConflictBasedSearch(inst, options="strongest", node_limit=1, time_limit=600, labels=labels).solve()
            logs[mode] = labels.records
        if not logs["f"]:
            continue  # at most one conflict at the root: nothing chosen
        rec_f, rec_c = logs["f"][0], logs["cost"][0]
        assert rec_f["depth"] == 0 and np.array_equal(rec_f["features"], rec_c["features"])
        for (lo, _), (clo, _) in zip(rec_f["oracle"], rec_c["oracle"]):
            assert rec_f["f"] + lo <= opt, (model, rec_f["f"], lo, opt)
            assert rec_f["f"] + lo >= rec_c["cost"] + clo or clo == math.inf
        checked += 1
    assert checked >= 3


def test_a_ranker_names_its_features_and_older_ones_still_load(tmp_path):
    """A ranker scores only the features it names, in its own order; a file of the first
    fifteen features (rankers fitted before the last three were added) loads and scores as it
    did."""
    from search.selection import FEATURES_V1

    x = np.random.default_rng(1).normal(size=(6, len(FEATURES)))
    names = ("crowd", "cardinal")
    r = LinearConflictRanker([1.0, -2.0], [0.5, 0.0], [2.0, 1.0], features=names)
    p = str(tmp_path / "two.json")
    r.save(p)
    back = load_ranker(p)
    want = (x[:, FEATURES.index("crowd")] - 0.5) / 2.0 - 2.0 * x[:, FEATURES.index("cardinal")]
    assert back.features == names and np.allclose(back.score(x), want)
    w = np.arange(len(FEATURES_V1), dtype=float)
    old = {"kind": "jgt-conflict-ranker", "features": list(FEATURES_V1), "weights": w.tolist()}
    old |= {"mean": [0.0] * len(w), "scale": [1.0] * len(w)}
    p = str(tmp_path / "old.json")
    with open(p, "w") as fh:
        json.dump(old, fh)
    assert np.allclose(load_ranker(p).score(x), x[:, : len(FEATURES_V1)] @ w)
    for bad in (["cardinal", "cardinal"], ["no_such"], []):
        with pytest.raises(InputError):
            LinearConflictRanker(np.zeros(len(bad)), features=bad)


def test_labelling_does_not_change_the_search():
    inst = random_instance("maze", 12, 5)
    a = ConflictBasedSearch(inst, options="strongest", node_limit=60).solve()
    labels = ConflictLabels(25)
    b = ConflictBasedSearch(inst, options="strongest", node_limit=60, labels=labels).solve()
    assert len(labels.records) == 25 and b.stats.time_oracle_s > 0
    assert a.status == b.status and a.lower_bound == b.lower_bound
    assert a.stats.nodes_expanded == b.stats.nodes_expanded and a.stats.bypasses == b.stats.bypasses


def test_oracle_key_counts_missing_children_as_infinite():
    assert oracle_key([0, 2], 2) == (0, 2)
    assert oracle_key([1], 2) == (1, math.inf)
    assert oracle_key([], 2) == (math.inf, math.inf)


def test_oracle_choice_breaks_ties_by_class_then_time():
    assert oracle_choice([(1, 2), (1, 3), (0, 9)], [2, 0, 2]) == 1  # the larger second increase
    assert oracle_choice([(1, 2), (1, 2), (1, 2)], [0, 1, 1]) == 1  # then the class, then the earlier
    assert oracle_choice([(0, 0), (0, 0)], [0, 0]) == 0


def test_linear_ranker_learns_the_rule_it_is_shown():
    """Nodes whose best conflict is the one a hidden linear rule scores highest: the fitted
    ranker picks the oracle's best on held-out nodes."""
    rng = np.random.default_rng(0)
    hidden = rng.normal(size=len(FEATURES))

    def nodes(n):
        out = []
        for _ in range(n):
            x = rng.normal(size=(int(rng.integers(2, 9)), len(FEATURES))) * 3 + 1
            s = x @ hidden
            keys = np.stack([np.round(s, 1), np.zeros(len(s))], axis=1)
            out.append((x, keys))
        return out

    train, test = nodes(300), nodes(200)
    d, owner = ranking_pairs(train)
    tops = [int((k[:, 0] == k[:, 0].max()).sum()) for _, k in train]
    assert len(d) == sum(t * (len(k) - t) for t, (_, k) in zip(tops, train))
    assert owner.max() == len(train) - 1
    r = fit_linear_ranker(train)
    assert agreement(r, test) > 0.9
    assert agreement(LinearConflictRanker(-r.weights, r.mean, r.scale), test) < 0.2
    cos = r.weights / r.scale @ hidden / np.linalg.norm(r.weights / r.scale) / np.linalg.norm(hidden)
    assert cos > 0.95


def test_the_shipped_ranker_is_the_one_measured_and_loads_by_name():
    """search/rankers/maze-f.json is loaded by its name and is the ranker docs/learned.md's sweeps
    ran (experiments/results/conflict-ranker/maze-f.json), feature for feature and weight for weight."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.path.join(root, "experiments", "results", "conflict-ranker", "maze-f.json")
    with open(path) as fh:
        measured = json.load(fh)
    r = load_ranker("maze-f")
    assert r.name == "maze-f" and list(r.features) == measured["features"]
    np.testing.assert_array_equal(r.weights, measured["weights"])
    np.testing.assert_array_equal(r.mean, measured["mean"])
    np.testing.assert_array_equal(r.scale, measured["scale"])
    inst = random_instance("maze", 10, 3)
    named = ConflictBasedSearch(inst, options="strongest", conflict_ranker="maze-f", node_limit=150).solve()
    by_path = ConflictBasedSearch(inst, options="strongest", conflict_ranker=path, node_limit=150).solve()
    assert _same(named, by_path)


def test_a_ranker_round_trips_and_bad_ones_are_refused(tmp_path):
    r = LinearConflictRanker(np.arange(len(FEATURES), dtype=float), np.ones(len(FEATURES)), np.full(len(FEATURES), 2.0))
    p = tmp_path / "r.json"
    r.save(str(p))
    back = load_ranker(str(p))
    x = np.random.default_rng(1).normal(size=(5, len(FEATURES)))
    np.testing.assert_allclose(back.score(x), r.score(x))
    bad = {
        "missing": (None, "no such file"),
        "text": ("not json", "not readable JSON"),
        "kind": (json.dumps({"kind": "x"}), "not a conflict ranker"),
        "features": (json.dumps({**r.to_json(), "features": ["a"]}), "its features"),
        "nan": (json.dumps({**r.to_json(), "weights": [float("nan")] * len(FEATURES)}), "finite"),
        "short": (json.dumps({**r.to_json(), "mean": [0.0]}), "mean"),
        "scale": (json.dumps({**r.to_json(), "scale": [0.0] * len(FEATURES)}), "positive"),
    }
    for name, (text, needle) in bad.items():
        q = tmp_path / f"{name}.json"
        if text is not None:
            q.write_text(text)
        with pytest.raises(InputError, match=needle) as e:
            load_ranker(str(q))
        assert "\n" not in str(e.value)
    with pytest.raises(InputError, match="shipped"):
        load_ranker("no-such-ranker")
    with pytest.raises(InputError, match="needs prioritize"):
        CBSOptions(conflict_ranker=str(p), prioritize=False)
    with pytest.raises(InputError, match="name or a path"):
        CBSOptions(conflict_ranker=3)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="conflict_ranker"):
        cbs(random_instance("maze", 3, 0), conflict_ranker=str(tmp_path / "nope.json"))


def test_label_and_train_commands_resume_and_refuse_bad_input(tmp_path, capsys):
    from experiments.conflict_ranker import main, read_groups

    out = str(tmp_path / "labels")

    def label(instances=2, nodes=5, to=out, *more):
        return ["label", "--env", "maze", "--agents", "10", "--instances", str(instances), "--nodes", str(nodes)] + [
            "--out",
            to,
            "--quiet",
            *more,
        ]

    argv = label()
    assert main(argv) == 0
    recs = read_groups([out])
    assert len(recs) == 2 and all(len(gs) <= 5 for _, gs in recs)
    assert main(argv) == 2 and "--resume" in capsys.readouterr().err  # not empty, no --resume
    assert main(argv + ["--resume"]) == 0 and "0 instances to label (2 kept)" in capsys.readouterr().err
    assert main(label(3, 5, out, "--resume")) == 0 and len(read_groups([out])) == 3
    assert main(label(3, 6, out, "--resume")) == 2 and "other settings" in capsys.readouterr().err
    ranker = str(tmp_path / "r.json")
    assert sum(len(gs) for _, gs in read_groups([out])) >= 2  # these instances have nodes to label
    assert main(["train", "--data", out, "--out", ranker, "--validation", "0"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["instances"] == [3, 0] and report["agreement_train"] == 1.0
    assert load_ranker(ranker).weights.shape == (len(FEATURES),)
    from experiments.conflict_ranker import LABEL_KEYS, LABELS
    from experiments.runs import RunFile

    broken = str(tmp_path / "broken")
    os.makedirs(broken)
    RunFile(broken, LABELS, LABEL_KEYS).append([{"env": "maze", "agents": 10, "k": 0, "seed": 1, "nodes": [{}]}])
    for bad, needle in (
        (["train", "--data", broken, "--out", ranker], "malformed"),
        (["train", "--data", str(tmp_path / "none"), "--out", ranker], "no labels.jsonl.gz"),
        (["train", "--data", out, "--out", ranker, "--validation", "1.5"], "--validation"),
        (label(2, 5, str(tmp_path / "x"), "--ranker", "no-such"), "conflict_ranker"),
        (label(0, 5, str(tmp_path / "y")), "must be in [1, 100000]"),
    ):
        try:
            code = main(bad)
        except SystemExit as exc:  # a usage error (argparse)
            code = exc.code
        assert code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, err


def test_picks_says_what_each_selector_splits_on(tmp_path, capsys):
    """Two hand-made nodes: ICBS's rule takes the cardinal conflict, a ranker that prefers later
    steps the latest one, the oracle the conflict whose children raise the bound most (ties:
    ICBS's class); every share is counted by hand."""
    from experiments.conflict_ranker import CONFIG, LABEL_KEYS, LABELS, main
    from experiments.runs import RunFile
    from search.selection import LinearConflictRanker

    def conflict(cls, step):
        x = [0.0] * len(FEATURES)
        x[FEATURES.index("cardinal")], x[FEATURES.index("semi_cardinal")] = cls == 2, cls == 1
        x[FEATURES.index("step")] = step
        return x

    nodes = [  # (class, step, oracle key) per conflict
        [(2, 3, (0, 0)), (1, 5, (1, 2)), (0, 1, (0, 1))],
        [(1, 2, (0, 1)), (0, 4, (0, 1))],
    ]
    folder = tmp_path / "labels"
    folder.mkdir()
    (folder / CONFIG).write_text(json.dumps({"features": list(FEATURES)}))
    rec = {"env": "maze", "agents": 3, "k": 0, "seed": 1}
    rec["nodes"] = [
        {"depth": 0, "features": [conflict(c, t) for c, t, _ in n], "oracle": [list(k) for _, _, k in n]} for n in nodes
    ]
    RunFile(str(folder), LABELS, LABEL_KEYS).append([rec])
    w = np.zeros(len(FEATURES))
    w[FEATURES.index("step")] = 1.0
    later = str(tmp_path / "later.json")
    LinearConflictRanker(w, name="later").save(later)
    out = tmp_path / "picks.json"
    assert main(["picks", "--data", str(folder), "--ranker", later, "--json", str(out)]) == 0
    got = {r["selector"]: r for r in json.loads(out.read_text())["selectors"]}
    keys = ("agreement", "cardinal", "semi_cardinal", "non_cardinal", "below_best_class", "median_step")
    keys += ("raises_both_children",)
    assert [got["icbs"][k] for k in keys] == [0.5, 0.5, 0.5, 0.0, 0.0, 2.5, 0.0]
    assert [got["later"][k] for k in keys] == [1.0, 0.0, 0.5, 0.5, 1.0, 4.5, 0.5]
    assert [got["oracle"][k] for k in keys] == [1.0, 0.0, 1.0, 0.0, 0.5, 3.5, 0.5]
    capsys.readouterr()
    for bad, needle in (
        (["picks", "--data", str(folder), "--ranker", later, "--held-out", "1.5"], "--held-out"),
        (["picks", "--data", str(folder), "--ranker", str(tmp_path / "none.json")], "conflict_ranker"),
    ):
        assert main(bad) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, err
