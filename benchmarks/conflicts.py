"""Conflict-check throughput and latency.

    python -m benchmarks.conflicts [--json OUT.json] [--pairs 200000]

Pair checks per second of the jitted, vmapped swept test, of the same formulas in NumPy, and of
the per-pair approach (buffer both segments with shapely, then intersect); first-conflict
latency for Maze solutions of 10, 20 and 26 agents x about 60 steps; the incremental row update;
and the tiny-input crossover between the NumPy and JAX paths of ``ConflictDetector``.
"""

from __future__ import annotations

import argparse

import jax
import jax.numpy as jnp
import numpy as np
import shapely

from benchmarks.common import machine, table, timeit, write_json
from search import conflicts as C
from search.conflicts import ConflictDetector
from search.instance import random_instance


def motion_pairs(n: int, rng: np.random.Generator):
    """Random pairs of roadmap-like motions: segments about one Maze edge long, nearby."""
    a0 = rng.uniform(-1, 1, (n, 2))
    a1 = a0 + rng.normal(0, 0.07, (n, 2))
    b0 = a0 + rng.normal(0, 0.08, (n, 2))
    b1 = b0 + rng.normal(0, 0.07, (n, 2))
    wait = rng.random(n) < 0.2
    b1[wait] = b0[wait]
    return a0, a1, b0, b1


@jax.jit
def swept_batch(a0, a1, b0, b1, rsum):
    pair = lambda p, q, r, s, t: C.segment_dist2(jnp, p, q, r, s) < (t + C.EPS) ** 2
    return jax.vmap(pair)(a0, a1, b0, b1, rsum)


def numpy_batch(a0, a1, b0, b1, rsum):
    return C.segment_dist2(np, a0, a1, b0, b1) < (rsum + C.EPS) ** 2


def shapely_pairs(a0, a1, b0, b1, r):
    out = np.empty(len(a0), dtype=bool)
    for k in range(len(a0)):
        sa = shapely.LineString([a0[k], a1[k]]).buffer(r)
        sb = (
            shapely.LineString([b0[k], b1[k]]).buffer(r)
            if not np.array_equal(b0[k], b1[k])
            else shapely.Point(b0[k]).buffer(r)
        )
        out[k] = sa.intersects(sb)
    return out


def maze_walks(m: int, steps: int, seed: int):
    inst = random_instance("maze", m, seed)
    rng = np.random.default_rng(seed)
    paths = []
    for i in range(m):
        p = [int(inst.starts[i])]
        for _ in range(steps):
            nb = inst.roadmap.neighbors(p[-1])
            p.append(int(nb[rng.integers(len(nb))]) if rng.random() < 0.8 else p[-1])
        paths.append(np.array(p))
    return inst, paths


def full_numpy_row(det, paths, k):
    """A child's conflict row by the full NumPy test over every (agent, step): what
    ``ConflictDetector.row`` did before its bounding-circle screen."""
    m = det.num_agents
    others = np.arange(m)
    conflict, ep = det._np_pairs(paths, np.full(m, k), others)
    conflict[k] = False
    any_ = conflict.any(axis=1)
    idx = conflict.argmax(axis=1)
    return np.where(any_, idx + 1, C.NO_CONFLICT).astype(np.int32), ep[others, idx] & any_


