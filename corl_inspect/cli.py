"""`corl-inspect`: the command line.

    corl-inspect check EXPERIMENT [--set KEY=VALUE ...] [--list-modules]   validate, print the resolved file
    corl-inspect rollout EXPERIMENT [--episodes N] [...]       random-policy episodes, summarised
    corl-inspect train EXPERIMENT [--with EXPERIMENT ...] [--seeds S ...] [--timesteps N] [--output DIR]
        [--address A [--insecure-cluster]] [--resume]
    corl-inspect status RUN_DIR                                 the sweep's table, while it runs or after
    corl-inspect evaluate RUN_DIR [--episodes 100] [--checkpoint final|best|PATH] [--seeds S ...] [--set KEY=VALUE ...]
        [--actions mean|sampled] [--output DIR]
    corl-inspect report RUN_DIR
    corl-inspect pool EVAL_DIR EVAL_DIR [...] --output DIR       evaluations of disjoint seeds as one summary
    corl-inspect compare RUN_OR_EVAL_DIR [...] --output DIR [--reference FILE]
    corl-inspect export RUN_DIR [--checkpoint final|best|PATH]
"""
from __future__ import annotations

import argparse
import sys
import time

from corl_inspect.errors import ExperimentError, PluginOutputError
from corl_inspect.load import load_experiment


def _experiment_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiment", nargs="+", help="experiment YAML file(s); later files override earlier ones")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override one value, e.g. env.rewards.delta_v.weight=0.01 (repeatable)")


def _check(args) -> int:
    from corl_inspect.imports import experiment_modules

    # the code that loading will run, said before it runs (a file from elsewhere can be read first)
    modules = experiment_modules(args.experiment, args.overrides)
    print("# imports (code that runs when this experiment loads):", *(f"#   {m.line()}" for m in modules), sep="\n",
          file=sys.stdout if args.list_modules else sys.stderr, flush=True)
    if args.list_modules:
        return 0
    experiment = load_experiment(args.experiment, args.overrides)
    if experiment.algorithm is not None:  # what RLlib alone can check (algorithm.rllib), as train would
        from corl_inspect.training.ppo_config import ppo_config

        ppo_config(experiment)
    from corl_inspect.rollout import checked_steps

    steps = checked_steps(experiment)  # what every plugin returns, against what it declares
    print(experiment.to_yaml(), end="")
    print(f"# {steps} random steps of 2 copies, every plugin output as declared", file=sys.stderr)
    return 0


def _rollout(args) -> int:
    from corl_inspect.rollout import rollout, summary

    experiment = load_experiment(args.experiment, args.overrides)
    start = time.perf_counter()
    episodes = rollout(experiment, args.episodes, args.num_envs, args.seed)
    elapsed = time.perf_counter() - start
    steps = sum(e["length"] for e in episodes)
    print(f"experiment {experiment.name}: random policy, {args.num_envs} copies, seed {args.seed}")
    print(summary(episodes))
    print(f"{steps} steps in the finished episodes, {elapsed:.1f} s")
    return 0


def _train(args) -> int:
    from pathlib import Path

    overrides = list(args.overrides)
    if args.seeds:
        overrides.append(f"training.seeds=[{', '.join(str(s) for s in args.seeds)}]")
    if args.timesteps:
        overrides.append(f"training.timesteps={args.timesteps}")
    budget_given = args.timesteps or any(o.split("=", 1)[0].strip() == "training.timesteps" for o in overrides)

    def loaded(files):
        experiment = load_experiment(files, overrides)
        if args.resume and not budget_given:  # the run's own budget, not the file's, unless one is asked for
            from corl_inspect.training.resume import run_budget

            budget = run_budget(Path(args.output), experiment.name)
            if budget is not None and budget != experiment.training.timesteps:
                print(f"{experiment.name}: resuming at the run folder's budget of {budget:,} env steps per seed "
                      "(--timesteps to change it)")
                experiment = load_experiment(files, [*overrides, f"training.timesteps={budget}"])
        return experiment

    experiment = loaded(args.experiment)
    together = [loaded(file) for file in args.together]  # each with the same --set, --seeds and --timesteps
    from corl_inspect.training.sweep import train

    try:
        results = train(experiment, Path(args.output), address=args.address, resume=args.resume,
                        quiet=not args.verbose, insecure_cluster=args.insecure_cluster, grid_options=args.grid,
                        together=together)
    except KeyboardInterrupt:  # before Tune took over Ctrl-C (planning, Ray's start) or a second one
        print(f"interrupted: `corl-inspect train ... --output {args.output} --resume` goes on from each seed's newest "
              "checkpoint", file=sys.stderr)
        return 130
    if any(r.status == "ERROR" for r in results):
        return 1
    return 130 if any(r.status == "STOPPED" for r in results) else 0  # 130: stopped by Ctrl-C, as shells say


