"""`report`: a run's training curves and curricula as PNG figures and a `report.md` beside them."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from corl_inspect.errors import ExperimentError
from corl_inspect.evaluation.curves import curve, progress_of
from corl_inspect.evaluation.evaluate import EVAL_DIR, label_of
from corl_inspect.evaluation.plots import plot_curves
from corl_inspect.evaluation.run_dir import seed_runs

REPORT_DIR = "report"


def write_report(run_dir: Path, reps: int = 1000, printer: Callable[[str], None] = print,
                 seed: int | None = None, episodes: tuple[int, ...] = (0,), animate: bool = True) -> Path:
    run_dir = Path(run_dir)
    seeds = seed_runs(run_dir)
    experiment = seeds[0].experiment()
    out = run_dir / REPORT_DIR
    out.mkdir(exist_ok=True)
    progress = progress_of(seeds)
    names = [*experiment.metrics, "return"]
    figures = []
    for source, title in (("eval", "In-training evaluation (deterministic policy, fixed starts)"),
                          ("train", "Training episodes")):
        panels = []
        for name in names:
            label, scale = label_of(experiment, name)
            panels.append((curve(progress, f"{source}/{name}", reps=reps), label, scale))
        if any(len(c.steps) for c, _, _ in panels):
            figures.append((title, plot_curves(panels, out / f"{source}_curves.png", f"{experiment.name}: {title}")))
    curricula = list(experiment.training.curricula) if experiment.training else []
    if curricula:
        panels = [(curve(progress, f"curriculum/{c}", reps=reps), c, 1.0) for c in curricula]
        figures.append(("Curricula", plot_curves(panels, out / "curricula.png", f"{experiment.name}: curricula",
                                                 columns=min(2, len(panels)))))
    figures += episode_figures(seeds, experiment, out, seed, episodes, animate)
    lines = [f"# Report: {experiment.name}", "", f"Run folder `{run_dir.name}`, {len(seeds)} seed(s):", ""]
    lines += [f"- seed {s.seed}: {len(progress[s.seed])} iterations, "
              f"{int(float(progress[s.seed][-1]['env_steps'])) if progress[s.seed] else 0:,} env steps, "
              f"final checkpoint `{s.checkpoints()[-1].name if s.checkpoints() else 'none'}`" for s in seeds]
    summary = run_dir / EVAL_DIR / "summary.md"
    if summary.is_file():
        lines += ["", "## Final evaluation", "", summary.read_text().split("\n", 2)[2].strip()]
    else:
        lines += ["", "No final evaluation yet: `corl-inspect evaluate` writes one."]
    for title, path in figures:
        lines += ["", f"## {title}", "", f"![{title}]({path.name})"]
        if path.suffix == ".gif":
            lines[-1] = f"![{title}]({path.name}) (animation)"
    (out / "report.md").write_text("\n".join(lines) + "\n")
    printer(f"wrote {out / 'report.md'} and {len(figures)} figure(s)")
    return out / "report.md"


def episode_figures(seeds, experiment, out: Path, seed: int | None, episodes, animate: bool):
    """The episode figure (and animation) of chosen evaluation starts, with the final policy."""
    from corl_inspect.evaluation.episode_figure import episode_animation, episode_figure
    from corl_inspect.evaluation.episode_record import record_episodes
    from corl_inspect.evaluation.evaluate import evaluation_overrides, load_policy

    if experiment.report.episode is None:
        return []
    run = next((s for s in seeds if s.seed == seed), None) if seed is not None else seeds[0]
    if run is None:
        raise ExperimentError("no such seed in the run", key="--seed", given=seed,
                              allowed=", ".join(str(s.seed) for s in seeds))
    if not run.checkpoints():
        return []
    evaluation = run.experiment(evaluation_overrides(experiment, ()))
    start_seed = experiment.training.evaluation.seed if experiment.training else 0
    records = record_episodes(evaluation, load_policy(run.checkpoint("final")), list(episodes), start_seed)
    figures = []
    for r in records:
        stem = f"episode_seed{run.seed}_start{r.episode}"
        title = f"Episode: seed {run.seed}, start {r.episode}"
        figures.append((title, episode_figure(r, out / f"{stem}.png", f"{experiment.name}, seed {run.seed}")))
        if animate:
            figures += [(f"{title}, animation", p) for p in episode_animation(r, out, stem)]
    return figures
