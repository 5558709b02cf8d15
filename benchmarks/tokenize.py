"""Graph tokenisation per instance: the factored message layers against the concatenated form.

    python -m benchmarks.tokenize [--checkpoint maze box] [--repeat 20] [--json OUT.json]

A learned psi tokenises each new instance's roadmap on the search's clock (stage 1: f_x, f_y and
the message-passing layers). ``jgt.model.EdgeMessage`` applies each message MLP's first layer in
factored form (per-vertex products gathered at the edges); the reference here applies it to the
concatenated edge input [x_j - x_i, x_j, x_i, y_ij], as the paper writes it, with the same
parameters. Both are jitted and timed side by side on the same padded 1000-vertex roadmaps
(median ms per call after compiling), and their outputs compared.

Then the padding a search tokenises with: the factored form on ``jgt.model.roadmap_graph``'s
quarter-octave edge padding against a power-of-two edge bucket (the earlier padding), on the
roadmaps of ``--instances`` test instances per model, interleaved; the tokens of the real
vertices are compared.
"""

from __future__ import annotations

import argparse
import sys

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.common import machine, table, timeit, write_json
from experiments.cli import main_guard


def concatenated_tokens(p, g, layers: int):
    """Stage 1 with each message MLP applied to the concatenated edge input (the reference)."""
    x = g.positions @ p["f_x"]["kernel"] + p["f_x"]["bias"]
    y = g.edge_features @ p["f_y"]["kernel"] + p["f_y"]["bias"]
    n = g.positions.shape[0]
    for k in range(layers):
        q = p[f"f_{k + 1}"]
        xi, xj = x[g.senders], x[g.receivers]
        h = jnp.concatenate([xj - xi, xj, xi, y], axis=-1) @ q["Dense_0"]["kernel"] + q["Dense_0"]["bias"]
        msg = jax.nn.relu(h) @ q["Dense_1"]["kernel"] + q["Dense_1"]["bias"]
        msg = jnp.where(g.edge_mask[:, None], msg, -jnp.inf)
        agg = jax.ops.segment_max(msg, g.senders, num_segments=n)
        x = x + jnp.where(jnp.isfinite(agg), agg, 0.0)
    return jnp.where(g.vertex_mask[:, None], x, 0.0)


@main_guard
def main(argv=None) -> int:
    from jgt.checkpoints import load_model
    from jgt.model import GraphTokenizer, make_graph
    from search.instance import random_instance

    ap = argparse.ArgumentParser(prog="python -m benchmarks.tokenize")
    ap.add_argument("--checkpoint", nargs="+", default=["maze", "box"])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--instances", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    if a.repeat < 1 or a.instances < 1:
        ap.error("--repeat and --instances must be at least 1")
    rows, out = [], {"machine": machine(), "repeat": a.repeat, "results": [], "padding": []}
    loaded = {name: load_model(name) for name in a.checkpoint}
    for name, (model, params, cfg) in loaded.items():
        mc = model.config
        env = (cfg.get("data") or {}).get("env", "maze")
        inst = random_instance(env, 8, 3, 1000)
        rm = inst.roadmap
        g = make_graph(rm.positions, rm.edges, 1024, -(-rm.num_edges // 1024) * 1024)
        p = params["params"]["tokenizer"]
        factored = jax.jit(lambda p, g: GraphTokenizer(mc).apply({"params": p}, g))
        reference = jax.jit(lambda p, g: concatenated_tokens(p, g, mc.mp_layers))
        diff = float(np.abs(np.asarray(factored(p, g)) - np.asarray(reference(p, g))).max())
        t_ref = t_fac = 0.0
        for _ in range(2):  # interleaved, so that load on the machine hits both alike
            t_ref += timeit(lambda: jax.block_until_ready(reference(p, g)), repeat=a.repeat) / 2
            t_fac += timeit(lambda: jax.block_until_ready(factored(p, g)), repeat=a.repeat) / 2
        res = {
            "checkpoint": name,
            "env": env,
            "vertices": rm.num_vertices,
            "edges": rm.num_edges,
            "concatenated_ms": 1000 * t_ref,
            "factored_ms": 1000 * t_fac,
            "speedup": t_ref / t_fac,
            "max_abs_diff": diff,
        }
        out["results"].append(res)
        rows.append(
            [
                name,
                env,
                rm.num_edges,
                f"{res['concatenated_ms']:.1f}",
                f"{res['factored_ms']:.1f}",
                f"{res['speedup']:.1f}x",
                f"{diff:.1e}",
            ]
        )
    print(table(rows, ["model", "env", "edges", "concatenated ms", "factored ms", "speed-up", "max abs diff"]))
    rows = []
    for name, (model, params, cfg) in loaded.items():
        res = padding_case(name, model, params, cfg, a.instances, a.repeat)
        out["padding"].append(res)
        rows.append(
            [
                name,
                f"{res['mean_edges']:.0f}",
                f"{res['mean_pow2_edges']:.0f}",
                f"{res['mean_quarter_edges']:.0f}",
                f"{res['pow2_ms']:.1f}",
                f"{res['quarter_ms']:.1f}",
                f"{res['pow2_ms'] / res['quarter_ms']:.2f}x",
                f"{res['max_abs_diff']:.1e}",
            ]
        )
    heads = ["model", "edges (mean)", "power-of-two edges", "quarter-octave edges", "power-of-two ms", "quarter ms"]
    print(table(rows, heads + ["speed-up", "max abs diff"]))
    write_json(a.json, out)
    return 0


def padding_case(name: str, model, params, cfg: dict, instances: int, repeat: int) -> dict:
    """Mean ms per tokenisation over ``instances`` test roadmaps, both paddings interleaved."""
    from jgt.model import GraphTokenizer, make_graph, roadmap_graph
    from search.conflicts import bucket
    from search.instance import random_instance

    env = (cfg.get("data") or {}).get("env", "maze")
    p = params["params"]["tokenizer"]
    tok = jax.jit(lambda p, g: GraphTokenizer(model.config).apply({"params": p}, g))
    edges, pow2, quarter, t_pow2, t_quarter, diff = [], [], [], 0.0, 0.0, 0.0
    for seed in range(instances):
        rm = random_instance(env, 8, 100 + seed, 1000).roadmap
        g_q = roadmap_graph(rm.positions, rm.edges)
        g_p = make_graph(rm.positions, rm.edges, g_q.positions.shape[0], bucket(max(rm.num_edges, 1), 1024))
        edges.append(rm.num_edges)
        pow2.append(g_p.senders.shape[0])
        quarter.append(g_q.senders.shape[0])
        n = rm.num_vertices
        diff = max(diff, float(np.abs(np.asarray(tok(p, g_q))[:n] - np.asarray(tok(p, g_p))[:n]).max()))
        for _ in range(2):  # interleaved, so that load on the machine hits both alike
            t_pow2 += timeit(lambda: jax.block_until_ready(tok(p, g_p)), repeat=repeat) / 2 / instances
            t_quarter += timeit(lambda: jax.block_until_ready(tok(p, g_q)), repeat=repeat) / 2 / instances
    return {
        "checkpoint": name,
        "env": env,
        "instances": instances,
        "mean_edges": float(np.mean(edges)),
        "mean_pow2_edges": float(np.mean(pow2)),
        "mean_quarter_edges": float(np.mean(quarter)),
        "pow2_ms": 1000 * t_pow2,
        "quarter_ms": 1000 * t_quarter,
        "max_abs_diff": diff,
    }


if __name__ == "__main__":
    sys.exit(main())