def cbs_rows() -> list[dict]:
    """ms per conflict row on the root solutions CBS plans (Maze, 1000 vertices), three ways."""
    from search.cbs import ConflictBasedSearch

    out = []
    for m in (12, 20, 26):
        inst = random_instance("maze", m, 0)
        s = ConflictBasedSearch(inst, options="icbs")
        paths = s.root().root_paths
        dn = ConflictDetector.for_instance(inst, backend="numpy")
        dj = ConflictDetector.for_instance(inst, backend="jax")
        for k in range(m):  # all three agree
            a, b, c = dn.row(paths, k), full_numpy_row(dn, paths, k), dj.row(paths, k)
            assert all(np.array_equal(x[0], a[0]) and np.array_equal(x[1], a[1]) for x in (b, c))
        run = lambda f: 1e3 * timeit(lambda: [f(paths, k) for k in range(m)], repeat=10) / m
        out.append(
            {
                "agents": m,
                "steps": max(len(p) for p in paths) - 1,
                "pruned_numpy_ms": run(dn.row),
                "full_numpy_ms": run(lambda p, k: full_numpy_row(dn, p, k)),
                "jax_ms": run(dj.row),
            }
        )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.conflicts")
    ap.add_argument("--json")
    ap.add_argument("--pairs", type=int, default=200_000)
    ap.add_argument("--shapely-pairs", type=int, default=3000)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    r = 0.02
    a0, a1, b0, b1 = motion_pairs(a.pairs, rng)
    rsum = np.full(a.pairs, 2 * r)
    dev = [jnp.asarray(x, jnp.float32) for x in (a0, a1, b0, b1, rsum)]
    t_jax = timeit(lambda: swept_batch(*dev).block_until_ready(), repeat=15)
    t_np = timeit(lambda: numpy_batch(a0, a1, b0, b1, rsum), repeat=5)
    k = a.shapely_pairs
    t_sh = timeit(lambda: shapely_pairs(a0[:k], a1[:k], b0[:k], b1[:k], r), repeat=3, warmup=1)
    agree = np.mean(np.asarray(swept_batch(*[x[:k] for x in dev])) == shapely_pairs(a0[:k], a1[:k], b0[:k], b1[:k], r))
    res = {
        "machine": machine(),
        "pairs": a.pairs,
        "vectorised_pairs_per_s": a.pairs / t_jax,
        "numpy_pairs_per_s": a.pairs / t_np,
        "shapely_pairs_per_s": k / t_sh,
        "speedup_vs_shapely": (a.pairs / t_jax) / (k / t_sh),
        "shapely_agreement": float(agree),
        "conflict_share": float(np.mean(np.asarray(swept_batch(*dev)))),
    }
    first, first_np, table_ms, inc = {}, {}, {}, {}
    for m in (10, 20, 26):
        inst, paths = maze_walks(m, 60, seed=m)
        det = ConflictDetector.for_instance(inst, backend="jax")
        detn = ConflictDetector.for_instance(inst, backend="numpy")
        first[m] = 1e3 * timeit(lambda: det.first_conflict(paths), repeat=50)
        first_np[m] = 1e3 * timeit(lambda: detn.first_conflict(paths), repeat=20)
        table_ms[m] = 1e3 * timeit(lambda: det.table(paths), repeat=30)
        tab = det.table(paths)
        inc[m] = 1e3 * timeit(lambda: det.update(tab, paths, 3), repeat=50)
    res["first_conflict_ms"] = first
    res["first_conflict_numpy_ms"] = first_np
    res["pair_table_ms"] = table_ms
    res["incremental_ms"] = inc[20]
    res["incremental_ms_by_agents"] = inc
    res["cbs_rows"] = cbs_rows()
    # Tiny inputs: the fixed cost of a jitted call against NumPy.
    tiny = []
    for m, steps in ((2, 4), (2, 10), (3, 10), (4, 20), (6, 20), (6, 40), (8, 30), (8, 60), (10, 40)):
        inst, paths = maze_walks(m, steps, seed=100 + m)
        dj = ConflictDetector.for_instance(inst, backend="jax")
        dn = ConflictDetector.for_instance(inst, backend="numpy")
        tj = 1e3 * timeit(lambda: dj.first_conflict(paths), repeat=50)
        tn = 1e3 * timeit(lambda: dn.first_conflict(paths), repeat=50)
        tiny.append({"agents": m, "steps": steps, "pair_steps": m * (m - 1) // 2 * steps, "jax_ms": tj, "numpy_ms": tn})
    res["tiny_first_conflict"] = tiny
    res["numpy_max_pair_steps"] = C.NUMPY_MAX_PAIR_STEPS
    print(
        table(
            [
                ["vectorised (JAX, jit + vmap)", f"{res['vectorised_pairs_per_s']:.3g}"],
                ["NumPy", f"{res['numpy_pairs_per_s']:.3g}"],
                ["shapely buffer + intersect, per pair", f"{res['shapely_pairs_per_s']:.3g}"],
                ["speedup vectorised / shapely", f"{res['speedup_vs_shapely']:.0f}x"],
            ],
            ["swept pair checks", f"pairs/s ({a.pairs} pairs)"],
        )
    )
    print()
    print(
        table(
            [[m, f"{first[m]:.3f}", f"{first_np[m]:.3f}", f"{table_ms[m]:.3f}", f"{inc[m]:.3f}"] for m in first],
            [
                "agents (60 steps)",
                "first conflict ms (JAX)",
                "first conflict ms (NumPy)",
                "all-pairs table ms",
                "incremental row ms",
            ],
        )
    )
    print()
    print(
        table(
            [[t["agents"], t["steps"], t["pair_steps"], f"{t['jax_ms']:.3f}", f"{t['numpy_ms']:.3f}"] for t in tiny],
            ["agents", "steps", "pair-steps", "JAX ms", "NumPy ms"],
        )
    )
    print()
    print(
        table(
            [
                [
                    r["agents"],
                    r["steps"],
                    f"{r['pruned_numpy_ms']:.3f}",
                    f"{r['full_numpy_ms']:.3f}",
                    f"{r['jax_ms']:.3f}",
                ]
                for r in res["cbs_rows"]
            ],
            ["agents (CBS root)", "steps", "row ms (screened NumPy)", "row ms (full NumPy)", "row ms (JAX)"],
        )
    )
    print(f"\nshapely agreement on {k} pairs: {agree:.4f}")
    write_json(a.json, res)


if __name__ == "__main__":
    main()
