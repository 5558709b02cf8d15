"""Train the Graph Transformer on a dataset written by ``experiments.generate_data``.

    python -m experiments.train --data DIR --out CKPT_DIR [--steps N] [--resume] [--seed S]
        [--d-model 64] [--no-temporal-encoding] [--no-agent-identifier] [--conflict-features]
        [--arrival-features]
"""

from __future__ import annotations

import json
import os
import sys

from experiments.cli import Parser, main_guard
from search.errors import InputError


def parse(argv):
    p = Parser(prog="python -m experiments.train", description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--weight-decay", type=float, default=1e-5)
    p.add_argument("--instances-per-batch", type=int, default=4)
    p.add_argument("--max-samples", type=int, default=32, help="samples per instance in a batch")
    p.add_argument("--eval-every", type=int, default=100)
    p.add_argument("--checkpoint-every", type=int, default=100)
    p.add_argument("--d-model", type=int, default=64)
    p.add_argument("--mp-layers", type=int, default=3)
    p.add_argument("--encoder-layers", type=int, default=3)
    p.add_argument("--no-temporal-encoding", action="store_true")
    p.add_argument("--no-agent-identifier", action="store_true")
    p.add_argument("--conflict-features", action="store_true",
                   help="not in the paper: tokens also carry how many agents they conflict with")
    p.add_argument("--arrival-features", action="store_true",
                   help="not in the paper: tokens also carry whether the agent has arrived for good")
    p.add_argument("--equal-depth-pairs", action="store_true",
                   help="train and validate on sibling pairs only (default: the paper's d+ >= d- pairs)")
    a = p.parse_args(argv)
    for name in ("steps", "instances_per_batch", "max_samples", "eval_every", "checkpoint_every", "d_model"):
        if getattr(a, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be at least 1")
    if a.d_model % 2:
        p.error("--d-model must be even (temporal encoding pairs)")
    if a.lr <= 0:
        p.error("--lr must be positive")
    return a


@main_guard
def main(argv=None) -> int:
    a = parse(argv)
    from jgt.dataset import read_manifest, read_split
    from jgt.model import ModelConfig
    from jgt.train import TrainConfig, latest_step, train

    man = read_manifest(a.data)
    if os.path.isdir(a.out) and os.listdir(a.out) and not a.resume:
        raise InputError("--out", f"{a.out} is not empty; pass --resume to continue it")
    if a.resume and latest_step(a.out) is None:
        raise InputError("--resume", f"no checkpoint in {a.out}")
    tr, va = read_split(a.data, "train", a.seed), read_split(a.data, "validation", a.seed)
    models = {s.meta.get("conflict_model", "swept") for s in tr + va}
    if len(models) > 1:
        raise InputError("--data", f"instances mix conflict models {sorted(models)}")
    mcfg = ModelConfig(d_model=a.d_model, mp_layers=a.mp_layers, encoder_layers=a.encoder_layers,
                       temporal_encoding=not a.no_temporal_encoding, agent_identifier=not a.no_agent_identifier,
                       conflict_features=a.conflict_features, arrival_features=a.arrival_features,
                       conflict_model=models.pop() if models else "swept")
    tcfg = TrainConfig(learning_rate=a.lr, weight_decay=a.weight_decay, steps=a.steps,
                       instances_per_batch=a.instances_per_batch, max_samples=a.max_samples, eval_every=a.eval_every,
                       checkpoint_every=a.checkpoint_every, seed=a.seed, equal_depth_pairs=a.equal_depth_pairs)
    res = train(tr, va, a.out, mcfg, tcfg, data_config={"dir": os.path.abspath(a.data), **man["config"]},
                resume=a.resume)
    print(json.dumps({"best": res["best"], "last": res["history"][-1] if res["history"] else None}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
