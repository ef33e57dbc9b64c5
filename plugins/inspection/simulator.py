"""The Clohessy-Wiltshire inspection simulator: E deputies around a spherical chief under a turning Sun."""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from numba import njit
from pydantic import Field, model_validator

from corl_inspect.plugin import BuildContext, Params, Simulator
from plugins.inspection.clocks import advanced_clocks
from plugins.inspection.cw_dynamics import cw_matrices, cw_step, zero_order_hold
from plugins.inspection.geometry import float64_rows
from plugins.inspection.initial_conditions import sample_initial_conditions
from plugins.inspection.points import deserno_points
from plugins.inspection.sun import sun_direction, wrap_angle

Interval = tuple[float, float]


class InitialConditions(Params):
    """Ranges of the uniform draws at each reset."""

    radius: Interval = Field(description="deputy distance from the chief's centre, m")
    speed: Interval = Field(description="deputy speed, m/s")
    sun_angle: Interval = Field(description="Sun angle in the x-y plane, rad")

    @model_validator(mode="after")
    def _ordered(self):
        for name in ("radius", "speed", "sun_angle"):
            low, high = getattr(self, name)
            if not (0.0 <= low <= high):
                raise ValueError(f"{name} must be [low, high] with 0 <= low <= high, got [{low}, {high}]")
        return self


class CWInspectionParams(Params):
    mean_motion: float = Field(gt=0, description="mean motion n of the chief's orbit, rad/s")
    mass: float = Field(gt=0, description="deputy mass, kg")
    step_size: float = Field(gt=0, description="time step dt, s (thrust held over it)")
    chief_radius: float = Field(gt=0, description="radius of the spherical chief, m")
    num_points: int = Field(ge=1, description="requested inspection points (Deserno gives about this many)")
    sun_distance: float = Field(gt=0, description="distance to the Sun, m (length of shadow rays)")
    initial: InitialConditions


RESET_OPTIONS = ("position", "velocity", "sun_angle")


def delta_v_rows(force: np.ndarray, mass: float, step_size: float) -> np.ndarray:
    """(E,) m/s spent in a step of `step_size` s by forces (E, 3) N on `mass` kg: the L1 norm
    `(|Fx| + |Fy|) + |Fz|` (numpy's order over a row) / mass * step_size; compiled for float64
    rows (`delta_v_rows_reference` otherwise, and in the tests)."""
    if not float64_rows(force):
        return delta_v_rows_reference(force, mass, step_size)
    out = np.empty(force.shape[0])
    _delta_v_rows(force, float(mass), float(step_size), out)
    return out


def delta_v_rows_reference(force: np.ndarray, mass: float, step_size: float) -> np.ndarray:
    """`delta_v_rows` in numpy."""
    thrust = np.abs(force)
    return (thrust[:, 0] + thrust[:, 1] + thrust[:, 2]) / mass * step_size


@njit(cache=True, nogil=True)
def _delta_v_rows(force, mass, step_size, out):  # pragma: no cover - compiled
    for i in range(force.shape[0]):
        out[i] = (abs(force[i, 0]) + abs(force[i, 1]) + abs(force[i, 2])) / mass * step_size


