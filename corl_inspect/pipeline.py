"""One batched step of an assembled environment, as a short pipeline over plugins.

    actions -> _act (actuators) -> _filter (safety filters) -> _move (simulator.step, then
    simulator.reset where a copy restarts) -> _measure (sensors) -> _end_flags (dones)
    -> _rewards -> _outcomes -> _observation -> _info

Autoreset is gymnasium's NEXT_STEP mode: the step after a copy's episode ended resets that copy
(its action is ignored, its reward is 0, it is neither terminated nor truncated), so `reset` and
the restart of a copy run through the same stages. `restart(mask)` restarts copies at once
instead (same-step autoreset, what Stable-Baselines3 expects: `corl_inspect.sb3`): the sensors
and observation slices then run a second time in that step, for the other copies at an
unchanged state, which leaves their memory as it was (the Sensor contract); actuators, filters,
dones and rewards do not run (the restarted copies' actuator and filter signals are those of
the step that ended their episode).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from corl_inspect.action_rows import PASSED_DTYPES, zeroed_where_started
from corl_inspect.end_rows import all_finite, count_step, outcome_rows, summed_terms
from corl_inspect.episodes import EpisodeAccumulator
from corl_inspect.errors import PluginOutputError
from corl_inspect.output_checks import OutputChecks
from corl_inspect.run_parameters import RunParameters
from corl_inspect.plugin import ParameterError, Plugin, Signals, SignalSpaces, Simulator
from corl_inspect.schema import REWARD_TERMS, MetricSpec, reward_term_info
from corl_inspect.spaces import concat_boxes
from corl_inspect.teacher import ACTIVE as TEACHER_ACTIVE, TARGET as TEACHER_TARGET, Teacher

INFO_LEVELS = ("full", "episode")  # full: every env.info quantity and reward term; episode: outcomes only
INFO_LAYOUTS = ("vector", "copy")  # gymnasium's vector layout (each key beside its `_key` mask); one copy's (E = 1)


@dataclass(frozen=True)
class KeyedPlugin:
    """A built plugin and its key in the experiment (its signal source, log and override name)."""

    key: str
    plugin: Any


class Pipeline:
    """The environment's plugins in running order, with the per-copy episode bookkeeping."""

    def __init__(
        self,
        num_envs: int,
        simulator: Simulator,
        sections: Mapping[str, list[KeyedPlugin]],
        info: dict[str, tuple[str, str]],
        metrics: Mapping[str, MetricSpec],
        signal_spaces: SignalSpaces,
        info_level: str = "full",
        check_outputs: str = "first",
        files: Mapping[str, str | None] | None = None,
        built_from: Mapping[str, str] | None = None,
        origins: Mapping[tuple, str] | None = None,
        info_layout: str = "vector",
    ) -> None:
        if info_level not in INFO_LEVELS:
            raise ValueError(f"info must be one of {', '.join(INFO_LEVELS)}, got {info_level!r}")
        if info_layout not in INFO_LAYOUTS or (info_layout == "copy" and num_envs != 1):
            raise ValueError(f"info_layout must be one of {', '.join(INFO_LAYOUTS)} ('copy' for one copy only), "
                             f"got {info_layout!r} for {num_envs} copies")
        self.info_layout = info_layout
        self.num_envs, self.simulator, self.sections = num_envs, simulator, dict(sections)
        self.actuators, self.filters, self.sensors = sections["actuators"], sections["filters"], sections["sensors"]
        self.observations, self.dones, self.rewards = sections["observation"], sections["dones"], sections["rewards"]
        self.info_sources, self.signal_spaces, self.info_level = info, signal_spaces, info_level
        # each plugin's output against what it declares; `files`: 'sensors.camera' -> the file that configured it
        checked = ["simulator", *(f"{section}.{p.key}" for section, parts in sections.items() for p in parts)]
        self.checks = OutputChecks(check_outputs, num_envs, files, expected=checked)
        # what every step needs, computed once
        self.action_space = concat_boxes([a.plugin.action_space() for a in self.actuators])
        slices = [o.plugin.space() for o in self.observations]
        self._observation_slices = slices
        self.observation_space = concat_boxes(slices)
        self._observation_edges = np.cumsum([s.shape[0] for s in slices])
        self._observation_shapes = [(num_envs, int(s.shape[0])) for s in slices]  # each part's (E, width)
        self._actions_shape = (num_envs, self.action_space.shape[0])  # what `step` takes
        self._copies = (num_envs,)  # the shape of a done's flags and a reward's terms
        self.action_splits = np.cumsum([int(np.prod(a.plugin.action_space().shape)) for a in self.actuators])[:-1]
        self._outcome_names = np.array(["", *(d.key for d in self.dones)])  # outcome code -> name
        self._outcome_strs = [str(name) for name in self._outcome_names]  # the same as Python strings
        self._truncates = np.array([False, *(d.plugin.truncates for d in self.dones)])  # outcome code -> truncation?
        self._by_path = {f"{section}.{p.key}": p.plugin for section, parts in self.sections.items() for p in parts}
        self.parameters = RunParameters(simulator, self.sections, self._by_path, files, built_from, origins)
        self._all = np.ones(num_envs, dtype=bool)
        self._mask_keys = {name: "_" + name for name in info}  # gymnasium's `_key` beside each info key
        self._term_masks = {"_" + r.key: self._all for r in self.rewards}
        self._term_info = {r.key: reward_term_info(r.key) for r in self.rewards}
        self._done_keys = [d.key for d in self.dones]
        self._reward_keys = [r.key for r in self.rewards]
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.needs_reset = np.ones(num_envs, dtype=bool)
        self._restarting = True  # needs_reset.any(): set with needs_reset (the outcome pass, restart)
        self.episodes = EpisodeAccumulator(num_envs, metrics)
        self.last_signals: Signals = {}  # the latest step's signals, for recorders (figures); not copied
        self.teacher: Teacher | None = None  # set by `assemble` where a filter teaches the policy

    # --- the two entry points ---------------------------------------------------------------
    def reset(self, rng: np.random.Generator, options: dict[str, Any] | None = None):
        """Start a new episode in every copy. Returns (obs, info)."""
        started = self._all
        signals = self._act(np.zeros((self.num_envs, self.action_space.shape[0])))
        self._filter(signals, idle=True)
        if self.teacher is not None:
            self.teacher.idle()
        self.simulator.reset(started, rng, options)
        self.steps[:] = 0
        obs, _, _, _, info = self._after_motion(started, signals)
        return obs, info

    def restart(self, mask: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new episode now in the copies `mask` (those whose episode ended this step),
        leaving the others as they are. Returns (obs, info) whose `mask` rows are the new
        episodes' first (the other rows: use the step's). The next `step` moves every copy."""
        if not mask.any():
            raise ValueError("restart needs at least one copy to restart")
        # actuators and filters do not run (their memory stays the other copies'): their signals
        # are this step's, for every copy
        signals = {p.key: self.last_signals[p.key] for p in (*self.actuators, *self.filters)}
        self.simulator.reset(mask, rng, None)
        self.steps[mask] = 0
        self.needs_reset = self.needs_reset & ~mask
        self._restarting = bool(self.needs_reset.any())
        self._measure(signals, mask)
        quiet = np.zeros(self.num_envs, dtype=bool)
        signals["dones"] = {d.key: quiet for d in self.dones}  # nothing ends, nothing is paid, at a start
        terms = {r.key: np.zeros(self.num_envs) for r in self.rewards}
        obs = self._observation(signals)
        return obs, self._info(signals, mask, np.zeros(self.num_envs), terms, np.zeros(self.num_envs, np.int64),
                               any_ended=False, restart=True)

    def step(self, actions: np.ndarray, rng: np.random.Generator):
        """Advance every copy one step; copies whose episode ended last step restart instead."""
        started = self.needs_reset
        actions = self._checked(actions, started)  # a restarting copy's action is ignored: zeros
        signals = self._act(actions)
        controls = self._filter(signals)
        if self.teacher is not None:
            self.teacher.observe(actions, signals)
            self.teacher.active &= ~started[:, None]  # a restarting copy's step is its new episode's first: nothing taught
        self._move(controls, started, rng)
        return self._after_motion(started, signals)

    def _after_motion(self, started: np.ndarray, signals: Signals):
        """The stages after the simulator moved, the same for a reset and a step."""
        running = ~started
        self._measure(signals, started)
        flags, outcome = self._end_flags(signals, running)
        terms, reward = self._rewards(signals, flags, running)
        code, terminated, truncated, any_ended = self._outcomes(outcome)
        obs = self._observation(signals)
        return obs, reward, terminated, truncated, self._info(signals, started, reward, terms, code, any_ended)

    # --- the stages, in running order --------------------------------------------------------
    def _checked(self, actions: np.ndarray, started: np.ndarray) -> np.ndarray:
        """The actions as a new (E, A) float64 array, zeros in the copies `started`; refused by
        name where the shape is not (E, A) or any value (a started copy's too) is not finite."""
        if type(actions) is not np.ndarray or actions.dtype not in PASSED_DTYPES:  # float32 is widened compiled
            actions = np.asarray(actions, dtype=np.float64)
        expected = self._actions_shape
        if actions.shape != expected:  # never reshaped: a fitting size in another shape mixes up copies
            raise ValueError(f"actions must have shape {expected} (copies, action size), got {actions.shape}")
        zeroed, finite = zeroed_where_started(actions, started)
        if not finite:
            bad = np.flatnonzero(~np.isfinite(actions).all(axis=1))
            raise ValueError(
                f"action contains NaN or inf in copies {bad[:8].tolist()} (first: {actions[bad[0]].tolist()}); "
                f"actions must be finite numbers, nominally in [{self.action_space.low[0]}, {self.action_space.high[0]}]"
            )
        return zeroed

    def _act(self, actions: np.ndarray) -> Signals:
        """Each actuator's slice of the actions -> its controls, as that actuator's signals."""
        slices = np.split(actions, self.action_splits, axis=1) if len(self.actuators) > 1 else [actions]
        signals = {}
        try:
            for a, s in zip(self.actuators, slices):
                signals[a.key] = a.plugin.act(s)
        except ParameterError as exc:
            raise self.parameters.error(f"actuators.{a.key}", a.plugin, exc) from None
        if self.checks.pending:
            for a in self.actuators:
                self.checks.fields(f"actuators.{a.key}", a.plugin, signals[a.key], self.signal_spaces[a.key])
        return signals

    def _filter(self, signals: Signals, idle: bool = False) -> dict[str, np.ndarray]:
        """The simulator's controls: the actuators', each filter in turn replacing those it guards,
        given the state before the step. Each filter's outputs become its signals; `idle` (at
        reset, where nothing steps) passes the controls through and reports every other field as
        zeros (no intervention, no correction)."""
        if not self.filters and len(signals) == 1:
            return dict(next(iter(signals.values())))  # the one actuator's controls (a copy: its signals stay)
        controls = {k: v for actuator_controls in signals.values() for k, v in actuator_controls.items()}
        if not self.filters:
            return controls
        signals["sim"] = self.simulator.state
        signals["episode"] = {"step": self.steps}
        for f in self.filters:
            if idle:
                out = {name: np.zeros((self.num_envs, *space.shape), space.dtype)
                       for name, space in self.signal_spaces[f.key].items()}
                out |= {name: controls[name] for name in f.plugin.filtered_controls()}
            else:
                try:
                    out = f.plugin.apply(signals)
                except ParameterError as exc:
                    raise self.parameters.error(f"filters.{f.key}", f.plugin, exc) from None
                if self.checks.pending:
                    self.checks.fields(f"filters.{f.key}", f.plugin, out, self.signal_spaces[f.key])
            signals[f.key] = out
            controls.update({name: out[name] for name in f.plugin.filtered_controls()})
        return controls

    def _move(self, controls: dict[str, np.ndarray], started: np.ndarray, rng: np.random.Generator) -> None:
        """The simulator steps every copy, then draws new starts for the copies that restart."""
        self.simulator.step(controls)
        count_step(self.steps, started)  # in place: +1, 0 where a copy restarts
        if self._restarting:  # some copy's episode ended at the last step (`started`: those)
            self.simulator.reset(started, rng, None)

    def _measure(self, signals: Signals, started: np.ndarray) -> None:
        """The simulator's state, the step count and every sensor's fields, into `signals`."""
        signals["sim"] = self.simulator.state
        if self.checks.pending:
            self.checks.fields("simulator", self.simulator, signals["sim"], self.signal_spaces["sim"])
        signals["episode"] = {"step": self.steps}
        for sensor in self.sensors:
            try:
                signals[sensor.key] = sensor.plugin.measure(signals, started)
            except ParameterError as exc:
                raise self.parameters.error(f"sensors.{sensor.key}", sensor.plugin, exc) from None
            if self.checks.pending:
                self.checks.fields(f"sensors.{sensor.key}", sensor.plugin, signals[sensor.key],
                                   self.signal_spaces[sensor.key])
        self.last_signals = signals

    def _end_flags(self, signals: Signals, running: np.ndarray) -> tuple[dict[str, np.ndarray], tuple]:
        """Each done's (E,) flag (never for a copy that starts now) by key, also as
        `signals["dones"]`, and the outcome pass's result on them (for `_outcomes`)."""
        flags = np.empty((len(self.dones), self.num_envs), dtype=bool)  # one done a row
        for row, d in enumerate(self.dones):
            try:
                flag = d.plugin.check(signals)
            except ParameterError as exc:
                raise self.parameters.error(f"dones.{d.key}", d.plugin, exc) from None
            if self.checks.pending:
                self.checks.flags(f"dones.{d.key}", d.plugin, flag)
            if type(flag) is np.ndarray and flag.shape == self._copies:
                flags[row] = flag  # as bool: never integers used as indices
            else:  # the numpy statement, which broadcasts a scalar; anything but (E,) is refused by name
                flags[row] = self._one_per_copy(np.asarray(flag, dtype=bool) & running, flag, f"dones.{d.key}",
                                                d.plugin, "a done returns (E,) bool, one flag per copy")
        outcome = outcome_rows(flags, running, self._truncates)  # the rows become flag & running
        signals["dones"] = by_key = dict(zip(self._done_keys, flags))
        return by_key, outcome

    def _rewards(self, signals: Signals, flags: dict[str, np.ndarray], running: np.ndarray):
        """Each term by key (0 for a copy that starts now) and their (E,) sum, which must be finite."""
        table = np.empty((len(self.rewards), self.num_envs))  # float64 terms, one a row, summed compiled
        computed, plain = [], True
        for row, r in enumerate(self.rewards):
            try:
                term = r.plugin.compute(signals, flags)
            except ParameterError as exc:
                raise self.parameters.error(f"rewards.{r.key}", r.plugin, exc) from None
            if self.checks.pending:
                self.checks.values(f"rewards.{r.key}", r.plugin, term)
            if type(term) is np.ndarray and term.dtype == np.float64 and term.shape == self._copies:
                table[row] = term
            else:
                plain = False  # another dtype keeps its own in np.where and in the sum; a scalar broadcasts
            computed.append(term)
        if plain:
            reward, finite = summed_terms(table, running)
            terms = dict(zip(self._reward_keys, table))
        else:
            terms = {r.key: self._one_per_copy(np.where(running, term, 0.0), term, f"rewards.{r.key}", r.plugin,
                                               "a reward returns (E,) floats, one per copy")
                     for r, term in zip(self.rewards, computed)}
            with np.errstate(over="ignore", invalid="ignore"):  # a sum that overflows is refused below
                reward = np.asarray(sum(terms.values()) if terms else np.zeros(self.num_envs), dtype=np.float64)
            finite = bool(np.isfinite(reward).all())
        if not finite:
            self.checks.refuse_non_finite_reward(terms, {r.key: r.plugin for r in self.rewards})
        return terms, reward

    def _one_per_copy(self, value: np.ndarray, given: Any, where: str, plugin: Plugin, contract: str) -> np.ndarray:
        """`value` (made of the plugin's output `given`) if it is (E,), else a PluginOutputError
        naming the plugin (never spread or cut across copies), whatever `check_outputs` says."""
        if value.shape != self._copies:
            raise PluginOutputError(f"{self.checks.named(where, plugin)} returned an array of shape "
                                    f"{np.shape(given)}; {contract}")
        return value

    def _outcomes(self, outcome: tuple):
        """(E,) outcome codes (0: running, i: the i-th done, the first listed that fired wins),
        the terminated and truncated flags, and whether any copy ended: `outcome`, the pass
        `_end_flags` ran; the copies that ended restart at the next step."""
        code, self.needs_reset, terminated, truncated, any_ended = outcome
        self._restarting = any_ended
        return code, terminated, truncated, any_ended

    def _observation(self, signals: Signals) -> np.ndarray:
        parts = []
        try:
            for o in self.observations:
                parts.append(o.plugin.observe(signals))
        except ParameterError as exc:
            raise self.parameters.error(f"observation.{o.key}", o.plugin, exc) from None
        if self.checks.pending:
            for o, part, space in zip(self.observations, parts, self._observation_slices):
                self.checks.array(f"observation.{o.key}", o.plugin, part, space)
        try:
            wrong = [part.shape for part in parts] != self._observation_shapes  # never broadcast into every copy
        except AttributeError:  # a list, a number: each part in turn, by numpy's shape of it
            wrong = True
        if wrong:
            self.checks.refuse_observation_shapes(self.observations, parts, self._observation_shapes)
        # one float32 array, each part cast as astype would (round to nearest), in one call
        obs = np.concatenate(parts, axis=1, dtype=np.float32, casting="unsafe")  # one part at least (schema)
        if not all_finite(obs):
            self.checks.refuse_non_finite_observation(self.observations, self._observation_edges, obs)
        return obs

    def _info(self, signals: Signals, started: np.ndarray, reward: np.ndarray, terms: dict[str, np.ndarray],
              code: np.ndarray, any_ended: bool = True, restart: bool = False) -> dict[str, Any]:
        """Raw quantities in gymnasium's vector layout: each key beside a `_key` mask. On the
        step an episode ends (only then), `episode` (masked to the copies that ended) holds gymnasium's
        `r`, `l`, `t` and the experiment's metrics (`episodes`); with `info_layout="copy"` the
        one copy's info instead (`_copy_info`). `any_ended` False: no copy's
        episode ended (code 0 everywhere), as the outcome pass found."""
        raw = {name: signals[source][field] for name, (source, field) in self.info_sources.items()}
        raw_terms = raw | {self._term_info[k]: v for k, v in terms.items()}
        if restart:
            self.episodes.restart(started, raw_terms)
        else:
            self.episodes.add(started, reward, raw_terms)
        if self.info_layout == "copy":
            return self._copy_info(raw, terms, code, any_ended)
        mask = self._all
        info: dict[str, Any] = {}
        if self.info_level == "full":
            for name, value in raw.items():
                info[name], info[self._mask_keys[name]] = value, mask
            info[REWARD_TERMS] = terms | self._term_masks
            info["_" + REWARD_TERMS] = mask
        info["outcome"], info["_outcome"] = self._outcome_names.take(code), mask
        info["episode_step"], info["_episode_step"] = self.steps.copy(), mask
        if self.teacher is not None:
            info[TEACHER_TARGET], info["_" + TEACHER_TARGET] = self.teacher.target, mask
            info[TEACHER_ACTIVE], info["_" + TEACHER_ACTIVE] = self.teacher.active, mask
        if any_ended:  # as gymnasium's RecordEpisodeStatistics: only on a step an episode ended, 0 elsewhere
            ended = code > 0
            if ended.any():
                info["episode"], info["_episode"] = self.episodes.finished(ended), ended
        return info

    def _copy_info(self, raw: dict[str, np.ndarray], terms: dict[str, np.ndarray], code: np.ndarray,
                   any_ended: bool) -> dict[str, Any]:
        """The one copy's info, as `single_env.unbatch_info` makes it of the vector layout: the
        same keys in the same order without masks (at E = 1 every entry is the copy's; no key of
        info, of a reward term or of a metric starts with '_', the experiment refuses it), (E,)
        values as Python numbers, (E, ...) values as the copy's row."""
        info: dict[str, Any] = {}
        if self.info_level == "full":
            for name, value in raw.items():
                info[name] = value.item(0) if value.ndim == 1 else value[0]
            info[REWARD_TERMS] = {key: value.item(0) for key, value in terms.items()}
        info["outcome"] = self._outcome_strs[code.item(0)]
        info["episode_step"] = self.steps.item(0)
        if self.teacher is not None:
            info[TEACHER_TARGET], info[TEACHER_ACTIVE] = self.teacher.target[0], self.teacher.active[0]
        if any_ended and code.item(0) > 0:
            episode = self.episodes.finished(code > 0)
            info["episode"] = {key: value.item(0) for key, value in episode.items() if key[0] != "_"}
        return info

    def plugins(self) -> dict[str, Any]:
        """Every plugin by its place: 'simulator', then 'SECTION.KEY' in running order."""
        return {"simulator": self.simulator, **self._by_path}

    # --- run-time parameters (corl_inspect.run_parameters) -------------------------------------
    def get_parameter(self, path: str) -> Any:
        return self.parameters.get(path)

    def set_parameter(self, path: str, value: Any) -> None:
        self.parameters.set(path, value)
