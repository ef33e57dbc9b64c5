"""How each episode's outcome changes between two evaluations of the same starts.

    .venv/bin/python scripts/outcome_transitions.py BEFORE_DIR AFTER_DIR

BEFORE_DIR and AFTER_DIR are `corl-inspect evaluate` (or `pool`) outputs with an `episodes.csv`
each, made from the same starts (e.g. a policy evaluated as trained and with
`--set env.filters=@experiments/parts/rta.yaml`). Prints, as markdown: the outcome rates per seed
in both, the matrix of outcome before -> after over all episodes, and for the timeouts after,
how many points they had inspected. Refuses two files whose episodes or starts differ.
"""
from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from pathlib import Path

OUTCOMES = ("success", "crash", "lost", "timeout")


def read_episodes(folder: Path) -> dict[tuple[int, int], dict[str, str]]:
    """The episodes of an evaluation, keyed by (seed, episode)."""
    with (folder / "episodes.csv").open(newline="") as f:
        return {(int(r["seed"]), int(r["episode"])): r for r in csv.DictReader(f)}


def same_starts(before: dict, after: dict) -> str | None:
    """None if both hold the same episodes from the same starts, else what differs."""
    if before.keys() != after.keys():
        return f"other episodes: {len(before.keys() ^ after.keys())} (seed, episode) pairs in one only"
    for key, row in before.items():
        for column in (c for c in row if c.startswith("start_")):
            if row[column] != after[key].get(column):
                return f"seed {key[0]} episode {key[1]}: {column} {row[column]} against {after[key].get(column)}"
    return None


def rates_table(before: dict, after: dict) -> list[str]:
    """Outcome percentages per seed, before / after."""
    lines = ["| seed | " + " | ".join(OUTCOMES) + " |", "|---|" + "---:|" * len(OUTCOMES)]
    seeds = sorted({s for s, _ in before})
    for seed in [*seeds, None]:
        cells = []
        for outcome in OUTCOMES:
            pair = []
            for episodes in (before, after):
                rows = [r for (s, _), r in episodes.items() if seed is None or s == seed]
                pair.append(100 * sum(r["outcome"] == outcome for r in rows) / len(rows))
            cells.append(f"{pair[0]:.1f} -> {pair[1]:.1f}")
        lines.append(f"| {'all' if seed is None else seed} | " + " | ".join(cells) + " |")
    return lines


def transition_table(before: dict, after: dict) -> list[str]:
    """Episode counts, outcome before (rows) against outcome after (columns)."""
    counts = Counter((before[k]["outcome"], after[k]["outcome"]) for k in before)
    lines = ["| before \\ after | " + " | ".join(OUTCOMES) + " | all |", "|---|" + "---:|" * (len(OUTCOMES) + 1)]
    for b in OUTCOMES:
        row = [counts[b, a] for a in OUTCOMES]
        lines.append(f"| {b} | " + " | ".join(str(n) for n in row) + f" | {sum(row)} |")
    return lines


def timeout_points(after: dict) -> list[str]:
    """How many points the timed-out episodes had inspected, most common first."""
    points = Counter(int(float(r["points_inspected"])) for r in after.values() if r["outcome"] == "timeout")
    total = sum(points.values())
    if not total:
        return ["no timeouts after"]
    most = ", ".join(f"{p} points: {n}" for p, n in sorted(points.items(), key=lambda x: (-x[1], -x[0]))[:6])
    return [f"{total} timeouts after; points inspected: {most}"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    args = parser.parse_args(argv)
    try:
        before, after = read_episodes(args.before), read_episodes(args.after)
    except (OSError, KeyError, ValueError) as e:
        print(f"error: cannot read episodes.csv of {args.before} and {args.after}: {e}", file=sys.stderr)
        return 2
    problem = same_starts(before, after)
    if problem:
        print(f"error: {args.before} and {args.after} are not evaluations of the same starts: {problem}",
              file=sys.stderr)
        return 2
    print(f"{args.before} -> {args.after}, {len(before)} episodes\n")
    print("\n".join(rates_table(before, after)) + "\n")
    print("\n".join(transition_table(before, after)) + "\n")
    print("\n".join(timeout_points(after)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
