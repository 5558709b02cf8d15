"""The model and training configurations (plain dataclasses: the commands build their flags
from them without importing JAX) and the optimizer a training configuration builds."""

from __future__ import annotations

import dataclasses
import math
from typing import Literal, get_args

from search.errors import InputError

Arch = Literal["paper", "fast", "linear"]  # the architectures of jgt.architectures


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    d_model: int = 64
    mp_layers: int = 3
    encoder_layers: int = 3
    heads: int = 1
    ff_width: int | None = None  # default 2 * d_model
    temporal_encoding: bool = True
    agent_identifier: bool = True
    # Not in the paper: add a learned embedding of how many other agents each token (agent i at
    # step t) is in conflict with, computed in the model from the paths and the agents' radii.
    conflict_features: bool = False
    conflict_model: str = "swept"
    # Not in the paper: a learned embedding of whether agent i has arrived at its goal for good at
    # time t (so that the model can see path costs, which padding at the goal hides).
    arrival_features: bool = False
    # "paper": attention over every agent x step token (the paper's model); "fast": per-path
    # encoders cached across the tree and a small Transformer over agents (``jgt.fast``);
    # "linear": a linear function of hand-made node features (``jgt.linear``).
    arch: Arch = "paper"
    # message-passing layers along each agent's path (consecutive steps linked) before the agent
    # identifier; the authors' model has 3 (``reference-setup.md``), the shipped paper-arch
    # models were trained with 0; the fast arch's path encoder uses it too.
    path_layers: int = 0
    # Not in the paper (fast arch only): the node's hand-made features of ``jgt.linear`` (depth,
    # cost, cost over the lower bound, conflict counts, ...) added to the global token.
    node_features: bool = False
    # Not in the paper (fast arch with node_features): phi also gets a linear term of the raw node
    # features, the learned linear baseline as a residual (initialised at zero, or from a linear
    # checkpoint with ``experiments.train --init-skip-from``), so the network learns what the
    # hand-made features do not already say.
    linear_skip: bool = False
    # Not in the paper (fast arch with linear_skip): the network's part of phi is multiplied by a
    # learned scalar that starts at zero, so a fine-tune with ``--init-skip-from`` starts exactly
    # at the linear model and the network enters only as far as it lowers the loss.
    network_gate: bool = False

    def __post_init__(self):
        check_fields(self, MODEL_RANGES)
        if self.conflict_model not in ("swept", "kinematic", "graph"):
            raise InputError("conflict_model", f"unknown {self.conflict_model!r}; choose from swept, kinematic, graph")
        if self.arch not in get_args(Arch):
            raise InputError("arch", f"unknown {self.arch!r}; choose from {', '.join(get_args(Arch))}")
        if self.d_model % self.heads:
            raise InputError("heads", f"must divide d_model ({self.d_model}), got {self.heads}")

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @staticmethod
    def from_json(d: dict) -> ModelConfig:
        return ModelConfig(**d)


ARCHS: tuple[str, ...] = get_args(Arch)

