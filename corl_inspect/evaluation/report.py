"""`report`: a run's training curves and curricula as PNG figures and a `report.md` beside them."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from corl_inspect.errors import ExperimentError
from corl_inspect.evaluation.curves import curve, progress_of
from corl_inspect.evaluation.summary import summary_body
from corl_inspect.evaluation.plots import plot_curves
from corl_inspect.experiment import Experiment
from corl_inspect.run_folder import PROGRESS_SOURCES, REPORT_DIR, REPORT_FILE, LoadPlan, RunFolder, SeedFolder
from corl_inspect.saved_state import check_checkpoint


def write_report(run_dir: Path, reps: int = 1000, printer: Callable[[str], None] = print,
                 seed: int | None = None, episodes: tuple[int, ...] = (0,), animate: bool = True) -> Path:
    run = RunFolder(Path(run_dir))
    seeds = run.checked_seeds()
    drawn = _drawn_seed(seeds, seed)
    # the episode figure runs the final policy of one seed: checked, and said, before anything loads
    printer(LoadPlan(run, {drawn.seed: check_checkpoint(drawn.checkpoint("final"))} if drawn.checkpoints() else {})
            .describe())
    experiment = seeds[0].experiment()
    out = run.output_dir(REPORT_DIR)
    progress = progress_of(seeds)
    figures = []
    for source, title in PROGRESS_SOURCES.items():
        panels = []
        for name in experiment.reported_columns:
            measure = experiment.measure(name)
            panels.append((curve(progress, f"{source}/{name}", reps=reps), measure.label, measure.scale))
        if any(len(c.steps) for c, _, _ in panels):
            figures.append((title, plot_curves(panels, out / f"{source}_curves.png", f"{experiment.name}: {title}")))
    if experiment.curricula:
        panels = [(curve(progress, f"curriculum/{c}", reps=reps), c, 1.0) for c in experiment.curricula]
        figures.append(("Curricula", plot_curves(panels, out / "curricula.png", f"{experiment.name}: curricula",
                                                 columns=min(2, len(panels)))))
    figures += episode_figures(seeds, experiment, out, drawn, episodes, animate)
    lines = [f"# Report: {experiment.name}", "", f"Run folder `{run.path.name}`, {len(seeds)} seed(s):", ""]
    lines += [f"- seed {s.seed}: {len(progress[s.seed])} iterations, "
              f"{int(float(progress[s.seed][-1]['env_steps'])) if progress[s.seed] else 0:,} env steps, "
              f"final checkpoint `{s.checkpoints()[-1].name if s.checkpoints() else 'none'}`" for s in seeds]
    summary = run.summary()
    if summary is not None:
        lines += ["", "## Final evaluation", "", summary_body(summary).strip()]
    else:
        lines += ["", "No final evaluation yet: `corl-inspect evaluate` writes one."]
    for title, path in figures:
        lines += ["", f"## {title}", "", f"![{title}]({path.name})"]
        if path.suffix == ".gif":
            lines[-1] = f"![{title}]({path.name}) (animation)"
    (out / REPORT_FILE).write_text("\n".join(lines) + "\n")
    printer(f"wrote {out / REPORT_FILE} and {len(figures)} figure(s)")
    return out / REPORT_FILE


def _drawn_seed(seeds: list[SeedFolder], seed: int | None) -> SeedFolder:
    """The seed whose episodes the report draws (`--seed`, default the first)."""
    run = next((s for s in seeds if s.seed == seed), None) if seed is not None else seeds[0]
    if run is None:
        raise ExperimentError("no such seed in the run", key="--seed", given=seed,
                              allowed=", ".join(str(s.seed) for s in seeds))
    return run


def episode_figures(seeds: list[SeedFolder], experiment: Experiment, out: Path, run: SeedFolder, episodes,
                    animate: bool):
    """The episode figure (and animation) of chosen evaluation starts, with the final policy."""
    from corl_inspect.evaluation.episode_figure import episode_animation, episode_figure
    from corl_inspect.evaluation.episode_record import record_episodes
    from corl_inspect.load import evaluation_experiment
    from corl_inspect.policy import load_policy

    if experiment.report.episode is None:
        return []
    if not run.checkpoints():
        return []
    evaluation = evaluation_experiment(run.experiment() if run is not seeds[0] else experiment)
    records = record_episodes(evaluation, load_policy(run.checkpoint("final")), list(episodes),
                              experiment.evaluation_seed)
    figures = []
    for r in records:
        stem = f"episode_seed{run.seed}_start{r.episode}"
        title = f"Episode: seed {run.seed}, start {r.episode}"
        figures.append((title, episode_figure(r, out / f"{stem}.png", f"{experiment.name}, seed {run.seed}")))
        if animate:
            figures += [(f"{title}, animation", p) for p in episode_animation(r, out, stem)]
    return figures
