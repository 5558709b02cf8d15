"""Pictures of instances and solutions (matplotlib, Agg) and animated GIFs of solutions."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.animation as animation  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon


def save_atomic(path: str, write) -> None:
    """``write(tmp)`` into a temporary file beside ``path`` (same suffix: the format), then renamed
    over it: a full disk or an interruption leaves no truncated picture, and the error names
    ``path``, not the temporary file."""
    import os
    import tempfile

    d, name = os.path.split(os.path.abspath(path))
    suffix = os.path.splitext(name)[1]
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=suffix)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise OSError(exc.errno, exc.strerror or str(exc), path) from None
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _base(instance, ax, show_roadmap: bool = True):
    ws = instance.workspace
    xmin, ymin, xmax, ymax = ws.bounds
    ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, lw=1.0, ec="k"))
    for ob in ws.obstacles:
        ax.add_patch(MplPolygon(np.asarray(ob.exterior), closed=True, fc="0.35", ec="none"))
        for h in ob.holes:
            ax.add_patch(MplPolygon(np.asarray(h), closed=True, fc="white", ec="none"))
    if show_roadmap:
        pos = instance.roadmap.positions
        e = instance.roadmap.edges
        e = e[e[:, 0] < e[:, 1]]
        ax.add_collection(LineCollection(pos[e], colors="0.8", linewidths=0.3, zorder=1))
        ax.scatter(pos[:, 0], pos[:, 1], s=0.6, c="0.6", zorder=1)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    if instance.meta.get("y_down"):
        ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def agent_colors(m: int) -> list:
    cmap = plt.get_cmap("tab20" if m > 10 else "tab10")
    return [cmap(i % cmap.N) for i in range(m)]


def _start_goal_legend(ax, goal_filled: bool = True) -> None:
    """Starts are disks, goals squares (filled in solution pictures, outlined in instance ones)."""
    from matplotlib.lines import Line2D

    grey = "0.5"
    handles = [
        Line2D([], [], marker="o", linestyle="", markerfacecolor=grey, markeredgecolor="k", label="start"),
        Line2D(
            [],
            [],
            marker="s",
            linestyle="",
            markerfacecolor=grey if goal_filled else "none",
            markeredgecolor="k" if goal_filled else grey,
            label="goal",
        ),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)


def plot_instance(instance, path: str | None = None, ax=None, title: str | None = None):
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(6, 6))
    _base(instance, ax)
    pos = instance.roadmap.positions
    for i, c in enumerate(agent_colors(instance.num_agents)):
        r = float(instance.radii[i])
        s, g = pos[instance.starts[i]], pos[instance.goals[i]]
        ax.add_patch(Circle(s, r, fc=c, ec="k", lw=0.5, zorder=3))
        ax.add_patch(Rectangle(g - r, 2 * r, 2 * r, fc="none", ec=c, lw=1.2, zorder=3))
    _start_goal_legend(ax, goal_filled=False)
    ax.set_title(title or f"{instance.meta.get('env', 'instance')}: {instance.num_agents} agents")
    if own:
        fig.tight_layout()
        if path:
            save_atomic(path, lambda tmp: fig.savefig(tmp, dpi=150, bbox_inches="tight"))
        plt.close(fig)


def plot_solution(instance, paths, path: str | None = None, title: str | None = None):
    """Fig. 1 style: one colour per agent, later steps darker."""
    fig, ax = plt.subplots(figsize=(6, 6))
    _base(instance, ax)
    pos = instance.roadmap.positions
    horizon = max(len(p) for p in paths) - 1
    for i, c in enumerate(agent_colors(len(paths))):
        p = np.asarray(paths[i])
        xy = pos[p]
        base = np.array(to_rgb(c))
        if len(p) > 1:
            shade = np.linspace(0.0, 0.6, len(p) - 1)[:, None]
            cols = base * (1 - shade)  # darker with time
            segs = list(np.stack([xy[:-1], xy[1:]], 1))
            ax.add_collection(LineCollection(segs, colors=cols, linewidths=2, zorder=2))
        r = float(instance.radii[i])
        ax.add_patch(Circle(xy[0], r, fc=base, ec="k", lw=0.5, zorder=3))
        ax.add_patch(Rectangle(xy[-1] - r, 2 * r, 2 * r, fc=base * 0.4, ec="k", lw=0.5, zorder=3))
    _start_goal_legend(ax)
    ax.set_title(title or f"{len(paths)} agents, makespan {horizon}")
    fig.tight_layout()
    if path:
        save_atomic(path, lambda tmp: fig.savefig(tmp, dpi=150, bbox_inches="tight"))
    plt.close(fig)


def animate_solution(instance, paths, path: str, substeps: int = 4, fps: int = 12):
    """Animated GIF of the agents moving along their paths (linear interpolation per step)."""
    fig, ax = plt.subplots(figsize=(5, 5))
    _base(instance, ax, show_roadmap=False)
    pos = instance.roadmap.positions
    horizon = max(len(p) for p in paths) - 1
    cols = agent_colors(len(paths))
    circles = [
        ax.add_patch(Circle((0, 0), float(instance.radii[i]), fc=cols[i], ec="k", lw=0.5, zorder=3))
        for i in range(len(paths))
    ]
    for i, p in enumerate(paths):
        g = pos[p[-1]]
        r = float(instance.radii[i])
        ax.add_patch(Rectangle(g - r, 2 * r, 2 * r, fc="none", ec=cols[i], lw=1.0, zorder=2))
    label = ax.set_title("t = 0")

    def at(p, t):
        return pos[p[min(t, len(p) - 1)]]

    def frame(k):
        t, s = divmod(k, substeps)
        a = s / substeps
        for i, p in enumerate(paths):
            circles[i].center = tuple((1 - a) * at(p, t) + a * at(p, t + 1))
        label.set_text(f"t = {k / substeps:.2f}")
        return circles

    anim = animation.FuncAnimation(fig, frame, frames=horizon * substeps + 1, blit=False)
    try:
        save_atomic(path, lambda tmp: anim.save(tmp, writer=animation.PillowWriter(fps=fps)))
    finally:
        plt.close(fig)
