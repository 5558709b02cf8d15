"""Training configuration and the optimizer it builds (imported by training and by checkpoint
loading, which needs the optimizer's state tree)."""

from __future__ import annotations

import dataclasses

import optax

from search.errors import InputError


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
    if cfg.lr_schedule == "constant":
        return optax.adamw(cfg.learning_rate, weight_decay=cfg.weight_decay)
    if cfg.lr_schedule == "cosine":
        lr = optax.warmup_cosine_decay_schedule(
            0.0, cfg.learning_rate, max(cfg.warmup_steps, 1), max(cfg.steps, cfg.warmup_steps + 1)
        )
        return optax.adamw(lr, weight_decay=cfg.weight_decay)
    raise InputError("lr_schedule", f"unknown schedule {cfg.lr_schedule!r}; choose from {', '.join(LR_SCHEDULES)}")
