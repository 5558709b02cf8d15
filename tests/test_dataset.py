"""Training data: labels, storage, resumable and parallel generation, loader, bad arguments."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from experiments import generate_data
from jgt.dataset import (
    batches,
    label_tree,
    quarter_bucket,
    read_manifest,
    read_shard,
    read_split,
    split_indices,
    stats,
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ARGS = [
    "--env",
    "maze",
    "--agents",
    "2",
    "5",
    "--seed",
    "3",
    "--time-limit",
    "600",
    "--node-limit",
    "300",
    "--vertices",
    "200",
    "--quiet",
]


def test_labels_on_a_hand_built_tree():
    #        0
    #      /   \
    #     1     2
    #    / \   / \
    #   3   4 5   6
    #  / \
    # 7   8        solution: 8
    parents = [None, 0, 0, 1, 1, 2, 2, 3, 3]
    pos, neg = label_tree(parents, 8)
    assert pos == [0, 1, 3, 8]
    assert neg == [2, 4, 7]
    # every positive's chain reaches the root through positives; no negative is an ancestor of 8
    anc = {0, 1, 3, 8}
    for p in pos:
        n = p
        while n is not None:
            assert n in pos
            n = parents[n]
    assert not anc & set(neg)


def dataset_arrays(d):
    out = {}
    for f in sorted(os.listdir(d)):
        if f.endswith(".npz"):
            s = read_shard(os.path.join(d, f))
            out[f] = {k: v for k, v in vars(s).items()}
        elif f.endswith(".skip.json"):
            out[f] = json.loads(open(os.path.join(d, f)).read())
    return out


def assert_same_dataset(a, b):
    da, db = dataset_arrays(a), dataset_arrays(b)
    assert sorted(da) == sorted(db) and da
    for k in da:
        if isinstance(da[k], dict) and "paths" in da[k]:
            for field, v in da[k].items():
                if isinstance(v, np.ndarray):
                    np.testing.assert_array_equal(v, db[k][field])
                else:
                    assert v == db[k][field]
        else:
            assert da[k] == db[k]


def test_generation_storage_and_labels(tmp_path):
    out = tmp_path / "d"
    assert generate_data.main(ARGS + ["--instances", "5", "--out", str(out)]) == 0
    man = read_manifest(str(out))
    st = stats(str(out))
    assert man["counts"]["instances"] == 5 == st["instances"]
    assert st["samples"] == st["positives"] + st["negatives"] > 0
    for f in sorted(out.glob("inst-*.npz")):
        s = read_shard(str(f))
        ids = list(s.node_id)
        parent = dict(zip(ids, s.parent_id))
        pos = set(s.node_id[s.positive].tolist())
        # the deepest positive is the solution; every positive's chain is positive back to the root
        sol = int(s.node_id[s.positive][np.argmax(s.depth[s.positive])])
        chain = []
        n = sol
        while n != -1:
            chain.append(n)
            n = int(parent[n])
        assert set(chain) == pos
        for nid, p, lab in zip(s.node_id, s.parent_id, s.positive):
            if not lab:
                assert int(p) in pos and int(nid) not in chain
        assert s.paths.shape[0] == len(s.positive) and s.paths.shape[1] == s.num_agents
        assert (s.paths[:, :, 0] == s.starts[None]).all() and (s.paths[:, :, -1] == s.goals[None]).all()


def test_same_seed_same_dataset_and_resume_equals_uninterrupted(tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    assert generate_data.main(ARGS + ["--instances", "6", "--out", str(full)]) == 0
    assert generate_data.main(ARGS + ["--instances", "3", "--out", str(part)]) == 0
    assert generate_data.main(ARGS + ["--instances", "6", "--out", str(part), "--resume"]) == 0
    assert_same_dataset(full, part)


def _with_node_limit(n: int) -> list[str]:
    k = ARGS.index("--node-limit")
    return ARGS[: k + 1] + [str(n)] + ARGS[k + 2 :]


def test_resume_with_a_larger_limit_retries_only_the_stopped_instances(tmp_path, capsys):
    """Instances stopped by a small node limit are run again under a larger one; the dataset
    then equals a run made with the larger limit from the start. A smaller limit is refused."""
    ref, run = tmp_path / "ref", tmp_path / "run"
    assert generate_data.main(_with_node_limit(300) + ["--instances", "6", "--out", str(ref)]) == 0
    assert generate_data.main(_with_node_limit(2) + ["--instances", "6", "--out", str(run)]) == 0
    stopped = sorted(run.glob("*.skip.json"))
    assert stopped and all(json.loads(f.read_text())["status"] == "node_limit" for f in stopped)
    assert read_manifest(str(run))["counts"]["unsolved_by_limit"] == {"node_limit@2": len(stopped)}
    kept = {f.name: f.stat().st_mtime_ns for f in run.glob("*.npz")}
    assert generate_data.main(_with_node_limit(300) + ["--instances", "6", "--out", str(run), "--resume"]) == 0
    assert_same_dataset(ref, run)
    assert sorted(f.name for f in run.glob("*.skip.json")) == sorted(f.name for f in ref.glob("*.skip.json"))
    assert all((run / name).stat().st_mtime_ns == t for name, t in kept.items())  # not redone
    assert read_manifest(str(run))["config"]["node_limit"] == 300
    left = read_manifest(str(run))["counts"]["unsolved_by_limit"]
    assert set(left) <= {"node_limit@300"} and sum(left.values()) == len(list(run.glob("*.skip.json")))
    capsys.readouterr()
    assert generate_data.main(_with_node_limit(100) + ["--instances", "6", "--out", str(run), "--resume"]) == 2
    assert "only a larger one" in capsys.readouterr().err
    assert read_manifest(str(run))["config"]["node_limit"] == 300


def test_killed_run_resumes_to_the_same_dataset(tmp_path):
    ref, run = tmp_path / "ref", tmp_path / "run"
    args = [
        "--env",
        "maze",
        "--agents",
        "4",
        "7",
        "--seed",
        "1",
        "--time-limit",
        "600",
        "--node-limit",
        "400",
        "--vertices",
        "400",
        "--instances",
        "8",
        "--quiet",
    ]
    assert generate_data.main(args + ["--out", str(ref)]) == 0
    p = subprocess.Popen(
        [sys.executable, "-m", "experiments.generate_data", *args, "--out", str(run)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 60
    while time.time() < deadline and len(list(run.glob("inst-*"))) < 2 and p.poll() is None:
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    assert p.wait() == -signal.SIGKILL  # killed while running, not after it had finished
    done = len(list(run.glob("inst-*")))
    assert 2 <= done < len(list(ref.glob("inst-*"))), done  # mid-run: some instances written, not all
    assert generate_data.main(args + ["--out", str(run), "--resume"]) == 0
    assert_same_dataset(ref, run)
    # a temporary file the kill left is never taken for data: the folders hold the same files
    # but for temporaries
    names = lambda d: sorted(p.name for p in d.iterdir() if not p.name.startswith(".tmp-"))
    assert names(run) == names(ref)


@pytest.mark.slow
def test_dask_local_cluster_equals_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    local, dask = tmp_path / "local", tmp_path / "dask"
    assert generate_data.main(ARGS + ["--instances", "4", "--out", str(local), "--workers", "1"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        assert (
            generate_data.main(ARGS + ["--instances", "4", "--out", str(dask), "--scheduler", c.scheduler_address]) == 0
        )
    assert_same_dataset(local, dask)


def test_process_pool_equals_local_run(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert generate_data.main(ARGS + ["--instances", "4", "--out", str(a)]) == 0
    assert generate_data.main(ARGS + ["--instances", "4", "--out", str(b), "--workers", "2"]) == 0
    assert_same_dataset(a, b)


@pytest.mark.parametrize(
    "extra",
    [
        ["--instances", "0"],
        ["--agents", "5", "2"],
        ["--time-limit", "-1"],
        ["--workers", "0"],
    ],
)
def test_bad_arguments_exit_2(tmp_path, extra, capsys):
    args = ARGS + ["--instances", "2", "--out", str(tmp_path / "x")] + extra
    with pytest.raises(SystemExit) as e:
        generate_data.main(args)
    assert e.value.code == 2
    assert not (tmp_path / "x").exists()


def test_non_empty_directory_without_resume_is_untouched(tmp_path, capsys):
    d = tmp_path / "d"
    d.mkdir()
    (d / "keep.txt").write_text("mine")
    assert generate_data.main(ARGS + ["--instances", "2", "--out", str(d)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert sorted(os.listdir(d)) == ["keep.txt"]


def test_loader_batches_by_instance(tmp_path):
    d = tmp_path / "d"
    assert generate_data.main(ARGS + ["--instances", "10", "--out", str(d)]) == 0
    parts = split_indices(range(10), 0)
    assert sorted(sum(parts.values(), [])) == list(range(10))
    assert not set(parts["train"]) & set(parts["test"])
    train = read_split(str(d), "train")
    solved = {int(f.name[5:11]) for f in d.glob("inst-*.npz")}
    assert {s.index for s in train} == set(parts["train"]) & solved
    b1 = list(batches(train, np.random.default_rng(0), instances_per_batch=2))
    b2 = list(batches(train, np.random.default_rng(0), instances_per_batch=2))
    for x, y in zip(b1, b2):
        for k in x:
            np.testing.assert_array_equal(x[k], y[k])
    for b in b1:
        k, s, m, t = b["paths"].shape
        assert (s & (s - 1)) == 0 and m % 4 == 0 and t % 16 == 0
        assert b["positions"].shape[1] % 256 == 0
        real_edges = b["edge_mask"].sum(axis=1).max()
        assert b["senders"].shape[1] == quarter_bucket(int(real_edges), 1024) >= real_edges
        # padded time steps repeat the goal; each sample's horizon is its own last arrival
        for g in range(k):
            for j in np.nonzero(b["sample_mask"][g])[0]:
                tt = b["time_mask"][g, j].sum()
                assert b["time_mask"][g, j, :tt].all()
                assert (b["paths"][g, j, :, tt:] == b["paths"][g, j, :, tt - 1 : tt]).all()
                real = b["agent_mask"][g]
                assert tt == 1 or (b["paths"][g, j, real, tt - 2] != b["paths"][g, j, real, tt - 1]).any()


def test_quarter_bucket_pads_edges_at_most_a_quarter():
    assert [quarter_bucket(n, 8192) for n in (1, 8192, 8193, 10240, 10241, 31191, 33000, 65536)] == [
        8192,
        8192,
        10240,
        10240,
        12288,
        32768,
        40960,
        65536,
    ]
    sizes = {quarter_bucket(n, 1024) for n in range(1, 2**16 + 1)}
    assert len([b for b in sizes if 2**15 < b <= 2**16]) == 4  # four shapes per doubling
    for n in (1025, 3000, 20001, 40000):
        assert n <= quarter_bucket(n, 1024) <= 1.25 * n


def test_unpad_inverts_pad():
    from jgt.dataset import arrival_steps, pad_solution, unpad_solution

    sol = [[4, 5, 6], [7], [1, 2, 1, 1, 3]]
    padded = pad_solution(sol, 8)
    assert arrival_steps(padded).tolist() == [2, 0, 4]
    assert unpad_solution(padded) == sol


def test_pack_and_unpack_rebuild_the_same_dataset(tmp_path, capsys):
    """A packed dataset (samples and fingerprints, no roadmaps) unpacks to the same shards, skip
    markers and manifest; a roadmap that rebuilds differently is refused, naming the instance."""
    from experiments import pack_data

    ref = tmp_path / "ref"
    assert generate_data.main(_with_node_limit(2) + ["--instances", "6", "--out", str(ref)]) == 0
    assert list(ref.glob("*.skip.json")) and list(ref.glob("*.npz"))  # both kinds to carry over
    packed = tmp_path / "d.npz"
    assert pack_data.main(["pack", str(ref), str(packed)]) == 0
    assert packed.stat().st_size < sum(f.stat().st_size for f in ref.glob("*.npz")) / 3
    out = tmp_path / "out"
    assert pack_data.main(["unpack", str(packed), str(out), "--workers", "2"]) == 0
    assert_same_dataset(ref, out)
    assert read_manifest(str(out)) == read_manifest(str(ref))
    capsys.readouterr()
    assert pack_data.main(["unpack", str(packed), str(out)]) == 2  # not empty
    assert "not empty" in capsys.readouterr().err
    # another roadmap under the same seed: the fingerprint no longer matches
    z = dict(np.load(packed))
    header = json.loads(z["header"].tobytes().decode())
    header["shards"][0]["fingerprint"] = "0" * 64
    z["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez_compressed(tmp_path / "bad.npz", **z)
    assert pack_data.main(["unpack", str(tmp_path / "bad.npz"), str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err
    assert f"instance {header['shards'][0]['index']}" in err and "different roadmap" in err
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    assert pack_data.main(["unpack", str(tmp_path / "junk.npz"), str(tmp_path / "o3")]) == 2
    assert "unreadable packed dataset" in capsys.readouterr().err


def test_focal_trees_keep_the_search_with_the_fewest_expansions(tmp_path):
    """--focal depth-random --focal-runs 3: each shard is the tree of the seeded focal search
    (w = inf) that expanded the fewest nodes, labelled along its chain to the solution."""
    import math

    from search.cbs import focal_cbs
    from search.heuristics import DepthRandom
    from search.instance import random_instance

    out = tmp_path / "f"
    args = ARGS + ["--instances", "4", "--out", str(out), "--focal", "depth-random", "--focal-runs", "3"]
    assert generate_data.main(args) == 0
    assert read_manifest(str(out))["config"]["focal"] == "depth-random"
    checked = 0
    for f in sorted(out.glob("inst-*.npz")):
        s = read_shard(str(f))
        inst = random_instance("maze", s.num_agents, int(s.meta["seed"]), 200)
        runs = [
            focal_cbs(inst, w=math.inf, psi=DepthRandom(), seed=k, node_limit=300, time_limit=600) for k in range(3)
        ]
        fewest = min(r.stats.nodes_expanded for r in runs if r.status == "solved")
        assert s.meta["nodes_expanded"] == fewest
        assert s.meta["flowtime"] in {r.flowtime for r in runs if r.stats.nodes_expanded == fewest}
        checked += len({r.stats.nodes_expanded for r in runs}) > 1  # the choice mattered
    assert checked >= 1
    with pytest.raises(SystemExit) as e:  # several runs only where they can differ: with --focal
        generate_data.main(ARGS + ["--instances", "2", "--out", str(tmp_path / "g"), "--focal-runs", "2"])
    assert e.value.code == 2


@pytest.mark.slow
def test_focal_checkpoint_adds_the_learned_search_and_fails_early_on_a_bad_checkpoint(tmp_path, capsys):
    """--focal-checkpoint: one more search per instance, guided by the learned (-depth, phi); the
    shard is the fewest-expansion solved one of the hand-made and the learned searches. A missing
    checkpoint is a one-line error before any instance runs."""
    import math

    from helpers import tiny_checkpoint

    from jgt.heuristic import load_heuristic
    from jgt.model import ModelConfig
    from search.cbs import focal_cbs
    from search.heuristics import DepthRandom
    from search.instance import random_instance

    ck = tiny_checkpoint(tmp_path / "lin", ModelConfig(arch="linear"))
    out = tmp_path / "f"
    args = ARGS + ["--instances", "4", "--out", str(out), "--focal", "depth-random", "--focal-checkpoint", ck]
    assert generate_data.main(args) == 0
    assert read_manifest(str(out))["config"]["focal_checkpoint"] == os.path.join("..", "lin")
    learned = load_heuristic(ck)
    for f in sorted(out.glob("inst-*.npz")):
        s = read_shard(str(f))
        inst = random_instance("maze", s.num_agents, int(s.meta["seed"]), 200)
        kw = dict(w=math.inf, node_limit=300, time_limit=600)
        hand = focal_cbs(inst, psi=DepthRandom(), seed=0, **kw)
        mine = focal_cbs(inst, psi=learned, seed=0, **kw)
        runs = [r for r in (hand, mine) if r.status == "solved"]
        assert s.meta["nodes_expanded"] == min(r.stats.nodes_expanded for r in runs)
    assert len(list(out.glob("inst-*.npz"))) >= 3
    bad = ARGS + ["--instances", "2", "--out", str(tmp_path / "g"), "--focal", "depth-random"]
    assert generate_data.main(bad + ["--focal-checkpoint", str(tmp_path / "nowhere")]) == 2
    assert "nowhere" in capsys.readouterr().err and not any((tmp_path / "g").glob("inst-*"))
    with pytest.raises(SystemExit) as e:
        generate_data.main(ARGS + ["--instances", "2", "--out", str(tmp_path / "h"), "--focal-checkpoint", ck])
    assert e.value.code == 2


@pytest.mark.parametrize("planner", ["ecbs", "eecbs"])
def test_bounded_trees_label_the_chain_of_ecbs_and_eecbs(tmp_path, planner):
    """--bounded ecbs|eecbs --w W: each shard is the recorded tree of that search at bound W (its
    flowtime within W of the bound it proved). --labels chain: labelled along its chain to the
    solution (every positive but the root has a positive parent, every negative's parent is
    positive). --labels focal (the default): groups of one chain node and others FOCAL held when
    the search selected from it; every group's positive is on the chain, its negatives are not."""
    from search.ecbs import ECBS, EECBS
    from search.instance import random_instance

    grouped = 0
    for labels in ("chain", "focal"):
        out = tmp_path / f"{planner}-{labels}"
        args = ARGS + ["--instances", "4", "--out", str(out), "--bounded", planner, "--w", "1.2"]
        assert generate_data.main(args + (["--labels", "chain"] if labels == "chain" else [])) == 0
        cfg = read_manifest(str(out))["config"]
        assert cfg["bounded"] == planner and cfg["w"] == 1.2 and cfg["cbs_options"]["split"] == "disjoint"
        assert cfg["labels"] == labels
        shards = sorted(out.glob("inst-*.npz"))
        assert len(shards) >= 3
        negatives = 0
        for f in shards:
            s = read_shard(str(f))
            inst = random_instance("maze", s.num_agents, int(s.meta["seed"]), 200)
            cls = ECBS if planner == "ecbs" else EECBS
            r = cls(inst, w=1.2, node_limit=300, time_limit=600, record_tree=True).solve()
            assert s.meta["nodes_expanded"] == r.stats.nodes_expanded and s.meta["flowtime"] == r.flowtime
            assert r.flowtime <= 1.2 * s.meta["lower_bound"] + 1e-9
            recs = r.tree.records()
            assert s.lower_bound.tolist() == [recs[int(k)]["lower_bound"] for k in s.node_id]
            assert s.agent.tolist() == [recs[int(k)]["agent"] for k in s.node_id]
            if labels == "chain":
                assert s.group is None
                ids = {int(k): bool(p) for k, p in zip(s.node_id, s.positive)}
                for k, parent, pos in zip(s.node_id, s.parent_id, s.positive):
                    assert parent == -1 or ids[int(parent)], (f, k)
                    assert pos or parent != -1
            else:
                chain = set(r.tree.chain())
                for g in np.unique(s.group):
                    members = s.node_id[s.group == g]
                    assert s.positive[s.group == g].sum() == 1 and len(members) == len(set(members.tolist()))
                    for k, pos in zip(members, s.positive[s.group == g]):
                        assert (int(k) in chain) == bool(pos)
                grouped += len(np.unique(s.group))
            negatives += int((~s.positive).sum())
        assert negatives >= 1  # a tree with a choice in it
    assert grouped >= 1
    # FOCAL labels pack and unpack whole (groups, lower bounds, agents), and the loader keeps groups whole
    from experiments import pack_data

    focal = tmp_path / f"{planner}-focal"
    assert pack_data.main(["pack", str(focal), str(tmp_path / "f.npz")]) == 0
    assert pack_data.main(["unpack", str(tmp_path / "f.npz"), str(tmp_path / "f-out")]) == 0
    assert_same_dataset(focal, tmp_path / "f-out")
    shards = [read_shard(str(f)) for f in sorted(focal.glob("inst-*.npz"))]
    shards = [x for x in shards if len(x.positive)]  # (as training keeps only shards with pairs)
    from jgt.dataset import _draw

    rows = 0
    for b in batches(shards, np.random.default_rng(0), 2, max_samples=4):
        for k, s in enumerate(b["group"]):
            got = s[b["sample_mask"][k]]
            rows += bool(len(got))  # (the last batch may hold padding)
            assert (got >= 0).all() and len(got) <= max(4, np.bincount(got).max(initial=0))
    assert rows == len(shards)
    rng = np.random.default_rng(1)
    for x in shards:
        idx = _draw(x, rng, 4)
        kept, counts = np.unique(x.group[idx], return_counts=True)
        assert len(kept) >= 1 and (len(idx) <= 4 or len(kept) == 1)
        assert all(n == (x.group == g).sum() for g, n in zip(kept, counts))  # whole groups
    for bad in (["--bounded", planner], ["--w", "1.1"], ["--bounded", planner, "--w", "0.5"], ["--labels", "focal"]):
        with pytest.raises(SystemExit) as e:
            generate_data.main(ARGS + ["--instances", "2", "--out", str(tmp_path / "g")] + bad)
        assert e.value.code == 2


