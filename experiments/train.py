"""Train the Graph Transformer on a dataset written by ``experiments.generate_data``.

    python -m experiments.train --data DIR [DIR ...] --out CKPT_DIR [--arch paper|fast|linear] [--steps N] [--resume]
        [--init-from CKPT [--linear-skip [--network-gate]] [--init-skip-from LINEAR_CKPT]]
        [--equal-depth-pairs]
        [--seed S] [--learning-rate LR] [--no-temporal-encoding] [--no-agent-identifier]
        [--conflict-features] [--arrival-features] [--path-layers K] ...

Every field of ``jgt.model.ModelConfig`` and ``jgt.train.TrainConfig`` is an option with the
dataclass's default (``--help`` lists them); ``--arch fast`` is the cached per-path architecture
(``jgt.fast``, defaults: 2 path layers, 2 interaction layers, the node features, unless given).
Several ``--data`` folders (of one environment) are pooled, each split by instance with the same
seed: a DAgger round's data beside the rounds before it; the checkpoint lists them under
``pooled``.
``--init-from CKPT`` fine-tunes: training starts from that checkpoint's parameters and model
configuration (model options are then refused, except ``--linear-skip``, which adds the fast
model's linear skip, starting at zero, and ``--network-gate``, which multiplies the network's part
of phi by a learned scalar starting at zero) with a fresh optimizer; the checkpoint records where
it started. ``--init-skip-from LINEAR_CKPT`` starts that skip from a learned linear model (with
``--network-gate``, training then starts exactly at that linear model).
"""

from __future__ import annotations

import json
import os
import sys

from experiments.cli import (
    Parser,
    add_dataclass_args,
    check_output_dir,
    dataclass_from_args,
    lock_output,
    main_guard,
)
from search.errors import InputError

FAST_DEFAULTS = {"path_layers": 2, "encoder_layers": 2, "node_features": True}


