"""What a run folder records about how it was made: git revision, versions, command, time."""
from __future__ import annotations

import platform
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path


def git_revision(cwd: Path | None = None) -> dict:
    """`{"commit": sha or None, "dirty": bool or None}` of the checkout holding the code."""
    where = cwd or Path(__file__).resolve().parent

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", *args], cwd=where, capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def run_info(extra: dict | None = None) -> dict:
    versions = {}
    for package in ("corl-inspect", "ray", "torch", "gymnasium", "numpy", "numba", "pydantic"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return {
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "git": git_revision(),
        "command": sys.argv,
        "python": platform.python_version(),
        "host": platform.node(),
        "versions": versions,
        **(extra or {}),
    }
