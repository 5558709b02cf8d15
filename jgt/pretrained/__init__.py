"""Shipped trained models: ``resolve("maze")`` is the directory of the model trained on Maze.

Anywhere a checkpoint directory is asked for (``--checkpoint``), the name of a shipped model may
be given instead. ``README.md`` in this folder says how each was trained and how well it ranks.
"""

from __future__ import annotations

import os

HERE = os.path.dirname(os.path.abspath(__file__))


def names() -> list[str]:
    return sorted(d for d in os.listdir(HERE) if os.path.isdir(os.path.join(HERE, d)) and not d.startswith("_"))


def resolve(name_or_dir: str) -> str:
    """An existing directory as given, else the shipped model of that name, else as given."""
    if os.path.isdir(name_or_dir) or os.sep in name_or_dir:
        if os.sep not in name_or_dir and os.path.isdir(os.path.join(HERE, name_or_dir)):
            import sys

            print(
                f"warning: using the folder ./{name_or_dir}, not the shipped model {name_or_dir!r} "
                f"(give {os.path.join(HERE, name_or_dir)} for that)",
                file=sys.stderr,
            )
        return name_or_dir
    shipped = os.path.join(HERE, name_or_dir)
    return shipped if os.path.isdir(shipped) else name_or_dir
