"""The paper's episode figure and an animation, from an `EpisodeRecord`.

Figure: the 3-D path around the origin coloured by time (cyan at the start), the light
direction, points done (green) or not (red) at the end; over time the progress in %, position,
velocity and actions (each held from its step to the next), and per safety filter the control it
passed to the plant over the one asked for, with the steps it changed the command shaded.
Animation: the path growing, points changing colour, the light turning.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

from corl_inspect.evaluation.episode_record import EpisodeRecord  # noqa: E402

AXES = ("x", "y", "z")


def _scene(ax, r: EpisodeRecord, upto: int) -> None:
    """Draw the 3-D scene at frame `upto` on `ax`."""
    span = max(float(np.abs(r.position).max()), 1.0) * 1.05
    if r.points is not None:
        radius = float(np.linalg.norm(r.points, axis=1).max())
        u, v = np.mgrid[0:2 * np.pi:24j, 0:np.pi:12j]
        ax.plot_surface(radius * np.cos(u) * np.sin(v), radius * np.sin(u) * np.sin(v), radius * np.cos(v),
                        color="0.8", alpha=0.25, linewidth=0)
        done = r.done[upto] if r.done is not None else np.zeros(len(r.points), bool)
        ax.scatter(*r.points[done].T, color="tab:green", s=8, depthshade=False)
        ax.scatter(*r.points[~done].T, color="tab:red", s=8, depthshade=False)
    path = r.position[: upto + 1]
    colours = plt.cm.cool(np.linspace(0, 1, len(r.position)))[: upto + 1]
    ax.scatter(*path.T, c=colours, s=3, depthshade=False)
    ax.scatter(*path[-1], color="k", s=20)
    if r.light is not None:
        arrow = r.light[upto] * span * 0.8
        ax.quiver(0, 0, 0, *arrow, color="orange", linewidth=2, arrow_length_ratio=0.1)
    ax.set_xlim(-span, span)
    ax.set_ylim(-span, span)
    ax.set_zlim(-span, span)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def _filter_panel(ax, time: np.ndarray, flags: np.ndarray, controls: dict, key: str) -> None:
    """A filter's panel: the control it passed to the plant (solid) over the one the actuator
    asked for (dashed), each held over the step that led to a frame, and the steps where it
    changed the command shaded; without a (k,) control, the flags alone."""
    ax.fill_between(time, 0, flags.astype(float), step="pre", color="tab:red", alpha=0.25, lw=0,
                    transform=ax.get_xaxis_transform(), label="intervened")
    label = f"{key}\nintervened"
    for name, (desired, passed) in controls.items():
        for j in range(passed.shape[1]):
            axis = AXES[j] if passed.shape[1] == 3 else str(j)
            line, = ax.plot(time, passed[:, j], lw=1, drawstyle="steps-pre", label=f"{name} {axis}")
            ax.plot(time, desired[:, j], lw=0.8, ls="--", alpha=0.6, color=line.get_color(), drawstyle="steps-pre")
        label = f"{key}: {name}\n(dashed: asked)"
    if not controls:
        ax.set_ylim(0, 1.05)
        ax.set_yticks([0, 1])
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=7, ncol=4)
    ax.text(0.01, 0.85, f"intervened on {int(flags[1:].sum())} of {len(flags) - 1} steps", transform=ax.transAxes,
            fontsize=7)


def _held(time: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Actions as held: action k from frame k to frame k+1 (a step plot); the last frame has no
    action of its own, so the one before it is drawn up to the end."""
    if len(actions) < 2:
        return time, actions
    return time, np.concatenate([actions[:-1], actions[-2:-1]])


def episode_figure(r: EpisodeRecord, path: Path, title: str) -> Path:
    fig = draw_episode(r, title)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def draw_episode(r: EpisodeRecord, title: str) -> plt.Figure:
    """The episode figure: the 3-D scene on the left, one panel per time series on the right."""
    series = [("inspected [%]", None if r.progress is None else r.progress[:, None] * 100),
              ("position [m]", r.position), ("velocity [m/s]", r.velocity), ("action", r.actions)]
    series = [(label, data) for label, data in series if data is not None]
    rows = len(series) + len(r.interventions)
    fig = plt.figure(figsize=(15, max(7.5, 1.9 * rows + 1.0)))
    grid = fig.add_gridspec(rows, 2, width_ratios=(1.15, 1.0), left=0.02, right=0.98, bottom=0.07, top=0.90,
                            wspace=0.18, hspace=0.35)
    ax3d = fig.add_subplot(grid[:, 0], projection="3d")
    _scene(ax3d, r, len(r.position) - 1)
    ax3d.set_zlabel("z [m]", labelpad=2)
    light = "" if r.light is None else " (orange: light at the end)"
    fig.suptitle(f"{title}: episode {r.episode}, {r.outcome}{light}", y=0.97)
    first = None
    for k, (label, data) in enumerate(series):
        ax = fig.add_subplot(grid[k, 1], sharex=first)
        first = first or ax
        time, values = _held(r.time, data) if label == "action" else (r.time, data)
        for j in range(values.shape[1]):
            ax.plot(time, values[:, j], lw=1, label=AXES[j] if values.shape[1] == 3 else None,
                    drawstyle="steps-post" if label == "action" else "default")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if values.shape[1] == 3:
            ax.legend(loc="best", fontsize=7, ncol=3)
    for k, (key, flags) in enumerate(r.interventions.items(), start=len(series)):
        ax = fig.add_subplot(grid[k, 1], sharex=first)
        _filter_panel(ax, r.time, flags, r.controls.get(key, {}), key)
    for ax in fig.axes[1:-1]:
        ax.tick_params(labelbottom=False)
    fig.axes[-1].set_xlabel(r.time_label)
    return fig


def episode_animation(r: EpisodeRecord, folder: Path, stem: str, frames: int = 60) -> list[Path]:
    """`stem.gif`, and `stem.mp4` where ffmpeg is installed."""
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    picks = np.unique(np.linspace(0, len(r.position) - 1, min(frames, len(r.position))).round().astype(int))

    def draw(k):
        ax.clear()
        _scene(ax, r, int(picks[k]))
        ax.set_title(f"t = {r.time[picks[k]]:.0f}" + ("" if r.progress is None else
                                                       f", inspected {100 * r.progress[picks[k]]:.0f} %"))

    anim = animation.FuncAnimation(fig, draw, frames=len(picks))
    written = [folder / f"{stem}.gif"]
    anim.save(written[0], writer=animation.PillowWriter(fps=10), dpi=70)
    if shutil.which("ffmpeg"):
        written.append(folder / f"{stem}.mp4")
        anim.save(written[1], writer=animation.FFMpegWriter(fps=10), dpi=100)
    plt.close(fig)
    return written
