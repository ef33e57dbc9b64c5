"""`report`: a run's training curves and curricula as PNG figures and a `report.md` beside them."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from corl_inspect.evaluation.curves import curve, progress_of
from corl_inspect.evaluation.evaluate import EVAL_DIR, label_of
from corl_inspect.evaluation.plots import plot_curves
from corl_inspect.evaluation.run_dir import seed_runs

REPORT_DIR = "report"


def write_report(run_dir: Path, reps: int = 1000, printer: Callable[[str], None] = print) -> Path:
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
    (out / "report.md").write_text("\n".join(lines) + "\n")
    printer(f"wrote {out / 'report.md'} and {len(figures)} figure(s)")
    return out / "report.md"
