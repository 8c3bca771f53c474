"""Lagrangian dynamics of the double pendulum on a cart (BSc thesis section 3, Table 4) and its
one integration formula (RK4 or semi-implicit Euler) for batches and for one cart."""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from hebbrun.envs.double_pendulum.config import DoublePendulumConfig

INTEGRATORS = ("rk4", "semi_implicit_euler")


class DoublePendulumDynamics:
    """Lagrangian dynamics of a cart with two uniform rods in series.

    Generalised coordinates q = (x, theta, phi): cart position, absolute angle of the lower
    rod and absolute angle of the upper rod, both measured from upright and positive when
    the rod leans towards +x. With a_i = l_i / 2 (centre of mass at mid-length) the
    Lagrangian L = T - V is

        T = 1/2 (m_c + m_1 + m_2) x'^2 + 1/2 (m_1 a_1^2 + I_1 + m_2 l_1^2) theta'^2
            + 1/2 (m_2 a_2^2 + I_2) phi'^2 + (m_1 a_1 + m_2 l_1) cos(theta) x' theta'
            + m_2 a_2 cos(phi) x' phi' + m_2 l_1 a_2 cos(theta - phi) theta' phi'
        V = g [(m_1 a_1 + m_2 l_1) cos(theta) + m_2 a_2 cos(phi)]

    and the Euler-Lagrange equations (generalised force F on x) are M(q) q'' = r(q, q'):

        M = [[m_c + m_1 + m_2,   h_1 cos(theta),        h_2 cos(phi)        ],
             [h_1 cos(theta),    J_1,                   k cos(theta - phi)  ],
             [h_2 cos(phi),      k cos(theta - phi),    J_2                 ]]
        r = [F + h_1 sin(theta) theta'^2 + h_2 sin(phi) phi'^2,
             h_1 g sin(theta) - k sin(theta - phi) phi'^2,
             h_2 g sin(phi)   + k sin(theta - phi) theta'^2]

    with h_1 = m_1 a_1 + m_2 l_1, h_2 = m_2 a_2, k = m_2 l_1 a_2, J_1 = m_1 a_1^2 + I_1 + m_2 l_1^2,
    J_2 = m_2 a_2^2 + I_2. Derived by hand and checked symbolically offline (sympy, not a
    dependency); the tests check it numerically through energy conservation and the
    Lagrangian residual. The 3x3 system is solved in closed form (Cramer's rule on the
    symmetric matrix), so one formula serves scalars and batches.

    The linearised model (sin a = a, cos a = 1, squared rates dropped) is
    M(0) q'' = [F, h_1 g theta, h_2 g phi], i.e. s' = A s + B F (see :meth:`linear_model`).

    Integration (:meth:`step` on arrays, :meth:`step_scalar` on Python floats, the one-cart
    fast path) is one formula, :func:`integrate`, applied to the six state components:
    numpy columns in one case, floats with ``math.sin``/``math.cos`` in the other, so both
    paths compute the same operations in the same order.

    Args:
        config: the validated env config (its physical fields: ``cart_mass``, ``rod_mass``
            and ``rod_length`` shared by both rods, ``rod_inertia`` (None: a uniform rod,
            m l^2 / 12), ``gravity``; ``dynamics="linear"`` for the linearised model;
            ``thesis_bug`` evaluates the accelerations at the start angles (theta0, phi0)
            instead of the current ones, as the BSc code does). None: the defaults.
    """

    def __init__(self, config: DoublePendulumConfig | None = None) -> None:
        config = config if config is not None else DoublePendulumConfig()
        m1 = m2 = config.rod_mass
        l1 = l2 = config.rod_length
        inertia = m1 * l1**2 / 12.0 if config.rod_inertia is None else config.rod_inertia
        a1, a2 = l1 / 2.0, l2 / 2.0
        self.config = config
        self.cart_mass = config.cart_mass
        self.rod_mass = m1
        self.rod_length = l1
        self.rod_inertia = inertia
        self.gravity = config.gravity
        self.linear = config.dynamics == "linear"
        self.frozen_angles = ((config.theta0, config.phi0) if config.thesis_bug
                              else None)
        self.total_mass = self.cart_mass + m1 + m2
        self.h1 = m1 * a1 + m2 * l1
        self.h2 = m2 * a2
        self.k = m2 * l1 * a2
        self.j1 = m1 * a1**2 + inertia + m2 * l1**2
        self.j2 = m2 * a2**2 + inertia
        self.A, self.B = self._linearise()
        #: the accelerations' constants, in the order integrate_batch reads them
        self._constants = np.array([self.total_mass, self.h1, self.h2, self.k, self.j1,
                                    self.j2, self.gravity])

    # ------------------------------------------------------------------ models
    def _linearise(self) -> tuple[np.ndarray, np.ndarray]:
        mass0 = np.array([[self.total_mass, self.h1, self.h2],
                          [self.h1, self.j1, self.k],
                          [self.h2, self.k, self.j2]])
        inv = np.linalg.inv(mass0)
        stiffness = np.zeros((3, 6))  # r = stiffness @ s + [F, 0, 0]
        stiffness[1, 2] = self.h1 * self.gravity
        stiffness[2, 4] = self.h2 * self.gravity
        a = np.zeros((6, 6))
        a[0, 1] = a[2, 3] = a[4, 5] = 1.0
        acc = inv @ stiffness
        a[1], a[3], a[5] = acc[0], acc[1], acc[2]
        b = np.zeros(6)
        b[1], b[3], b[5] = inv[0, 0], inv[1, 0], inv[2, 0]
        return a, b

    def linear_model(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of the continuous linearised model s' = A s + B F about upright."""
        return self.A.copy(), self.B.copy()

    def accelerations(self, x_dot, theta, theta_dot, phi, phi_dot, force, sin=np.sin, cos=np.cos):
        """(x'', theta'', phi'') for scalars (pass math.sin/cos) or arrays."""
        if self.frozen_angles is not None:
            theta, phi = self.frozen_angles
        if self.linear:
            a = self.A
            x_acc = a[1, 2] * theta + a[1, 4] * phi + self.B[1] * force
            th_acc = a[3, 2] * theta + a[3, 4] * phi + self.B[3] * force
            ph_acc = a[5, 2] * theta + a[5, 4] * phi + self.B[5] * force
            return x_acc, th_acc, ph_acc
        s1, c1, s2, c2 = sin(theta), cos(theta), sin(phi), cos(phi)
        s12, c12 = sin(theta - phi), cos(theta - phi)
        # symmetric mass matrix [[ma, mb, mc], [mb, md, me], [mc, me, mf]]
        ma, mb, mc = self.total_mass, self.h1 * c1, self.h2 * c2
        md, me, mf = self.j1, self.k * c12, self.j2
        r1 = force + self.h1 * s1 * theta_dot * theta_dot + self.h2 * s2 * phi_dot * phi_dot
        r2 = self.h1 * self.gravity * s1 - self.k * s12 * phi_dot * phi_dot
        r3 = self.h2 * self.gravity * s2 + self.k * s12 * theta_dot * theta_dot
        # adjugate (cofactors) of the symmetric matrix
        c11 = md * mf - me * me
        c12_ = mc * me - mb * mf
        c13 = mb * me - mc * md
        c22 = ma * mf - mc * mc
        c23 = mb * mc - ma * me
        c33 = ma * md - mb * mb
        det = ma * c11 + mb * c12_ + mc * c13
        x_acc = (c11 * r1 + c12_ * r2 + c13 * r3) / det
        th_acc = (c12_ * r1 + c22 * r2 + c23 * r3) / det
        ph_acc = (c13 * r1 + c23 * r2 + c33 * r3) / det
        return x_acc, th_acc, ph_acc

    def derivatives(self, state: np.ndarray, force: np.ndarray | float) -> np.ndarray:
        """State derivative s' of state(s) [x, x', theta, theta', phi, phi'] (shape (..., 6))."""
        state = np.asarray(state, dtype=np.float64)
        force = np.asarray(force, dtype=np.float64)
        x_acc, th_acc, ph_acc = self.accelerations(
            state[..., 1], state[..., 2], state[..., 3], state[..., 4], state[..., 5], force)
        out = np.empty(np.broadcast_shapes(state.shape, force.shape + (6,)))
        out[..., 0] = state[..., 1]
        out[..., 1] = x_acc
        out[..., 2] = state[..., 3]
        out[..., 3] = th_acc
        out[..., 4] = state[..., 5]
        out[..., 5] = ph_acc
        return out

    def energy(self, state: np.ndarray) -> np.ndarray:
        """Mechanical energy T + V (J) with V = 0 at the pivot height of the lower rod."""
        state = np.asarray(state, dtype=np.float64)
        x_dot, theta, theta_dot = state[..., 1], state[..., 2], state[..., 3]
        phi, phi_dot = state[..., 4], state[..., 5]
        kinetic = (0.5 * (self.total_mass * x_dot**2 + self.j1 * theta_dot**2
                          + self.j2 * phi_dot**2)
                   + self.h1 * np.cos(theta) * x_dot * theta_dot
                   + self.h2 * np.cos(phi) * x_dot * phi_dot
                   + self.k * np.cos(theta - phi) * theta_dot * phi_dot)
        potential = self.gravity * (self.h1 * np.cos(theta) + self.h2 * np.cos(phi))
        return kinetic + potential

    # --------------------------------------------------------------- integrate
    def step(self, state: np.ndarray, force, dt: float, substeps: int = 1,
             integrator: str = "rk4") -> np.ndarray:
        """Integrate state(s) (shape (..., 6)) over ``dt`` with the force held constant
        (zero-order hold). A batch (B, 6) of the nonlinear model with one force per cart runs
        in a compiled loop over the carts (:func:`integrate_batch`: the same operations in the
        same order as :func:`integrate` on numpy columns, hence the same numbers, without
        numpy's per-call cost on small batches)."""
        s = np.asarray(state, dtype=np.float64)
        force = np.asarray(force, dtype=np.float64)
        if (not self.linear and s.ndim == 2 and s.shape[1] == 6 and force.shape == s.shape[:1]
                and integrator in INTEGRATORS):
            frozen = self.frozen_angles is not None
            theta0, phi0 = self.frozen_angles if frozen else (0.0, 0.0)
            return integrate_batch(np.ascontiguousarray(s), np.ascontiguousarray(force),
                                   float(dt), int(substeps), integrator == "rk4",
                                   self._constants, frozen, float(theta0), float(phi0))
        out = integrate(self.accelerations, tuple(s[..., i] for i in range(6)), force, dt,
                        substeps, integrator, np.sin, np.cos)
        return np.stack(np.broadcast_arrays(*out), axis=-1)

    def step_scalar(self, state: tuple[float, ...], force: float, dt: float, substeps: int,
                    integrator: str) -> tuple[float, ...]:
        """One cart on Python floats (``math``: several times faster than numpy on one
        state); the same formula as :meth:`step`."""
        return integrate(self.accelerations, tuple(state), force, dt, substeps, integrator,
                         math.sin, math.cos)


def integrate(accelerations, state: tuple[Any, ...], force: Any, dt: float, substeps: int,
              integrator: str, sin=np.sin, cos=np.cos) -> tuple[Any, ...]:
    """``substeps`` steps of RK4 or semi-implicit Euler over ``dt`` of the state components
    (x, x', theta, theta', phi, phi'): floats or arrays of one shape.

    RK4 (classical, force held constant): k_i are the derivatives at the stage states
    s + h/2 k1, s + h/2 k2, s + h k3, and s' = s + h/6 (k1 + 2 k2 + 2 k3 + k4); the position
    rows of k_i are the stage velocities, and x never enters the forces. Semi-implicit
    Euler: velocities first, then positions with the new velocities.

    Args:
        accelerations: ``(x', theta, theta', phi, phi', force, sin, cos) -> (x'', theta'',
            phi'')`` (:meth:`DoublePendulumDynamics.accelerations`).
        sin, cos: ``np.sin``/``np.cos`` for arrays, ``math.sin``/``math.cos`` for floats.
    """
    x, xd, th, thd, ph, phd = state
    h = dt / substeps
    for _ in range(substeps):
        if integrator == "rk4":
            a1 = accelerations(xd, th, thd, ph, phd, force, sin, cos)
            xd2, th2 = xd + 0.5 * h * a1[0], th + 0.5 * h * thd
            thd2, ph2, phd2 = thd + 0.5 * h * a1[1], ph + 0.5 * h * phd, phd + 0.5 * h * a1[2]
            a2 = accelerations(xd2, th2, thd2, ph2, phd2, force, sin, cos)
            xd3, th3 = xd + 0.5 * h * a2[0], th + 0.5 * h * thd2
            thd3, ph3, phd3 = thd + 0.5 * h * a2[1], ph + 0.5 * h * phd2, phd + 0.5 * h * a2[2]
            a3 = accelerations(xd3, th3, thd3, ph3, phd3, force, sin, cos)
            xd4, th4 = xd + h * a3[0], th + h * thd3
            thd4, ph4, phd4 = thd + h * a3[1], ph + h * phd3, phd + h * a3[2]
            a4 = accelerations(xd4, th4, thd4, ph4, phd4, force, sin, cos)
            w = h / 6.0
            x = x + w * (xd + 2.0 * xd2 + 2.0 * xd3 + xd4)
            th = th + w * (thd + 2.0 * thd2 + 2.0 * thd3 + thd4)
            ph = ph + w * (phd + 2.0 * phd2 + 2.0 * phd3 + phd4)
            xd = xd + w * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
            thd = thd + w * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1])
            phd = phd + w * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2])
        elif integrator == "semi_implicit_euler":
            a = accelerations(xd, th, thd, ph, phd, force, sin, cos)
            xd, thd, phd = xd + h * a[0], thd + h * a[1], phd + h * a[2]
            x, th, ph = x + h * xd, th + h * thd, ph + h * phd
        else:
            raise ValueError(f"integrator: unknown '{integrator}' "
                             f"(known: {', '.join(INTEGRATORS)})")
    return (x, xd, th, thd, ph, phd)