def parse(argv):
    from jgt.config import ADDED_ON_FINE_TUNE, ModelConfig, TrainConfig

    p = Parser(prog="python -m experiments.train", description=__doc__.splitlines()[0])
    p.add_argument(
        "--data",
        required=True,
        nargs="+",
        help="dataset folder(s) (experiments.generate_data --out); several are pooled, each split by "
        "instance on its own (DAgger's rounds together)",
    )
    p.add_argument("--out", required=True, help="checkpoint folder")
    p.add_argument("--resume", action="store_true", help="continue from the latest checkpoint in --out")
    p.add_argument(
        "--init-from",
        metavar="CKPT",
        help="fine-tune: start from this checkpoint's parameters (directory or shipped name); "
        "the model configuration is the checkpoint's (--linear-skip and --network-gate may be added)",
    )
    p.add_argument(
        "--init-skip-from",
        metavar="LINEAR_CKPT",
        help="start the linear skip (--linear-skip) from a learned linear model's weights",
    )
    add_dataclass_args(p, ModelConfig, "model (jgt.model.ModelConfig)", skip=("conflict_model",))
    add_dataclass_args(p, TrainConfig, "training (jgt.train.TrainConfig)")
    given = {x.split("=")[0] for x in (argv if argv is not None else sys.argv[1:]) if x.startswith("--")}
    a = p.parse_args(argv)
    from jgt.config import ARCHS

    if a.init_from is not None:
        import dataclasses

        flags = set()
        for f in dataclasses.fields(ModelConfig):
            flags |= {"--" + f.name.replace("_", "-"), "--no-" + f.name.replace("_", "-")}
        clash = sorted((given & flags) - {"--" + k.replace("_", "-") for k in ADDED_ON_FINE_TUNE})
        if clash:
            p.error(f"{', '.join(clash)}: with --init-from the model configuration is the checkpoint's")

    if a.arch not in ARCHS:
        p.error(f"--arch must be one of {', '.join(ARCHS)}")
    if a.arch == "fast":
        for k, v in FAST_DEFAULTS.items():
            flag = k.replace("_", "-")
            if "--" + flag not in given and "--no-" + flag not in given:
                setattr(a, k, v)
    for name in (
        "steps",
        "instances_per_batch",
        "max_samples",
        "eval_every",
        "checkpoint_every",
        "d_model",
        "heads",
        "encoder_layers",
    ):
        if getattr(a, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be at least 1")
    if a.d_model % 2 or a.d_model % a.heads:
        p.error("--d-model must be even (temporal encoding pairs) and a multiple of --heads")
    if a.learning_rate <= 0:
        p.error("--learning-rate must be positive")
    if a.patience < 0 or a.warmup_steps < 0:
        p.error("--patience and --warmup-steps must be at least 0")
    from jgt.config import LR_SCHEDULES

    if a.lr_schedule not in LR_SCHEDULES:
        p.error(f"--lr-schedule must be one of {', '.join(LR_SCHEDULES)}")
    return a


def plot_curve(history: list[dict], best: dict, path: str, title: str) -> None:
    """Training and validation loss and accuracy against the step, the best step marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from search.instance import write_bytes_atomic

    steps = [r["step"] for r in history]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
    for key, label, ax in (
        ("train_loss", "train", ax1),
        ("val_loss", "validation", ax1),
        ("train_accuracy", "train", ax2),
        ("val_accuracy", "validation", ax2),
    ):
        pts = [(s, r[key]) for s, r in zip(steps, history) if key in r]
        if pts:
            ax.plot(*zip(*pts), label=label, marker="o", markersize=2)
    for ax, name in ((ax1, "hinge contrastive loss"), (ax2, "pair ranking accuracy")):
        if best.get("step") is not None:
            ax.axvline(best["step"], color="grey", linestyle=":", linewidth=1)
        ax.set_xlabel("step")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title)
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())


def data_config(dirs: list[str], manifests: list[dict], out: str) -> dict:
    """What a checkpoint records of its data: one folder's manifest configuration and its path
    relative to the checkpoint; for several, the first's, with every folder's in ``pooled``."""
    rel = [os.path.relpath(d, os.path.abspath(out)) for d in dirs]
    cfg = {"dir": rel[0], **manifests[0]["config"]}
    if len(dirs) > 1:
        cfg["pooled"] = [{"dir": r, **m["config"]} for r, m in zip(rel, manifests)]
    return cfg


@main_guard(resumable=True)
def main(argv=None) -> int:
    a = parse(argv)
    from jgt.config import ADDED_ON_FINE_TUNE
    from jgt.dataset import read_manifest, read_split
    from jgt.model import ModelConfig
    from jgt.train import TrainConfig, latest_step, train

    # every number is checked before any data is read (the model's conflict model comes later)
    dataclass_from_args(TrainConfig, a)
    dataclass_from_args(ModelConfig, a)
    mans = [read_manifest(d) for d in a.data]
    envs = {m["config"].get("env") for m in mans}
    if len(envs) > 1:
        raise InputError("--data", f"the folders hold different environments {sorted(map(str, envs))}")
    check_output_dir(a.out, "--out", {"--data": a.data, "--init-from": getattr(a, "init_from", None)})
    if os.path.isdir(a.out) and os.listdir(a.out) and not a.resume:
        raise InputError("--out", f"{a.out} is not empty; pass --resume to continue it")
    if a.resume and latest_step(a.out) is None:
        raise InputError("--resume", f"no checkpoint in {a.out}")
    lock_output(a.out)  # one writer per folder (created here)
    tr = [s for d in a.data for s in read_split(d, "train", a.seed)]
    va = [s for d in a.data for s in read_split(d, "validation", a.seed)]
    models = {s.meta.get("conflict_model", "swept") for s in tr + va}
    if len(models) > 1:
        raise InputError("--data", f"instances mix conflict models {sorted(models)}")
    conflict_model = models.pop() if models else "swept"
    if a.init_from is not None:
        from jgt.checkpoints import load_model

        _, _, src = load_model(a.init_from)
        mcfg = ModelConfig.from_json(src["model"])
        added = {k: True for k in ADDED_ON_FINE_TUNE if getattr(a, k)}
        if added:
            import dataclasses

            mcfg = dataclasses.replace(mcfg, **added)
        if mcfg.conflict_model != conflict_model:
            msg = f"the checkpoint's conflict model {mcfg.conflict_model!r} is not the data's"
            raise InputError("--init-from", msg)
    else:
        mcfg = dataclass_from_args(ModelConfig, a, conflict_model=conflict_model)
    if mcfg.linear_skip and not (mcfg.arch == "fast" and mcfg.node_features):
        raise InputError("--linear-skip", "needs the fast architecture with its node features")
    if mcfg.network_gate and not mcfg.linear_skip:
        raise InputError("--network-gate", "needs the linear skip (--linear-skip)")
    tcfg = dataclass_from_args(TrainConfig, a)
    res = train(
        tr,
        va,
        a.out,
        mcfg,
        tcfg,
        data_config=data_config(a.data, mans, a.out),
        resume=a.resume,
        init_from=a.init_from,
        init_skip_from=a.init_skip_from,
    )
    if res["history"]:
        plot_curve(
            res["history"],
            res["best"],
            os.path.join(a.out, "curve.png"),
            f"{mcfg.arch} model on {' + '.join(os.path.basename(os.path.abspath(d)) for d in a.data)}",
        )
    print(
        json.dumps(
            {
                "best": res["best"],
                "last": res["history"][-1] if res["history"] else None,
                "stopped_early": res.get("stopped_early", False),
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
