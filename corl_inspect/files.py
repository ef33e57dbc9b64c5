"""Files written so that a reader sees the old one or the whole new one, never half; the CSV reader."""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Iterable

def write_text(path: Path, text: str) -> Path:
    """Write a file so that it is either the old one or the whole new one, never half."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


def write_csv(path: Path, rows: list[dict[str, Any]], columns: Iterable[str] | None = None) -> Path:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(columns if columns is not None else rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)
    return path


def read_csv(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with path.open() as f:
        return list(csv.DictReader(f))