def state_halves(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The position and velocity (E, 3) of states x (E, 6), each C-contiguous: the views of a
    single copy's row (already contiguous), else new arrays in one compiled pass. Readers then
    loop over 3 E contiguous values, where numpy runs a row of 3 at a time through the halves'
    views (E = 1024: a scaled observation costs 10 us through a view, 2 us contiguous)."""
    if x.shape[0] == 1:
        return x[:, :3], x[:, 3:]
    position, velocity = np.empty((x.shape[0], 3)), np.empty((x.shape[0], 3))
    _split_halves(x, position, velocity)
    return position, velocity


@njit(cache=True, nogil=True)
def _split_halves(x, position, velocity):  # pragma: no cover - compiled
    for e in range(x.shape[0]):
        for a in range(3):
            position[e, a] = x[e, a]
            velocity[e, a] = x[e, 3 + a]


class CWInspectionSimulator(Simulator):
    """Deputy state `[x, y, z, vx, vy, vz]` (m, m/s) in Hill's frame, Sun angle (rad) with
    `th_dot = -n`, and the chief's inspection points (m). Exact zero-order-hold steps:
    `x' = state_matrix x + input_matrix force` (6x6, 6x3).

    State arrays: position (E, 3) m, velocity (E, 3) m/s, sun_angle (E,) rad in [0, 2 pi),
    sun_direction (E, 3), delta_v (E,) m/s spent in the last step (L1 over axes), time (E,) s.
    """

    name = "cw_inspection"
    Params = CWInspectionParams

    def __init__(self, params: CWInspectionParams, context: BuildContext) -> None:
        super().__init__(params, context)
        e = context.num_envs
        a, b = cw_matrices(params.mean_motion, params.mass)
        ad, bd = zero_order_hold(a, b, params.step_size)
        self._ad, self._bd = ad, bd
        self.state_matrix, self.input_matrix = ad, bd  # the exact step, for plugins that predict it (RTA)
        self.points = deserno_points(params.num_points, params.chief_radius)
        self.chief_radius = params.chief_radius
        self.mean_motion = params.mean_motion
        self.sun_distance = params.sun_distance
        self._x = np.zeros((e, 6))
        self._sun = np.zeros(e)
        self._dv = np.zeros(e)
        self._time = np.zeros(e)
        # the halves made when the state is first read after each step or reset, the Sun direction
        # by the step's compiled pass or then too (None: not yet)
        self._sun_direction: np.ndarray | None = None
        self._position: np.ndarray | None = None
        self._velocity: np.ndarray | None = None

    def state_spaces(self) -> dict[str, spaces.Box]:
        inf, vec = np.inf, (3,)
        return {
            "position": spaces.Box(-inf, inf, vec, np.float64),
            "velocity": spaces.Box(-inf, inf, vec, np.float64),
            "sun_angle": spaces.Box(0.0, 2 * np.pi, (), np.float64),
            "sun_direction": spaces.Box(-1.0, 1.0, vec, np.float64),
            "delta_v": spaces.Box(0.0, inf, (), np.float64),
            "time": spaces.Box(0.0, inf, (), np.float64),
        }

    def control_spaces(self) -> dict[str, spaces.Box]:
        return {"force": spaces.Box(-np.inf, np.inf, (3,), np.float64)}

    @property
    def state(self) -> dict[str, np.ndarray]:
        if self._position is None:  # computed once per step or reset; every step makes new arrays
            if self._sun_direction is None:  # not made by the step's compiled pass
                self._sun_direction = sun_direction(self._sun)
            self._position, self._velocity = state_halves(self._x)
        return {
            "position": self._position,
            "velocity": self._velocity,
            "sun_angle": self._sun,
            "sun_direction": self._sun_direction,
            "delta_v": self._dv,
            "time": self._time,
        }

    def step(self, controls: dict[str, np.ndarray]) -> None:
        force = controls["force"]
        p = self.params
        self._x = cw_step(self._x, force, self._ad, self._bd)
        sun_step = p.mean_motion * p.step_size
        clocks = advanced_clocks(self._sun, sun_step, force, p.mass, p.step_size, self._time)  # one compiled pass
        if clocks is not None:
            self._sun, self._sun_direction, self._dv, self._time = clocks
            self._position = None  # the halves: made when the state is first read
        else:  # the statements the pass is held to
            self._sun = wrap_angle(self._sun - sun_step)
            self._dv = delta_v_rows(force, p.mass, p.step_size)
            self._time = self._time + p.step_size
            self._sun_direction = self._position = None

    def reset(self, mask: np.ndarray, rng: np.random.Generator, options: dict[str, Any] | None) -> None:
        if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
            raise ValueError(f"reset mask must be ({self.num_envs},) bool, got {mask.shape} {mask.dtype}")
        count = np.count_nonzero(mask)
        init = self.params.initial
        position, velocity, sun = sample_initial_conditions(rng, count, init.radius, init.speed, init.sun_angle)
        for key, value in (options or {}).items():
            if key not in RESET_OPTIONS:
                raise ValueError(f"unknown reset option {key!r}; allowed: {', '.join(RESET_OPTIONS)}")
            shape = (3,) if key != "sun_angle" else ()
            given = np.asarray(value, dtype=float)
            if given.shape == (self.num_envs, *shape):
                given = given[mask]
            try:
                given = np.broadcast_to(given, (count, *shape))
            except ValueError:
                raise ValueError(
                    f"reset option {key!r} must have shape {shape} or {(self.num_envs, *shape)}, got {given.shape}"
                ) from None
            if not np.isfinite(given).all():
                raise ValueError(f"reset option {key!r} must be finite, got {value!r}")
            {"position": position, "velocity": velocity, "sun_angle": sun}[key][...] = given
        self._x, self._sun, self._dv, self._time = _placed_starts(
            mask, position, velocity, wrap_angle(sun), self._x, self._sun, self._dv, self._time)
        self._sun_direction = self._position = None


@njit(cache=True, nogil=True)
def _placed_starts(mask, position, velocity, sun, x, sun_angle, delta_v, time):  # pragma: no cover - compiled
    """New state arrays: the copies `mask` (E,) take the starts' rows (count, 3), (count, 3),
    (count,) in order, their delta-V and time 0; the others keep theirs (the arrays handed out
    before stay as they were)."""
    x, sun_angle, delta_v, time = x.copy(), sun_angle.copy(), delta_v.copy(), time.copy()
    j = 0
    for e in range(mask.shape[0]):
        if mask[e]:
            for a in range(3):
                x[e, a] = position[j, a]
                x[e, 3 + a] = velocity[j, a]
            sun_angle[e] = sun[j]
            delta_v[e] = 0.0
            time[e] = 0.0
            j += 1
    return x, sun_angle, delta_v, time