@numba.njit(cache=True, inline="always")
def _accelerations(constants, xd, th, thd, ph, phd, force):
    """:meth:`DoublePendulumDynamics.accelerations` (nonlinear) of one cart, operation for
    operation."""
    total_mass, h1, h2, k, j1, j2, gravity = (constants[0], constants[1], constants[2],
                                              constants[3], constants[4], constants[5],
                                              constants[6])
    s1, c1, s2, c2 = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
    s12, c12 = math.sin(th - ph), math.cos(th - ph)
    ma, mb, mc = total_mass, h1 * c1, h2 * c2
    md, me, mf = j1, k * c12, j2
    r1 = force + h1 * s1 * thd * thd + h2 * s2 * phd * phd
    r2 = h1 * gravity * s1 - k * s12 * phd * phd
    r3 = h2 * gravity * s2 + k * s12 * thd * thd
    c11 = md * mf - me * me
    c12_ = mc * me - mb * mf
    c13 = mb * me - mc * md
    c22 = ma * mf - mc * mc
    c23 = mb * mc - ma * me
    c33 = ma * md - mb * mb
    det = ma * c11 + mb * c12_ + mc * c13
    return ((c11 * r1 + c12_ * r2 + c13 * r3) / det, (c12_ * r1 + c22 * r2 + c23 * r3) / det,
            (c13 * r1 + c23 * r2 + c33 * r3) / det)


