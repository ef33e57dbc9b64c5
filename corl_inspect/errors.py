"""The one error a user sees for a bad experiment: which file, which key, what was given, what is allowed."""
from __future__ import annotations

from typing import Any

_UNSET = object()


class ExperimentError(ValueError):
    """A bad experiment file, override or plugin reference.

    `str(error)` reads `FILE: KEY: PROBLEM (given: VALUE; allowed: WHAT)`; the parts are also
    attributes, for programs.
    """

    def __init__(
        self,
        problem: str,
        *,
        file: str | None = None,
        key: str | None = None,
        given: Any = _UNSET,
        allowed: str | None = None,
    ) -> None:
        self.problem, self.file, self.key, self.given, self.allowed = problem, file, key, given, allowed
        super().__init__(self._format())

    def _format(self) -> str:
        where = ": ".join(part for part in (self.file, self.key) if part)
        text = f"{where}: {self.problem}" if where else self.problem
        details = []
        if self.given is not _UNSET:
            details.append(f"given: {self.given!r}")
        if self.allowed:
            details.append(f"allowed: {self.allowed}")
        return f"{text} ({'; '.join(details)})" if details else text

    def located(self, file: str | None) -> "ExperimentError":
        """The same error, naming `file` where it named none."""
        if self.file or not file:
            return self
        return ExperimentError(self.problem, file=file, key=self.key, given=self.given, allowed=self.allowed)


class PluginOutputError(ValueError):
    """A plugin returned something other than what it declared (`corl_inspect.output_checks`):
    names the component (`env.SECTION.KEY`) and its plugin."""


def key_path(parts) -> str:
    """('env', 'rewards', 3, 'weight') -> 'env.rewards[3].weight'."""
    text = ""
    for part in parts:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text