@pytest.mark.parametrize("planner", ["ecbs", "eecbs"])
def test_focal_log_holds_what_focal_held_when_the_search_chose(planner):
    """The FOCAL log of a recorded ECBS / EECBS search: at every selection from FOCAL, the node
    selected is in FOCAL and is the least by the search's own order (conflicting pairs, cost,
    then id) among what the log says FOCAL held, every member was generated before and not yet
    closed, and (ECBS) its cost is within w of the final lower bound (the bound only rises). FOCAL
    labels drawn from it keep at most K negatives a group, the selected node among them."""
    from jgt.dataset import focal_samples_from_tree
    from search.ecbs import ECBS, EECBS
    from search.instance import random_instance

    cls = ECBS if planner == "ecbs" else EECBS
    checked = wrong = 0
    for seed in range(12):
        inst = random_instance("maze", 14, seed, 200)
        r = cls(inst, w=1.1, record_tree=True, node_limit=400, time_limit=600).solve()
        log, nodes = r.tree.focal, r.tree.nodes
        closed_at = dict(log.leave)
        for step, picked in log.picks:
            held = log.members(step).tolist()
            assert picked in held
            key = {k: (nodes[k].num_conflicts, nodes[k].cost, k) for k in held}
            assert min(held, key=key.__getitem__) == picked, (seed, step)
            for k in held:
                assert closed_at.get(k, step) >= step
                # ECBS's FOCAL is bounded by cost (EECBS's by f-hat: a member may cost more)
                assert planner == "eecbs" or nodes[k].cost <= 1.1 * r.lower_bound + 1e-9
            checked += 1
        if r.status == "solved":
            s = focal_samples_from_tree(r.tree, negatives=2, groups=3, seed=0)
            if len(s["group"]):
                assert np.bincount(s["group"]).max() <= 3 and s["group"].max() < 3
                chain = set(r.tree.chain())
                wrong += sum(1 for _, k in log.picks if k not in chain)
    assert checked >= 30 and wrong >= 1  # some selections, and some off the chain


