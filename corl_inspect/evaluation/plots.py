"""Figures of a run as PNG files (matplotlib, no screen needed)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from corl_inspect.evaluation.curves import Curve  # noqa: E402


def _panels(count: int, columns: int, ylabels: list[str]):
    """A figure with `count` panels on a grid (env steps on every x axis), the rest hidden."""
    rows = max(1, -(-count // columns))
    fig, axes = plt.subplots(rows, columns, figsize=(6 * columns, 3.6 * rows), squeeze=False)
    for ax, label in zip(axes.flat, ylabels):
        ax.set_xlabel("env steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    return fig, list(axes.flat)[:count]


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_curves(curves: list[tuple[Curve, str, float]], path: Path, title: str, columns: int = 2) -> Path:
    """A grid of panels, one per (curve, label, scale): thin lines per seed, the IQM over seeds
    and its 95 % band."""
    fig, axes = _panels(len(curves), columns, [label for _, label, _ in curves])
    for ax, (c, _, scale) in zip(axes, curves):
        for seed, (steps, values) in sorted(c.per_seed.items()):
            ax.plot(steps, values * scale, lw=0.7, alpha=0.35, label=f"seed {seed}")
        if len(c.steps):
            ax.fill_between(c.steps, c.low * scale, c.high * scale, color="C0", alpha=0.25, lw=0, label="95 % CI")
            ax.plot(c.steps, c.iqm * scale, color="C0", lw=2, label="IQM over seeds")
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles[-2:], labels[-2:], loc="upper right")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


def plot_compared(panels: list[tuple[list[tuple[str, Curve]], str, float]], path: Path, title: str,
                  columns: int = 2) -> Path:
    """A grid of panels, one per metric: for each named run its IQM over seeds and 95 % band."""
    fig, axes = _panels(len(panels), columns, [label for _, label, _ in panels])
    for ax, (runs, _, scale) in zip(axes, panels):
        for i, (name, c) in enumerate(runs):
            if len(c.steps):
                ax.fill_between(c.steps, c.low * scale, c.high * scale, color=f"C{i}", alpha=0.2, lw=0)
                ax.plot(c.steps, c.iqm * scale, color=f"C{i}", lw=2, label=f"{name} ({len(c.per_seed)} seeds)")
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=min(4, len(handles)))
    fig.suptitle(f"{title}: IQM over seeds and 95 % CI")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return _save(fig, path)