def _run_dirs(args) -> list:
    """The run folder given, a grid's variant folders, or the run folders of experiments trained together."""
    from pathlib import Path

    from corl_inspect.grid import expand_runs

    return expand_runs([Path(args.run_dir)])


def _status(args) -> int:
    from pathlib import Path

    from corl_inspect.grid import together_folders
    from corl_inspect.training.status import render, status_columns, status_from_folder

    together = together_folders(Path(args.run_dir))  # experiments trained together: a row label each
    tables = [status_from_folder(d, label=d.name if together else None) for d in _run_dirs(args)]
    experiment = tables[0][0]
    rows = [row for _, found in tables for row in found]
    print("\n".join(render(rows, experiment, status_columns(experiment), label="experiment" if together else "variant",
                           others=[e for e, _ in tables[1:]] if together else ())))
    return 0


def _evaluate(args) -> int:
    from pathlib import Path

    from corl_inspect.evaluation.evaluate import evaluate_run
    from corl_inspect.run_folder import RunFolder

    runs = _run_dirs(args)
    for run_dir in runs:  # every variant of a grid checked before any variant's eval/ is written anew
        RunFolder(run_dir).load_plan(args.checkpoint, args.seeds)
    for run_dir in runs:  # a grid's variants each into a folder of their own under --output
        output = None if args.output is None else Path(args.output)
        if output is not None and len(runs) > 1:
            output = output / run_dir.name
        evaluate_run(run_dir, episodes=args.episodes, checkpoint=args.checkpoint, overrides=args.overrides,
                     seed=args.seed, reps=args.bootstrap_reps, actions=args.actions, seeds=args.seeds,
                     output=output)
    return 0


def _report(args) -> int:

    from corl_inspect.evaluation.report import write_report

    for run_dir in _run_dirs(args):
        write_report(run_dir, seed=args.seed, episodes=tuple(args.episodes), animate=not args.no_animation)
    return 0


def _compare(args) -> int:
    from pathlib import Path

    from corl_inspect.evaluation.compare import compare_runs

    compare_runs([Path(d) for d in args.run_dirs], Path(args.output), reference=args.reference)
    return 0


def _pool(args) -> int:
    from pathlib import Path

    from corl_inspect.evaluation.pool import pool_evaluations

    pool_evaluations([Path(d) for d in args.evaluations], Path(args.output))
    return 0


