"""Clohessy-Wiltshire relative motion: the continuous model and its exact zero-order-hold step.

State `[x, y, z, vx, vy, vz]` in Hill's frame (m, m/s); control `[Fx, Fy, Fz]` (N).
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm


def cw_matrices(mean_motion: float, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time `A` (6x6, 1/s) and `B` (6x3, 1/kg) of `xdot = A x + B u`."""
    n = mean_motion
    a = np.zeros((6, 6))
    a[0:3, 3:6] = np.eye(3)
    a[3, 0] = 3.0 * n**2
    a[3, 4] = 2.0 * n
    a[4, 3] = -2.0 * n
    a[5, 2] = -(n**2)
    b = np.zeros((6, 3))
    b[3:6, :] = np.eye(3) / mass
    return a, b


def zero_order_hold(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation with the control held over `dt` seconds: `x' = Ad x + Bd u`.

    `expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]`.
    """
    ns, nu = b.shape
    block = np.zeros((ns + nu, ns + nu))
    block[:ns, :ns] = a
    block[:ns, ns:] = b
    full = expm(block * dt)
    return full[:ns, :ns], full[:ns, ns:]


def cw_step(states: np.ndarray, controls: np.ndarray, ad: np.ndarray, bd: np.ndarray) -> np.ndarray:
    """One exact step for a batch: states (E, 6), controls (E, 3) -> (E, 6)."""
    return states @ ad.T + controls @ bd.T


def cw_free_motion(state0: np.ndarray, mean_motion: float, t: float) -> np.ndarray:
    """Closed-form unforced CW solution (the classical state-transition matrix) at time `t` (s).

    Used by the tests only, as the independent reference the exact step is held to; the
    simulator steps with `cw_step`."""
    n = mean_motion
    s, c = np.sin(n * t), np.cos(n * t)
    phi = np.array(
        [
            [4 - 3 * c, 0, 0, s / n, 2 * (1 - c) / n, 0],
            [6 * (s - n * t), 1, 0, -2 * (1 - c) / n, (4 * s - 3 * n * t) / n, 0],
            [0, 0, c, 0, 0, s / n],
            [3 * n * s, 0, 0, c, 2 * s, 0],
            [-6 * n * (1 - c), 0, 0, -2 * s, 4 * c - 3, 0],
            [0, 0, -n * s, 0, 0, c],
        ]
    )
    return phi @ state0