@numba.njit(cache=True)
def integrate_batch(state, force, dt, substeps, rk4, constants, frozen, theta0, phi0):
    """:func:`integrate` of the nonlinear model for B carts (state (B, 6), force (B,)), one
    cart at a time: the same operations in the same order (so the same float64 numbers; numpy's
    and libm's sin/cos agree), without one numpy call per operation. ``frozen``: the
    accelerations at (theta0, phi0) (``thesis_bug``)."""
    out = np.empty_like(state)
    h = dt / substeps
    w = h / 6.0
    for b in range(state.shape[0]):
        x, xd, th, thd, ph, phd = (state[b, 0], state[b, 1], state[b, 2], state[b, 3],
                                   state[b, 4], state[b, 5])
        f = force[b]
        for _ in range(substeps):
            if rk4:
                a1 = _accelerations(constants, xd, theta0 if frozen else th, thd,
                                    phi0 if frozen else ph, phd, f)
                xd2, th2 = xd + 0.5 * h * a1[0], th + 0.5 * h * thd
                thd2, ph2, phd2 = (thd + 0.5 * h * a1[1], ph + 0.5 * h * phd,
                                   phd + 0.5 * h * a1[2])
                a2 = _accelerations(constants, xd2, theta0 if frozen else th2, thd2,
                                    phi0 if frozen else ph2, phd2, f)
                xd3, th3 = xd + 0.5 * h * a2[0], th + 0.5 * h * thd2
                thd3, ph3, phd3 = (thd + 0.5 * h * a2[1], ph + 0.5 * h * phd2,
                                   phd + 0.5 * h * a2[2])
                a3 = _accelerations(constants, xd3, theta0 if frozen else th3, thd3,
                                    phi0 if frozen else ph3, phd3, f)
                xd4, th4 = xd + h * a3[0], th + h * thd3
                thd4, ph4, phd4 = thd + h * a3[1], ph + h * phd3, phd + h * a3[2]
                a4 = _accelerations(constants, xd4, theta0 if frozen else th4, thd4,
                                    phi0 if frozen else ph4, phd4, f)
                x = x + w * (xd + 2.0 * xd2 + 2.0 * xd3 + xd4)
                th = th + w * (thd + 2.0 * thd2 + 2.0 * thd3 + thd4)
                ph = ph + w * (phd + 2.0 * phd2 + 2.0 * phd3 + phd4)
                xd = xd + w * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
                thd = thd + w * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1])
                phd = phd + w * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2])
            else:
                a = _accelerations(constants, xd, theta0 if frozen else th, thd,
                                   phi0 if frozen else ph, phd, f)
                xd, thd, phd = xd + h * a[0], thd + h * a[1], phd + h * a[2]
                x, th, ph = x + h * xd, th + h * thd, ph + h * phd
        out[b, 0], out[b, 1], out[b, 2] = x, xd, th
        out[b, 3], out[b, 4], out[b, 5] = thd, ph, phd
    return out
