"""Training-step time under two edge paddings, side by side on the same batches.

    python -m benchmarks.train_step [--data data/box-2700] [--checkpoint box] [--batches 24]
        [--json OUT.json]

The fast model's train step costs about the padded edge count (message passing over the
roadmap). ``jgt.dataset.batches`` rounds edges to a quarter octave (``quarter_bucket``); the
earlier rule rounded them to a power of two. Each batch is run both ways with the model and
training configuration of ``--checkpoint`` (compilation of each new shape outside the timing),
and the losses must agree exactly: padding is masked. Restore the data first (``python -m
experiments.pack_data unpack experiments/datasets/box-2700.npz data/box-2700``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import machine, table, write_json
from experiments.cli import main_guard
from search.errors import InputError


@main_guard
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.train_step")
    ap.add_argument("--data", default="data/box-2700")
    ap.add_argument("--checkpoint", default="box")
    ap.add_argument("--batches", type=int, default=24)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    if a.batches < 1:
        raise InputError("--batches", "must be at least 1")

    import jax

    from jgt.architectures import build_model, init_params
    from jgt.checkpoints import load_model
    from jgt.config import ModelConfig, TrainConfig, make_optimizer
    from jgt.dataset import batches, read_split
    from jgt.train import data_parallel, has_pairs, loader_options, make_train_step
    from search.conflicts import bucket

    _, _, src = load_model(a.checkpoint)
    mcfg, tcfg = ModelConfig.from_json(src["model"]), TrainConfig.from_json(src["train"])
    shards = [s for s in read_split(a.data, "train", tcfg.seed) if has_pairs(s)]
    model, opt = build_model(mcfg), make_optimizer(tcfg)
    params = init_params(mcfg, jax.random.PRNGKey(0))
    state = opt.init(params)
    step = make_train_step(model, opt, tcfg.gamma)
    opts = loader_options(mcfg.arch)
    min_edges = opts.get("min_buckets", (0, 1024))[1]

    def power_of_two(b):
        e = b["senders"].shape[1]
        out = dict(b)
        for k in ("senders", "receivers", "edge_mask"):
            out[k] = np.pad(b[k], ((0, 0), (0, bucket(e, min_edges) - e)))
        return out

    rng = np.random.default_rng(0)
    it = batches(shards, rng, tcfg.instances_per_batch, tcfg.max_samples, **opts)
    rows = {"quarter octave": {"s": 0.0, "edges": []}, "power of two": {"s": 0.0, "edges": []}}
    compiled, worst = set(), 0.0
    for _, b in zip(range(a.batches), it):
        losses = []
        for name, bb in (("quarter octave", b), ("power of two", power_of_two(b))):
            key = (bb["senders"].shape, bb["paths"].shape)
            if key not in compiled:
                compiled.add(key)
                jax.block_until_ready(step(params, state, data_parallel(bb, None)))
            t = time.perf_counter()
            _, _, m = step(params, state, data_parallel(bb, None))
            jax.block_until_ready(m)
            rows[name]["s"] += time.perf_counter() - t
            rows[name]["edges"].append(bb["senders"].shape[1])
            losses.append(float(m["loss"]))
        worst = max(worst, abs(losses[0] - losses[1]))
    q, p = rows["quarter octave"], rows["power of two"]
    print(
        table(
            [[k, f"{r['s']:.1f}", f"{np.mean(r['edges']):.0f}", f"{r['s'] / q['s']:.2f}"] for k, r in rows.items()],
            ["edge padding", "total step time s", "mean padded edges", "time / quarter octave"],
        )
    )
    print(f"max |loss difference| {worst:.1e} over {len(q['edges'])} batches; shapes compiled {len(compiled)}")
    write_json(
        a.json,
        {
            "machine": machine(),
            "data": a.data,
            "checkpoint": a.checkpoint,
            "batches": len(q["edges"]),
            "results": {
                k: {"time_s": r["s"], "mean_padded_edges": float(np.mean(r["edges"]))} for k, r in rows.items()
            },
            "ratio_power_of_two_to_quarter": p["s"] / q["s"],
            "max_loss_difference": worst,
        },
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