# the model options a fine-tune (``--init-from``) may add to its source's configuration: each
# starts at zero (the skip) or at a value that leaves phi as the source's plus the skip (the gate)
ADDED_ON_FINE_TUNE = ("linear_skip", "network_gate")


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    learning_rate: float = 3e-4
    weight_decay: float = 1e-5
    gamma: float = 0.1
    steps: int = 1000
    instances_per_batch: int = 4
    max_samples: int = 32
    eval_every: int = 100
    checkpoint_every: int = 100
    seed: int = 0
    equal_depth_pairs: bool = False  # train on sibling pairs only (see jgt.loss)
    patience: int = 0  # stop after this many evaluations without a better validation loss (0: never)
    lr_schedule: str = "constant"  # or "cosine": linear warm-up, then cosine decay to 0 at ``steps``
    warmup_steps: int = 0

    def __post_init__(self):
        check_fields(self, TRAIN_RANGES)
        if self.lr_schedule not in LR_SCHEDULES:
            raise InputError("lr_schedule", f"unknown {self.lr_schedule!r}; choose from {', '.join(LR_SCHEDULES)}")

    @classmethod
    def from_json(cls, d: dict | None) -> TrainConfig:
        """From a checkpoint's ``train`` entry (fields added later take their defaults)."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in (d or {}).items() if k in names})

    def to_json(self):
        return dataclasses.asdict(self)


LR_SCHEDULES = ("constant", "cosine")

# the allowed range of every numeric field, (lowest, highest), both included; a float must also be
# finite. The highest values keep a model and a batch inside what one machine can hold.
MODEL_RANGES = {
    "d_model": (1, 4096),
    "mp_layers": (0, 64),
    "encoder_layers": (1, 64),
    "heads": (1, 64),
    "ff_width": (1, 65536),
    "path_layers": (0, 64),
}
TRAIN_RANGES = {
    "learning_rate": (0.0, 10.0),  # 0: a frozen run (the tests start from a checkpoint so)
    "weight_decay": (0.0, 10.0),
    "gamma": (0.0, 100.0),
    "steps": (1, 10**9),
    "instances_per_batch": (1, 4096),
    "max_samples": (1, 10**6),
    "eval_every": (1, 10**9),
    "checkpoint_every": (1, 10**9),
    "seed": (0, 2**32 - 1),
    "patience": (0, 10**6),
    "warmup_steps": (0, 10**9),
}
# one line per field for --help (experiments.train)
FIELD_HELP = {
    "d_model": "embedding width D",
    "mp_layers": "message-passing layers on the roadmap",
    "encoder_layers": "Transformer encoder layers",
    "heads": "attention heads (must divide d_model)",
    "ff_width": "feed-forward width (default 2 x d_model)",
    "temporal_encoding": "add the sinusoidal temporal encoding to each token",
    "agent_identifier": "concatenate the agent identifier (a max over each agent's tokens)",
    "conflict_features": "not in the paper: a per-token count of conflicting agents",
    "conflict_model": "conflict model of conflict_features",
    "arrival_features": "not in the paper: a per-token flag of having arrived for good",
    "arch": "architecture: paper, fast (cached per path) or linear",
    "path_layers": "message-passing layers along each agent's path",
    "node_features": "fast arch: add the hand-made node features to the global token",
    "linear_skip": "fast arch: add a linear term of the node features to phi",
    "network_gate": "with linear_skip: scale the network's part of phi by a learned scalar from 0",
    "learning_rate": "AdamW learning rate",
    "weight_decay": "AdamW weight decay",
    "gamma": "margin of the hinge contrastive loss",
    "steps": "training steps",
    "instances_per_batch": "instances per batch",
    "max_samples": "samples (tree nodes) per instance in a batch",
    "eval_every": "validate every this many steps",
    "checkpoint_every": "save a checkpoint every this many steps",
    "seed": "seed of initialisation and batching",
    "equal_depth_pairs": "train on sibling (equal-depth) pairs only",
    "patience": "stop after this many evaluations without a better validation loss (0: never)",
    "lr_schedule": "constant, or cosine (linear warm-up, then cosine decay)",
    "warmup_steps": "warm-up steps of the cosine schedule",
}


def check_fields(obj, ranges: dict) -> None:
    """InputError naming the first field of ``obj`` outside its range, not a number, or not finite."""
    for name, (lo, hi) in ranges.items():
        v = getattr(obj, name)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise InputError(name, f"must be a number, got {v!r}")
        if isinstance(v, float) and not math.isfinite(v):
            raise InputError(name, f"must be a finite number, got {v}")
        if not lo <= v <= hi:
            raise InputError(name, f"must be in [{lo:g}, {hi:g}], got {v:g}")


def make_optimizer(cfg: TrainConfig):
    import optax

    if cfg.lr_schedule == "constant":
        return optax.adamw(cfg.learning_rate, weight_decay=cfg.weight_decay)
    if cfg.lr_schedule == "cosine":
        lr = optax.warmup_cosine_decay_schedule(
            0.0, cfg.learning_rate, max(cfg.warmup_steps, 1), max(cfg.steps, cfg.warmup_steps + 1)
        )
        return optax.adamw(lr, weight_decay=cfg.weight_decay)
    raise InputError("lr_schedule", f"unknown schedule {cfg.lr_schedule!r}; choose from {', '.join(LR_SCHEDULES)}")
