"""The run-time-assurance model of the inspection task: its safe set, its backup command and the
constraints the filter puts on the next command, all in the exact discrete-time CW step.

State x = [p, v] (m, m/s), next state x' = Phi x + Gamma u (the simulator's zero-order-hold
step), u in the thrust box |u_i| <= u_max (N). G, H: the position and velocity rows of Gamma.

- The brake: u_n(x) = N x, N = -H^-1 Phi_v, the command that makes the next velocity exactly 0.
  b(x) = P x, P = (Phi + Gamma N)[:3]: where the deputy comes to rest after braking.
- The safe set S (docs/safety.md): R_c <= |p| <= R_m, |v| <= v0 + v1 |p|, |u_n(x)_i| <= u_max - eps
  (it can always brake in one step, with eps to spare), and R_c + delta <= |b(x)| <= R_m - delta
  (it comes to rest inside the shell, with delta to spare).
- The backup command u_b(x) = u_n(x) + eps s p_b/|p_b|, s = +1 in the inner half of the shell and
  -1 in the outer half: brake, and push a little away from the nearer wall, which beats the CW
  drift of a deputy at rest.
- The filter's constraints on the next command (`constraint_rows`): linear rows A u <= c and one
  ball |u - centre| <= radius, each a sufficient condition for one condition of S at x'; all are
  linearised at the backup's successor, so u_b(x) satisfies them whenever x is in S
  (`RtaModel.certificate` checks the constants for that). Then every state the filter passes on
  is in S again: by induction the constraints hold at every step.
Shapes: E states at once, (E, 6) -> rows (E, 16, 3), (E, 16), centres (E, 3), radii (E,).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plugins.inspection.geometry import norm_rows

MARGIN_M = 1e-6  # m: the position constraints are tightened by this, for rounding in the solve
MARGIN_N = 1e-9  # N: and the brake rows and the speed ball by this
ROWS = ("inner", "outer", *(f"brake_{s}{i}" for s in "+-" for i in "xyz"), "rest_inner", "rest_outer",
        *(f"box_{s}{i}" for s in "+-" for i in "xyz"))  # the 16 linear rows, in order


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norm = np.linalg.norm(v, axis=-1)
    return v / np.maximum(norm, 1e-300)[..., None], norm


def _sym_min(m: np.ndarray) -> float:
    """min over unit vectors d of d . m d."""
    return float(np.linalg.eigvalsh(0.5 * (m + m.T)).min())


@dataclass(frozen=True)
class RtaModel:
    """The plant (exact step), the limits and the two margins, with the matrices derived once."""

    phi: np.ndarray  # (6, 6) state transition over one step
    gamma: np.ndarray  # (6, 3) input matrix over one step, m/N and m/s/N
    max_thrust: float  # N per axis
    crash_radius: float  # R_c, m
    lost_radius: float  # R_m, m
    speed_base: float  # v0, m/s
    speed_per_distance: float  # v1, 1/s
    brake_margin: float  # eps, N
    rest_margin: float  # delta, m

    def __post_init__(self) -> None:
        g, h = self.gamma[:3], self.gamma[3:]
        n = -np.linalg.solve(h, self.phi[3:])  # (3, 6): u_n(x) = n @ x
        b = self.phi + self.gamma @ n  # the brake successor, velocity rows 0
        derived = {
            "g": np.ascontiguousarray(g), "h_inv": np.linalg.inv(h), "n": n, "p": b[:3], "n_gamma": n @ self.gamma, "k": b[:3] @ self.gamma,
            "sigma_g": float(np.linalg.norm(g, 2)), "sigma_h": float(np.linalg.norm(h, 2)),
            "sigma_k": float(np.linalg.norm(b[:3] @ self.gamma, 2)),
            "mid": 0.5 * (self.crash_radius + self.lost_radius),
        }
        for key, value in derived.items():
            object.__setattr__(self, key, value)

    # --- the safe set and the backup ---------------------------------------------------------
    def brake(self, x: np.ndarray) -> np.ndarray:
        """u_n(x) (E, 3): the command that stops the deputy in one step."""
        return x @ self.n.T

    def rest_position(self, x: np.ndarray) -> np.ndarray:
        """b(x) (E, 3): where the deputy is after braking from x."""
        return x @ self.p.T

    def speed_limit(self, distance: np.ndarray) -> np.ndarray:
        return self.speed_base + self.speed_per_distance * distance

    def safe_set_margins(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Each condition of S as a margin (E,), >= 0 where it holds."""
        distance = norm_rows(x[:, :3])  # np.linalg.norm(axis=1) to the bit, without its overhead
        rest = norm_rows(self.rest_position(x))
        brake = np.abs(self.brake(x))
        return {
            "crash": distance - self.crash_radius,
            "lost": self.lost_radius - distance,
            "speed": self.speed_limit(distance) - norm_rows(x[:, 3:]),
            "brake": self.max_thrust - self.brake_margin - np.maximum(np.maximum(brake[:, 0], brake[:, 1]), brake[:, 2]),
            "rest_inner": rest - self.crash_radius - self.rest_margin,
            "rest_outer": self.lost_radius - self.rest_margin - rest,
        }

    def in_safe_set(self, x: np.ndarray) -> np.ndarray:
        margins = iter(self.safe_set_margins(x).values())
        inside = next(margins) >= 0.0
        for margin in margins:
            inside &= margin >= 0.0
        return inside

    def backup(self, x: np.ndarray) -> np.ndarray:
        """u_b(x) (E, 3): brake, plus eps toward the middle of the shell."""
        direction, rest = _unit(self.rest_position(x))
        side = np.where(rest < self.mid, 1.0, -1.0)
        return self.brake(x) + self.brake_margin * side[:, None] * direction

    # --- the filter's constraints ------------------------------------------------------------
    def constraint_rows(self, x: np.ndarray):
        """(A (E, 16, 3), c (E, 16), centre (E, 3), radius (E,)): u is allowed at x when
        A u <= c and |u - centre| <= radius. Rows in the order of `ROWS`."""
        e, u_max, eps = len(x), self.max_thrust, self.brake_margin
        u_b = self.backup(x)
        nxt = x @ self.phi.T + u_b @ self.gamma.T  # x'_b, the backup's successor
        p_b, v_b = nxt[:, :3], nxt[:, 3:]
        n1, dist = _unit(p_b)
        # the most any allowed command can differ from u_b: the box, then the speed ball
        reach_box = np.sqrt(((u_max + np.abs(u_b)) ** 2).sum(axis=1))
        offset = v_b @ self.h_inv.T  # H^-1 v'_b: the ball's centre is u_b - offset
        radius = self.speed_limit(np.maximum(self.crash_radius, dist - self.sigma_g * reach_box)) / self.sigma_h
        reach = np.minimum(reach_box, radius + np.linalg.norm(offset, axis=1))
        a = np.empty((e, len(ROWS), 3))
        c = np.empty((e, len(ROWS)))
        # next position: n1 . p' = dist + g1 . (u - u_b) >= R_c, and |p'| <= R_m (second order)
        g1 = n1 @ self.g
        base = np.einsum("ij,ij->i", g1, u_b)
        a[:, 0], c[:, 0] = -g1, dist - base - self.crash_radius - MARGIN_M
        a[:, 1] = g1
        c[:, 1] = self.lost_radius - MARGIN_M - dist + base - (self.sigma_g * reach) ** 2 / (2 * np.maximum(dist, 1e-300))
        # next brake within the box less eps: N x' = N x'_b + N Gamma (u - u_b)
        brake_b = nxt @ self.n.T - u_b @ self.n_gamma.T
        a[:, 2:5], c[:, 2:5] = self.n_gamma, u_max - eps - MARGIN_N - brake_b
        a[:, 5:8], c[:, 5:8] = -self.n_gamma, u_max - eps - MARGIN_N + brake_b
        # the rest point after the next brake: b(x') = b_b + K (u - u_b), inside the shell less delta
        rest_b = nxt @ self.p.T
        n2, rest = _unit(rest_b)
        k2 = n2 @ self.k
        base2 = np.einsum("ij,ij->i", k2, u_b)
        sigma_k = self.sigma_k
        a[:, 8], c[:, 8] = -k2, rest - base2 - self.crash_radius - self.rest_margin - MARGIN_M
        a[:, 9] = k2
        c[:, 9] = (self.lost_radius - self.rest_margin - MARGIN_M - rest + base2
                   - (sigma_k * reach) ** 2 / (2 * np.maximum(rest, 1e-300)))
        # the thrust box
        a[:, 10:13], c[:, 10:13] = np.eye(3), u_max
        a[:, 13:16], c[:, 13:16] = -np.eye(3), u_max
        return a, c, u_b - offset, radius - MARGIN_N

    # --- why the constants work --------------------------------------------------------------
    def certificate(self) -> dict[str, float]:
        """Sufficient conditions, each a margin >= 0, under which u_b(x) meets every constraint
        for every x in S (docs/safety.md derives each). A negative margin names the constant to
        change."""
        return {label: margin for label, (margin, _) in self.certificate_conditions().items()}

    def certificate_conditions(self) -> dict[str, tuple[float, tuple[str, ...]]]:
        """Each condition of `certificate` -> (its margin, the fields of this model it weighs,
        the one its label names first; the plant's matrices and the thrust limit weigh in all)."""
        eps, delta, u_max = self.brake_margin, self.rest_margin, self.max_thrust
        r_c, r_m, mid = self.crash_radius, self.lost_radius, self.mid
        m = self.p[:, :3]  # rest drift: b of a deputy at rest at p is m p
        mu = float(np.linalg.norm(m - np.eye(3), 2))
        kappa, kappa_min = float(np.linalg.norm(self.k, 2)), _sym_min(self.k)
        mk_min = _sym_min(m.T @ self.k)
        g_min, sigma_g, sigma_h = _sym_min(self.g), self.sigma_g, self.sigma_h
        hold = float(np.linalg.norm(self.n[:, :3], axis=1).max())  # N per m: holding at rest
        push = float(np.linalg.norm(self.n_gamma, axis=1).max())
        reach = min(2 * np.sqrt(3) * u_max, self.speed_limit(r_m) / sigma_h + eps)
        q_g, q_k = (sigma_g * reach) ** 2, (kappa * reach) ** 2
        r_out = r_m - delta  # the largest rest distance in S

        def outer_next(r: float) -> float:  # |p'_b| + q/(2|p'_b|) in the outer half, an upper bound
            high = np.sqrt(max(r * r - 2 * eps * r * g_min + (eps * sigma_g) ** 2, 0.0))
            return high + q_g / (2 * (r - eps * sigma_g))

        def inner_next(d: float) -> float:  # the same in the inner half, for |p'_b| = d (convex: ends)
            return d + q_g / (2 * d)

        def outer_rest(r: float) -> float:  # |b_b| + q/(2|b_b|) in the outer half, an upper bound
            high = np.sqrt(max(r * r * (1 + mu) ** 2 - 2 * eps * r * mk_min + (eps * kappa) ** 2, 0.0))
            return high + q_k / (2 * (r * (1 - mu) - eps * kappa))

        def inner_outer_rest(r: float) -> float:  # the same bound in the inner half (convex: ends)
            return r * (1 + mu) + eps * kappa + q_k / (2 * (r * (1 - mu) + eps * kappa_min))

        eps_r, radii, speeds = ("brake_margin",), ("crash_radius", "lost_radius"), ("speed_base", "speed_per_distance")
        return {
            "brake_margin: the next brake fits the box":
                (u_max - eps - MARGIN_N - hold * r_m - eps * push, (*eps_r, "lost_radius")),
            "brake_margin: the backup keeps the speed limit":
                (self.speed_base - (eps + MARGIN_N) * sigma_h, (*eps_r, "speed_base")),
            "brake_margin: the push beats the drift at rest (inner half)":
                (eps * kappa_min - mu * mid - MARGIN_M, (*eps_r, *radii)),
            "rest_margin: the backup stays out of the crash radius":
                (delta + eps * g_min - MARGIN_M, ("rest_margin", *eps_r)),
            "lost_radius: the outer half clears the crash radius":
                (mid - eps * sigma_g - r_c - MARGIN_M, ("lost_radius", "crash_radius", *eps_r)),
            "rest_margin: the backup rests outside the crash radius (outer half)":
                (mid * (1 - mu) - eps * kappa - r_c - delta - MARGIN_M, ("rest_margin", *radii, *eps_r)),
            "rest_margin: the backup stays inside the lost radius": (r_m - MARGIN_M - max(
                outer_next(mid), outer_next(r_out), inner_next(r_c + delta), inner_next(mid + eps * sigma_g)),
                ("rest_margin", *radii, *eps_r, *speeds)),
            "rest_margin: the backup rests inside the lost radius": (r_out - MARGIN_M - max(
                outer_rest(mid), outer_rest(r_out), inner_outer_rest(r_c + delta), inner_outer_rest(mid)),
                ("rest_margin", *radii, *eps_r, *speeds)),
        }