def _export(args) -> int:

    from corl_inspect.evaluation.export import export_run

    for run_dir in _run_dirs(args):
        export_run(run_dir, checkpoint=args.checkpoint)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="corl-inspect", description="Spacecraft-inspection RL experiments.")
    sub = parser.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="validate an experiment (its PPO settings through RLlib too) and print it resolved")
    _experiment_args(check)
    check.add_argument("--list-modules", action="store_true",
                       help="only list the modules the experiment would import, importing none of them")
    check.set_defaults(run=_check)
    roll = sub.add_parser("rollout", help="run random-policy episodes and summarise them")
    _experiment_args(roll)
    roll.add_argument("--episodes", type=int, default=16, help="episodes to finish (default 16)")
    roll.add_argument("--num-envs", type=int, default=16, help="environment copies stepped together (default 16)")
    roll.add_argument("--seed", type=int, default=0, help="seed of the episodes and the policy (default 0)")
    roll.set_defaults(run=_rollout)
    tr = sub.add_parser("train", help="train PPO, one Tune trial per seed (embedded Ray, or a cluster with --address)")
    _experiment_args(tr)
    tr.add_argument("--seeds", type=int, nargs="+", help="seeds to train (default: the experiment's training.seeds)")
    tr.add_argument("--timesteps", type=int, help="env steps per seed (default: training.timesteps)")
    tr.add_argument("--output", default="runs", help="folder for run folders (default runs/)")
    tr.add_argument("--address", help="an existing Ray cluster, HOST:PORT of its head or 'auto' (default: "
                                      "RAY_ADDRESS, else Ray embedded on this machine, on loopback only); it must "
                                      "require Ray's token (docs/security.md)")
    tr.add_argument("--insecure-cluster", action="store_true",
                    help="connect to a cluster that does not require a token (anyone who reaches it runs code on it)")
    tr.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2",
                    help="train every combination of these values (repeatable; added to the file's grid:), each "
                         "for every seed, into RUN/<experiment>/<variant>/seed_<s>")
    tr.add_argument("--with", dest="together", action="append", default=[], metavar="EXPERIMENT",
                    help="another experiment trained in the same Tune run (repeatable): the seeds of all queue for "
                         "the same CPUs, each experiment into its own run folder as if trained alone")
    tr.add_argument("--resume", action="store_true", help="continue an interrupted run from its checkpoints")
    tr.add_argument("--verbose", action="store_true", help="show Ray's worker output")
    tr.set_defaults(run=_train)
    st = sub.add_parser("status", help="the sweep's table from its run folder: while it runs (from another shell) "
                                       "or after")
    st.add_argument("run_dir", help="a run folder, RUNS/<experiment>")
    st.set_defaults(run=_status)
    ev = sub.add_parser("evaluate", help="evaluate every seed's frozen policy; IQM and 95 %% CIs over seeds")
    ev.add_argument("run_dir", help="a run folder, RUNS/<experiment>")
    ev.add_argument("--episodes", type=int, default=100, help="episodes per seed (default 100)")
    ev.add_argument("--checkpoint", default="final", help="final (default), best, or a checkpoint folder")
    ev.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override the evaluation env (after training.evaluation.overrides)")
    ev.add_argument("--seed", type=int, help="seed of the starts (default: training.evaluation.seed)")
    ev.add_argument("--seeds", type=int, nargs="+", metavar="S",
                    help="only these seeds (default: every seed folder; the others may still be training)")
    ev.add_argument("--bootstrap-reps", type=int, default=10_000, help="bootstrap resamples (default 10000)")
    ev.add_argument("--output", help="folder for episodes.csv and the summary (default RUN/eval; a grid: one "
                    "folder per variant inside it)")
    ev.add_argument("--actions", choices=["mean", "sampled"], default="mean",
                    help="the policy's Gaussian mean (default, deterministic) or actions drawn from it")
    ev.set_defaults(run=_evaluate)
    rp = sub.add_parser("report", help="training curves (IQM and 95 %% CI over seeds) and curricula as figures")
    rp.add_argument("run_dir", help="a run folder, RUNS/<experiment>")
    rp.add_argument("--seed", type=int, help="seed whose episodes are drawn (default: the first)")
    rp.add_argument("--episodes", type=int, nargs="+", default=[0], help="evaluation starts to draw (default 0)")
    rp.add_argument("--no-animation", action="store_true", help="skip the GIF (and MP4) animation")
    rp.set_defaults(run=_report)
    po = sub.add_parser("pool", help="evaluations of disjoint seeds of one experiment (parts of a sweep trained "
                                     "apart) as the one summary their joint evaluation gives")
    po.add_argument("evaluations", nargs="+", help="eval folders (RUN/eval, or a copy of one) or run folders")
    po.add_argument("--output", required=True, help="folder for the pooled episodes.csv, summary.md and summary.json")
    po.set_defaults(run=_pool)
    cp = sub.add_parser("compare", help="several runs side by side: one table, overlaid IQM training curves")
    cp.add_argument("run_dirs", nargs="+", help="run folders, RUNS/<experiment>, or evaluation folders (pool --output)")
    cp.add_argument("--output", required=True, help="folder for compare.md and the figures")
    cp.add_argument("--reference", help="YAML file of published rows: NAME: {METRIC: [iqm, low, high], note: TEXT}")
    cp.set_defaults(run=_compare)
    ex = sub.add_parser("export", help="each seed's actor as TorchScript (actor.pt) and ONNX (actor.onnx)")
    ex.add_argument("run_dir", help="a run folder, RUNS/<experiment>")
    ex.add_argument("--checkpoint", default="final", help="final (default), best, or a checkpoint folder")
    ex.set_defaults(run=_export)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except (ExperimentError, PluginOutputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