def test_bounded_dagger_labels_the_search_with_fewer_expansions():
    """``bounded_tree`` with a checkpoint: of ECBS's own order and the learned one, the solved
    search with fewer expansions labels (on ties the one ``ties`` names), and says which it was."""
    from experiments.generate_data import bounded_tree
    from jgt.heuristic import load_heuristic
    from search.ecbs import ECBS

    ck = os.path.join(ROOT, "experiments/results/ecbs-focal/maze-ecbs-focal-linear")
    from search.instance import random_instance

    kw = dict(record_tree=True, node_limit=300, time_limit=600)
    seen = set()
    for seed in (3, 5, 11):  # Maze 16: one tie, two where the learned order expands fewer
        inst = random_instance("maze", 16, seed, 600)
        own = ECBS(inst, w=1.1, **kw).solve()
        learned = ECBS(inst, w=1.1, psi=load_heuristic(ck, "phi"), **kw).solve()
        r, by = bounded_tree(inst, "ecbs", 1.1, kw, ck)
        assert own.status == learned.status == "solved"
        want = "learned" if learned.stats.nodes_expanded < own.stats.nodes_expanded else "own"
        assert by == want and r.stats.nodes_expanded == min(own.stats.nodes_expanded, learned.stats.nodes_expanded)
        assert bounded_tree(inst, "ecbs", 1.1, kw)[1] == "own"
        tie = learned.stats.nodes_expanded == own.stats.nodes_expanded
        assert bounded_tree(inst, "ecbs", 1.1, kw, ck, ties="learned")[1] == ("learned" if tie else by)
        seen.add((by, tie))
    assert seen == {("own", True), ("learned", False)}
