"""Run time assurance for inspection: the nearest safe force to the policy's, every step.

An active-set-invariance filter (`docs/safety.md`): it passes a force that keeps the next state
in the safe set unchanged and otherwise replaces it by the nearest one that meets the filter's
constraints, each sufficient for the next state to be safe (the QP of `rta_qp`, over the rows of
`rta_model`). The safe set keeps the deputy outside the crash
radius and inside the lost radius, under the speed limit v0 + v1 |p|, and always able to stop in
one step inside that shell; from every state in it the filter finds an allowed force, so every
enforced constraint holds at every step of the exact discrete-time plant. The plant (the exact
step) comes from the simulator, the thrust limit from the actuator it guards, the radii from the
crash and lost dones when the env is built: nothing is a second copy in the file (and the
framework refuses to change those dones' parameters while the env runs: the walls stay as built).
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pydantic import Field

from corl_inspect.plugin import (BuildContext, ComponentKey, Filter, ParameterError, Params, SignalRef, Signals,
                                 read_signal)
from plugins.inspection.chief import GuardedPlant
from plugins.inspection.geometry import norm_rows
from plugins.inspection.rta_model import RtaModel
from plugins.inspection.rta_qp import nearest_allowed
from plugins.inspection.rta_rows_kernel import constraint_rows_compiled


class SpeedLimit(Params):
    base: float = Field(gt=0, description="v0, m/s: the speed allowed at the chief's centre")
    per_distance: float | None = Field(None, ge=0, description=(
        "v1, 1/s: speed allowed per m of distance; omitted: 2n, from the simulator's mean motion "
        "(the reference's choice, so not a second copy of n in the file)"))


class RtaParams(Params):
    control: SignalRef = Field(description="the force it guards, an actuator's signal, e.g. thrusters.force")
    position: SignalRef = Field(description="deputy position before the step, m: sim.position (the state the "
                                            "simulator's exact step predicts)")
    velocity: SignalRef = Field(description="deputy velocity before the step, m/s: sim.velocity")
    crash: ComponentKey = Field(description="the crash done: the filter keeps |p| at or above its radius")
    lost: ComponentKey = Field(description="the lost done: the filter keeps |p| at or below its distance")
    speed_limit: SpeedLimit
    brake_margin: float = Field(gt=0, description="eps, N: thrust kept in reserve for braking and for the backup's push")
    rest_margin: float = Field(gt=0, description="delta, m: how far inside the shell a braked deputy comes to rest")
    safe_starts: bool = Field(False, description="an episode that starts outside the safe set is an error")
    enabled: bool = Field(True, description="false: every force passes unchanged (the policy alone, still "
                                            "flagging states outside the safe set)")
    shadow: bool = Field(False, description="true: the filter finds the nearest allowed force but passes the "
                                            "desired one (the policy alone, with `proposed_correction` saying how far "
                                            "the filter would have moved it, N)")
    shadow_fraction: float = Field(0.0, ge=0, le=1, description=(
        "the share of episodes flown in shadow mode (each copy's episode is in or out as a whole, by a "
        "deterministic low-discrepancy sequence over copies and episodes): 0 guards every episode, 1 is "
        "shadow: true; tunable, so a curriculum can wean a policy off the filter"))


class InspectionRta(Filter):
    """Outputs the filtered `force` (E, 3) N, `intervened` (E,), `correction` (E,) = |force - desired| N,
    `proposed_correction` (E,) N, how far the nearest allowed force lies from the desired one (the
    correction, or in shadow mode what it would have been), and `outside` (E,): the state before the
    step was outside the safe set, where nothing is guaranteed and the filter brakes (the brake
    command clipped to the thrust box), and `allowed_force` (E, 3) N, the force it would pass on
    when guarding (the filtered force, also in shadow mode: what `algorithm.imitation` teaches)."""

    name = "inspection_rta"
    Params = RtaParams
    simulator_interface = GuardedPlant
    correction_label = "summed correction [N]"  # |u - u_desired| summed over the episode
    tunable = ("enabled", "shadow", "shadow_fraction")

    @classmethod
    def inputs(cls, params: RtaParams) -> dict[str, str]:
        return {"control": params.control, "position": params.position, "velocity": params.velocity}

    def __init__(self, params: RtaParams, context: BuildContext) -> None:
        super().__init__(params, context)
        sim: GuardedPlant = context.simulator
        source, self._field = params.control.split(".", 1)
        space = context.signal_spaces[source][self._field]
        if space.shape != (3,) or not (np.all(space.high == space.high[0]) and np.all(space.low == -space.high)):
            raise ParameterError("the guarded control must be a (3,) force with the same symmetric limit on every axis",
                                 "control", given=params.control, allowed=f"an actuator's (3,) force; {source}.{self._field} "
                                 f"is {space}")
        self.max_thrust = float(space.high[0])
        for param, field in (("position", "position"), ("velocity", "velocity")):  # what state_matrix predicts
            if getattr(params, param) != f"sim.{field}":
                raise ParameterError(f"the filter predicts the simulator's own state [p, v] with its exact step, so "
                                     f"{param} must be that state's", param, given=getattr(params, param),
                                     allowed=f"sim.{field}")
        crash, lost = self._done(context, "crash", params.crash), self._done(context, "lost", params.lost)
        self.model = RtaModel(
            np.ascontiguousarray(sim.state_matrix, dtype=float), np.ascontiguousarray(sim.input_matrix, dtype=float),
            self.max_thrust,
            crash_radius=float(sim.chief_radius) + crash.buffer, lost_radius=lost.max_distance,
            speed_base=params.speed_limit.base, speed_per_distance=self.speed_per_distance(params, sim),
            brake_margin=params.brake_margin, rest_margin=params.rest_margin)
        failed = {name: c for name, c in self.model.certificate_conditions().items() if not c[0] >= 0}
        if failed:
            text = "; ".join(f"{name.split(': ', 1)[1]} (short by {-margin:.4g})" for name, (margin, _) in failed.items())
            params_of = {"brake_margin": "brake_margin", "rest_margin": "rest_margin", "speed_base": "speed_limit.base",
                         "speed_per_distance": "speed_limit.per_distance" if params.speed_limit.per_distance
                         is not None else "env.simulator.mean_motion", "crash_radius": f"env.dones.{params.crash}.buffer",
                         "lost_radius": f"env.dones.{params.lost}.max_distance"}
            weighed = [params_of[f] for _, fields in failed.values() for f in fields]
            first, *others = dict.fromkeys(weighed)  # in order, once each
            raise ParameterError(
                f"with these constants the safe set cannot be held: {text}", first,
                weighs=(*others, f"env.actuators.{source}"),
                allowed="constants under which every condition of the certificate holds (docs/safety.md); the "
                        "simulator's step, mass and mean motion weigh in each, with the thrust limit")
        self._space = spaces.Box(-self.max_thrust, self.max_thrust, (3,), np.float64)
        self._episodes = np.zeros(context.num_envs, dtype=np.int64)  # episodes begun per copy
        self._shadow = np.zeros(context.num_envs, dtype=bool)  # this episode flown in shadow mode (decided at its start)

    @staticmethod
    def speed_per_distance(params: RtaParams, sim: GuardedPlant) -> float:
        """v1, 1/s: the file's `speed_limit.per_distance`, else 2n of the plant."""
        given = params.speed_limit.per_distance
        return float(given) if given is not None else 2.0 * float(sim.mean_motion)

    @staticmethod
    def _done(context: BuildContext, plugin: str, key: str):
        name, params = context.configured("dones", key)
        if name != plugin:
            raise ParameterError(f"dones.{key} is a {name!r} done; the filter needs a {plugin!r} one there", plugin,
                                 given=key, allowed=f"the key of a {plugin!r} done")
        return params

    def filtered_controls(self) -> tuple[str, ...]:
        return (self._field,)

    def output_spaces(self) -> dict[str, spaces.Box]:
        flag = spaces.Box(0, 1, (), np.bool_)
        amount = spaces.Box(0.0, np.inf, (), np.float64)
        return {self._field: self._space, "intervened": flag, "correction": amount, "proposed_correction": amount,
                "outside": flag, self.ALLOWED_PREFIX + self._field: self._space}

    def apply(self, signals: Signals) -> dict[str, np.ndarray]:
        """A desired force whose next state is in the safe set passes unchanged; any other is
        replaced by the nearest force that meets the filter's constraints (`rta_model`)."""
        p, model = self.params, self.model
        x = np.concatenate([read_signal(signals, p.position), read_signal(signals, p.velocity)], axis=1)
        desired = read_signal(signals, p.control)
        # one pass over the state and the state the desired force leads to (a call costs more than a row)
        safe = model.in_safe_set(np.concatenate([x, x @ model.phi.T + desired @ model.gamma.T]))
        box = np.abs(desired) <= self.max_thrust
        within = box[:, 0] & box[:, 1] & box[:, 2]  # the box too: not only the next state
        outside, unsafe = ~safe[:len(x)], (~safe[len(x):] | ~within) & p.enabled
        if p.safe_starts and (outside & (signals["episode"]["step"] == 0)).any():
            first = int(np.flatnonzero(outside & (signals["episode"]["step"] == 0))[0])
            margins = {k: float(v[0]) for k, v in self.model.safe_set_margins(x[first:first + 1]).items()}
            broken = ", ".join(f"{k} (short by {-v:.4g})" for k, v in margins.items() if v < 0)
            raise ParameterError(
                f"copy {first} starts outside the safe set: position {x[first, :3].tolist()} m, velocity "
                f"{x[first, 3:].tolist()} m/s, breaking {broken}", "safe_starts", given=True,
                allowed="starts inside the safe set (docs/safety.md): narrow the simulator's initial conditions, "
                        "or safe_starts: false to brake back into it")
        force = desired.copy()
        if unsafe.any():
            x_u = x[unsafe]
            allowed, status = nearest_allowed(desired[unsafe], *constraint_rows_compiled(model, x_u))
            # no allowed force: outside the safe set brake as hard as the box allows; inside it (a
            # degenerate solve) the backup, which is allowed there
            none = status < 0
            if none.any():
                allowed[none] = np.where(outside[unsafe][none, None], model.brake(x_u[none]), model.backup(x_u[none]))
            force[unsafe] = np.clip(allowed, -self.max_thrust, self.max_thrust)
        proposed = norm_rows(force - desired)
        allowed = force
        shadow = self._in_shadow(signals["episode"]["step"] == 0)
        if shadow.any():  # the policy's force goes to the plant; the filter only says what it would have done
            force = np.where(shadow[:, None], desired, force)
        applied = np.where(shadow, 0.0, proposed)
        return {self._field: force, "intervened": applied > 0, "correction": applied, "proposed_correction": proposed,
                "outside": outside, self.ALLOWED_PREFIX + self._field: allowed}

    def _in_shadow(self, beginning: np.ndarray) -> np.ndarray:
        """(E,) bool: the copies flying this episode in shadow mode. A copy whose episode begins
        draws its point (R2 sequence over copy and episode: deterministic, and evenly spread over
        any window of copies and episodes) and is in shadow for the whole episode where the point
        lies below `shadow_fraction` then (a curriculum's change applies from the next episode).
        `shadow: true` flies every copy alone at once; the draws go on meanwhile, so that switched
        off again, each episode under way is guarded or not as its draw said."""
        if beginning.any():
            copies = np.flatnonzero(beginning)
            k = self._episodes[copies]
            draw = np.mod(0.7548776662466927 * (copies + 1) + 0.5698402909980532 * k, 1.0)
            self._shadow[copies] = draw < self.params.shadow_fraction
            self._episodes[copies] = k + 1
        return np.ones(self.num_envs, dtype=bool) if self.params.shadow else self._shadow
