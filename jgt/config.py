"""The model and training configurations (plain dataclasses: the commands build their flags
from them without importing JAX) and the optimizer a training configuration builds."""

from __future__ import annotations

import dataclasses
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

    @classmethod
    def from_json(cls, d: dict | None) -> TrainConfig:
        """From a checkpoint's ``train`` entry (fields added later take their defaults)."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in (d or {}).items() if k in names})

    def to_json(self):
        return dataclasses.asdict(self)


LR_SCHEDULES = ("constant", "cosine")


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
