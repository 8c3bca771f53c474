"""Inverted double pendulum on a cart (``hebbrun/DoublePendulumCart-v0``), after BSc Table 4.

The physics lives in :class:`DoublePendulumDynamics` (batch-capable: every method takes
arrays with a leading batch axis or a single state), the gymnasium env
:class:`DoublePendulumCartEnv` is the one-cart view and :class:`DoublePendulumBatch` steps B
independent carts at once in numpy (used for PPO training and batched evaluation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hebbrun.core.config import bounded, register_schema
from hebbrun.core.declarations import EnvDeclaration, config_value, register_env_declaration

ENV_ID = "hebbrun/DoublePendulumCart-v0"


@register_schema("env", "double_pendulum")
@dataclass
class DoublePendulumConfig:
    """Schema of ``conf/env/double_pendulum.yaml`` (keyword arguments of the env).

    ``rod_inertia`` null means a uniform rod, ``m * l**2 / 12`` about its centre of mass.
    """

    name: str = "double_pendulum"
    id: str = ENV_ID
    cart_mass: float = 1.0
    #: each rod
    rod_mass: float = 0.2
    #: each rod
    rod_length: float = 0.5
    #: about the rod's centre of mass; null = m * l^2 / 12
    rod_inertia: float | None = None
    gravity: float = 9.81
    #: actions {0: -force, 1: +force}
    force: float = 10.0
    #: control interval (s)
    tau: float = bounded(0.02, above=0.0)
    #: rk4 | semi_implicit_euler
    integrator: Literal["rk4", "semi_implicit_euler"] = "rk4"
    #: integration steps per control interval (4 x RK4: energy error 2.5e-5 over 1 s)
    substeps: int = bounded(4, min=1)
    #: nonlinear | linear (small-angle model)
    dynamics: Literal["nonlinear", "linear"] = "nonlinear"
    #: terminate when |x| > 2.4 m
    x_threshold: float = 2.4
    #: terminate when |theta| or |phi| > 12 degrees
    angle_threshold_deg: float = 12.0
    #: truncate after 500 steps
    horizon: int = bounded(500, min=1)
    #: start angle of the lower rod (rad, from upright, + towards +x)
    theta0: float = 0.0
    #: start angle of the upper rod (absolute)
    phi0: float = 0.0
    #: U(-noise, noise) added to every state component at reset
    start_noise: float = 0.01
    #: true: accelerations at the constant start angles, as the BSc code does
    thesis_bug: bool = False


INTEGRATORS = ("rk4", "semi_implicit_euler")
DYNAMICS = ("nonlinear", "linear")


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

    Args:
        cart_mass, rod_mass, rod_length: both rods share mass and length (BSc Table 4).
        rod_inertia: moment of inertia of each rod about its centre of mass; None gives a
            uniform rod, m l^2 / 12.
        gravity: g in m/s^2.
        linear: use the linearised model instead of the nonlinear one.
        frozen_angles: (theta, phi) to evaluate the accelerations at instead of the current
            angles (the BSc thesis's bug; None for correct physics).
    """

    def __init__(
        self,
        cart_mass: float = 1.0,
        rod_mass: float = 0.2,
        rod_length: float = 0.5,
        rod_inertia: float | None = None,
        gravity: float = 9.81,
        linear: bool = False,
        frozen_angles: tuple[float, float] | None = None,
    ) -> None:
        m1 = m2 = float(rod_mass)
        l1 = l2 = float(rod_length)
        inertia = m1 * l1**2 / 12.0 if rod_inertia is None else float(rod_inertia)
        a1, a2 = l1 / 2.0, l2 / 2.0
        self.cart_mass = float(cart_mass)
        self.rod_mass = m1
        self.rod_length = l1
        self.rod_inertia = inertia
        self.gravity = float(gravity)
        self.linear = bool(linear)
        self.frozen_angles = frozen_angles
        self.total_mass = self.cart_mass + m1 + m2
        self.h1 = m1 * a1 + m2 * l1
        self.h2 = m2 * a2
        self.k = m2 * l1 * a2
        self.j1 = m1 * a1**2 + inertia + m2 * l1**2
        self.j2 = m2 * a2**2 + inertia
        self.A, self.B = self._linearise()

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

    def mass_matrix(self, state: np.ndarray) -> np.ndarray:
        """M(q) of shape (..., 3, 3)."""
        state = np.asarray(state, dtype=np.float64)
        theta, phi = state[..., 2], state[..., 4]
        one = np.ones_like(theta)
        b, c, e = self.h1 * np.cos(theta), self.h2 * np.cos(phi), self.k * np.cos(theta - phi)
        rows = [[self.total_mass * one, b, c], [b, self.j1 * one, e], [c, e, self.j2 * one]]
        return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)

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
        """Integrate state(s) over ``dt`` with the force held constant (zero-order hold)."""
        h = dt / substeps
        s = np.asarray(state, dtype=np.float64)
        force = np.asarray(force, dtype=np.float64)
        for _ in range(substeps):
            if integrator == "rk4":
                k1 = self.derivatives(s, force)
                k2 = self.derivatives(s + 0.5 * h * k1, force)
                k3 = self.derivatives(s + 0.5 * h * k2, force)
                k4 = self.derivatives(s + h * k3, force)
                s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            elif integrator == "semi_implicit_euler":
                d = self.derivatives(s, force)
                s = s.copy()
                s[..., 1::2] += h * d[..., 1::2]
                s[..., 0::2] += h * s[..., 1::2]
            else:
                raise ValueError(f"integrator: unknown '{integrator}' "
                                 f"(known: {', '.join(INTEGRATORS)})")
        return s

    def step_scalar(self, state: tuple[float, ...], force: float, dt: float, substeps: int,
                    integrator: str) -> tuple[float, ...]:
        """Fast one-cart version of :meth:`step` on Python floats (math, no numpy)."""
        acc = self.accelerations
        x, xd, th, thd, ph, phd = state
        h = dt / substeps
        for _ in range(substeps):
            if integrator == "rk4":
                a1 = acc(xd, th, thd, ph, phd, force, math.sin, math.cos)
                xd2, th2 = xd + 0.5 * h * a1[0], th + 0.5 * h * thd  # x never enters the forces
                thd2, ph2, phd2 = thd + 0.5 * h * a1[1], ph + 0.5 * h * phd, phd + 0.5 * h * a1[2]
                a2 = acc(xd2, th2, thd2, ph2, phd2, force, math.sin, math.cos)
                xd3, th3 = xd + 0.5 * h * a2[0], th + 0.5 * h * thd2
                thd3, ph3, phd3 = thd + 0.5 * h * a2[1], ph + 0.5 * h * phd2, phd + 0.5 * h * a2[2]
                a3 = acc(xd3, th3, thd3, ph3, phd3, force, math.sin, math.cos)
                xd4, th4 = xd + h * a3[0], th + h * thd3
                thd4, ph4, phd4 = thd + h * a3[1], ph + h * phd3, phd + h * a3[2]
                a4 = acc(xd4, th4, thd4, ph4, phd4, force, math.sin, math.cos)
                w = h / 6.0
                x += w * (xd + 2 * xd2 + 2 * xd3 + xd4)
                th += w * (thd + 2 * thd2 + 2 * thd3 + thd4)
                ph += w * (phd + 2 * phd2 + 2 * phd3 + phd4)
                xd += w * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
                thd += w * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
                phd += w * (a1[2] + 2 * a2[2] + 2 * a3[2] + a4[2])
            elif integrator == "semi_implicit_euler":
                a = acc(xd, th, thd, ph, phd, force, math.sin, math.cos)
                xd, thd, phd = xd + h * a[0], thd + h * a[1], phd + h * a[2]
                x, th, ph = x + h * xd, th + h * thd, ph + h * phd
            else:
                raise ValueError(f"integrator: unknown '{integrator}' "
                                 f"(known: {', '.join(INTEGRATORS)})")
        return (x, xd, th, thd, ph, phd)


def _check_options(integrator: str, dynamics: str, substeps: int, horizon: int) -> None:
    if integrator not in INTEGRATORS:
        raise ValueError(f"env.integrator: unknown '{integrator}' "
                         f"(known: {', '.join(INTEGRATORS)})")
    if dynamics not in DYNAMICS:
        raise ValueError(f"env.dynamics: unknown '{dynamics}' (known: {', '.join(DYNAMICS)})")
    if substeps < 1:
        raise ValueError(f"env.substeps: must be >= 1, got {substeps}")
    if horizon < 1:
        raise ValueError(f"env.horizon: must be >= 1, got {horizon}")


class DoublePendulumCartEnv(gym.Env[np.ndarray, int]):
    """
    ## Description

    A cart on a frictionless track carries two uniform rods in series (the lower rod hinged
    on the cart, the upper rod hinged on the tip of the lower one). Pushing the cart left or
    right with a fixed force must keep both rods upright. The physical parameters are the
    BSc thesis's (Table 4): cart 1.0 kg, each rod 0.2 kg and 0.5 m, g = 9.81, force 10 N.
    The dynamics are the full nonlinear Euler-Lagrange equations of
    :class:`DoublePendulumDynamics` (``dynamics="linear"`` for the small-angle model).

    **Moment of inertia.** Each rod is uniform: I = m l^2 / 12 = 4.17e-3 kg m^2 about its
    centre of mass. Table 4 prints 3.33e-3 kg m^2, which is inconsistent with its own 0.2 kg
    and 0.5 m (and with the thesis code, which computes m l^2 / 12); set ``rod_inertia`` to
    use another value.

    **The thesis's environment bug.** The BSc code (Appendix A.5) evaluates its
    (linearised) accelerations at the constant start angles ``self.theta, self.phi`` instead
    of the current state, so the accelerations never change during an episode and every
    episode ends after a few steps whatever the agent does. ``thesis_bug=True`` reproduces
    this (accelerations at (theta0, phi0)) so the effect can be shown; it is off by default.

    ## Action Space

    `Discrete(2)`: 0 pushes the cart with -F (towards -x), 1 with +F (towards +x).

    ## Observation Space

    `ndarray` of shape `(6,)`, float32; absolute angles from upright, positive leaning to +x:

    | Num | Observation                          | Min          | Max         |
    |-----|--------------------------------------|--------------|-------------|
    | 0   | cart position x (m)                  | -4.8         | 4.8         |
    | 1   | cart velocity x' (m/s)               | -Inf         | Inf         |
    | 2   | lower rod angle theta (rad)          | ~ -0.419     | ~ 0.419     |
    | 3   | lower rod angular velocity (rad/s)   | -Inf         | Inf         |
    | 4   | upper rod angle phi (rad, absolute)  | ~ -0.419     | ~ 0.419     |
    | 5   | upper rod angular velocity (rad/s)   | -Inf         | Inf         |

    ## Rewards

    +1 for every step, including the terminating step.

    ## Starting State

    (0, 0, theta0, 0, phi0, 0) + U(-start_noise, start_noise) per component (0.01 default).

    ## Episode End

    Termination when |x| > 2.4 m or |theta| > 12 deg or |phi| > 12 deg; truncation after
    ``horizon`` = 500 steps (the env truncates itself: no TimeLimit wrapper is needed).

    ## Integration

    Control interval tau = 0.02 s, split into ``substeps`` (default 4) RK4 steps or
    semi-implicit Euler steps (``integrator="semi_implicit_euler"``). Measured on a free
    swing from (0, 0, 0.1, 0, -0.1, 0) over 1 s against a 0.2 ms RK4 reference (relative
    energy error / largest state error): 1 substep 1.7e-2 / 4e-2, 2 substeps 6.9e-4 / 3e-3,
    4 substeps 2.5e-5 / 1.3e-4; semi-implicit Euler with 1 step is unusable (0.5 / 3.8).
    The fast antisymmetric mode needs the sub-steps; 4 costs little next to a PPO update
    (see ``benchmarks/bench_pendulum.py``).

    ## Arguments

    The fields of :class:`DoublePendulumConfig` (``gymnasium.make(ENV_ID, theta0=0.1)``)
    plus ``render_mode="rgb_array"``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        cart_mass: float = 1.0,
        rod_mass: float = 0.2,
        rod_length: float = 0.5,
        rod_inertia: float | None = None,
        gravity: float = 9.81,
        force: float = 10.0,
        tau: float = 0.02,
        integrator: str = "rk4",
        substeps: int = 4,
        dynamics: str = "nonlinear",
        x_threshold: float = 2.4,
        angle_threshold_deg: float = 12.0,
        horizon: int = 500,
        theta0: float = 0.0,
        phi0: float = 0.0,
        start_noise: float = 0.01,
        thesis_bug: bool = False,
        render_mode: str | None = None,
    ) -> None:
        _check_options(integrator, dynamics, substeps, horizon)
        #: the physics/episode arguments (what a DoublePendulumBatch needs to mirror this env)
        self.kwargs = dict(
            cart_mass=cart_mass, rod_mass=rod_mass, rod_length=rod_length, rod_inertia=rod_inertia,
            gravity=gravity, force=force, tau=tau, integrator=integrator, substeps=substeps,
            dynamics=dynamics, x_threshold=x_threshold, angle_threshold_deg=angle_threshold_deg,
            horizon=horizon, theta0=theta0, phi0=phi0, start_noise=start_noise,
            thesis_bug=thesis_bug)
        self.model = DoublePendulumDynamics(
            cart_mass, rod_mass, rod_length, rod_inertia, gravity, linear=dynamics == "linear",
            frozen_angles=(theta0, phi0) if thesis_bug else None)
        self.force_mag = float(force)
        self.tau = float(tau)
        self.integrator = integrator
        self.substeps = int(substeps)
        self.x_threshold = float(x_threshold)
        self.angle_threshold = math.radians(angle_threshold_deg)
        self.horizon = int(horizon)
        self.start = np.array([0.0, 0.0, theta0, 0.0, phi0, 0.0])
        self.start_noise = float(start_noise)
        high = np.array([2 * self.x_threshold, np.inf, 2 * self.angle_threshold, np.inf,
                         2 * self.angle_threshold, np.inf], dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: unsupported '{render_mode}' (supported: rgb_array)")
        self.render_mode = render_mode
        self.state: tuple[float, ...] | None = None
        self.steps = 0

    # the physics, as the issue asks, on the unwrapped env
    def derivatives(self, state: np.ndarray, force: float | np.ndarray) -> np.ndarray:
        """State derivative of ``state`` under cart force ``force`` (N)."""
        return self.model.derivatives(state, force)

    def energy(self, state: np.ndarray) -> np.ndarray:
        """Mechanical energy (J) of ``state``."""
        return self.model.energy(state)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        noise = self.np_random.uniform(-self.start_noise, self.start_noise, size=6)
        self.state = tuple(float(v) for v in self.start + noise)
        self.steps = 0
        return np.array(self.state, dtype=np.float32), {}

    def step(self, action: int):
        assert self.action_space.contains(action), f"{action!r} ({type(action)}) invalid"
        assert self.state is not None, "call reset before step"
        force = self.force_mag if int(action) == 1 else -self.force_mag
        self.state = self.model.step_scalar(self.state, force, self.tau, self.substeps,
                                            self.integrator)
        self.steps += 1
        x, _, theta, _, phi, _ = self.state
        terminated = bool(abs(x) > self.x_threshold or abs(theta) > self.angle_threshold
                          or abs(phi) > self.angle_threshold)
        truncated = bool(self.steps >= self.horizon and not terminated)
        return np.array(self.state, dtype=np.float32), 1.0, terminated, truncated, {}

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return render_frame(self.state if self.state is not None else tuple(self.start),
                            self.model.rod_length, self.x_threshold)


def render_frame(state, rod_length: float, x_threshold: float, width: int = 600,
                 height: int = 400) -> np.ndarray:
    """RGB frame (height, width, 3) of the cart and both rods."""
    from PIL import Image, ImageDraw

    x, _, theta, _, phi, _ = (float(v) for v in state)
    scale = width / (2 * x_threshold * 1.2)
    ground = height * 0.75
    image = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    draw.line([(0, ground), (width, ground)], fill=(0, 0, 0), width=1)
    for bound in (-x_threshold, x_threshold):
        bx = width / 2 + bound * scale
        draw.line([(bx, ground - 10), (bx, ground + 10)], fill=(200, 0, 0), width=2)
    cx = width / 2 + x * scale
    cart_w, cart_h = 50, 30
    draw.rectangle([cx - cart_w / 2, ground - cart_h / 2, cx + cart_w / 2, ground + cart_h / 2],
                   fill=(60, 60, 60))
    pivot = (cx, ground - cart_h / 2)
    length = rod_length * scale
    joint = (pivot[0] + length * math.sin(theta), pivot[1] - length * math.cos(theta))
    tip = (joint[0] + length * math.sin(phi), joint[1] - length * math.cos(phi))
    draw.line([pivot, joint], fill=(202, 152, 101), width=8)
    draw.line([joint, tip], fill=(101, 152, 202), width=8)
    for px, py in (pivot, joint):
        draw.ellipse([px - 4, py - 4, px + 4, py + 4], fill=(129, 132, 203))
    return np.asarray(image, dtype=np.uint8)


class DoublePendulumBatch:
    """B independent carts stepped together in numpy (same semantics as the gymnasium env).

    ``step`` does not reset finished carts; call :meth:`reset_where` (the SB3 vector env of
    ``hebbrun.agents.ppo`` auto-resets, the evaluation loop masks finished carts).

    Args:
        batch_size: number of carts B.
        seed: seed of the start-noise generator (numpy PCG64).
        **env_kwargs: the fields of :class:`DoublePendulumConfig` (``name``/``id`` ignored).
    """

    def __init__(self, batch_size: int, seed: int | np.random.SeedSequence | None = None,
                 **env_kwargs: Any) -> None:
        env_kwargs = {k: v for k, v in env_kwargs.items() if k not in ("name", "id")}
        single = DoublePendulumCartEnv(**env_kwargs)
        self.single = single
        self.model = single.model
        self.batch_size = int(batch_size)
        self.rng = np.random.default_rng(seed)
        self.state = np.zeros((self.batch_size, 6))
        self.steps = np.zeros(self.batch_size, dtype=np.int64)
        self.observation_space = single.observation_space
        self.action_space = single.action_space
        self.render_mode = None

    @classmethod
    def from_env(cls, env: DoublePendulumCartEnv, batch_size: int,
                 seed: int | np.random.SeedSequence | None = None) -> "DoublePendulumBatch":
        """A batch with the parameters of ``env`` (its unwrapped DoublePendulumCartEnv)."""
        return cls(batch_size, seed, **env.unwrapped.kwargs)

    def seed(self, seed: int | np.random.SeedSequence | None) -> None:
        self.rng = np.random.default_rng(seed)

    def reset(self) -> np.ndarray:
        self.reset_where(np.ones(self.batch_size, dtype=bool))
        return self.observations()

    def reset_where(self, mask: np.ndarray, noise: np.ndarray | None = None) -> None:
        """Reset the masked carts to the start state plus U(-start_noise, start_noise) per
        component, drawn from the batch's generator, or ``noise`` ((n, 6) values in
        [-1, 1), scaled by start_noise) for callers that keep one stream per cart."""
        n = int(mask.sum())
        if n:
            a = self.single.start_noise
            noise = (self.rng.uniform(-a, a, size=(n, 6)) if noise is None
                     else a * np.asarray(noise, dtype=np.float64).reshape(n, 6))
            self.state[mask] = self.single.start + noise
            self.steps[mask] = 0

    def observations(self) -> np.ndarray:
        return self.state.astype(np.float32)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance every cart; returns (observations, rewards, terminated, truncated)."""
        env = self.single
        force = np.where(np.asarray(actions).reshape(-1) == 1, env.force_mag, -env.force_mag)
        self.state = self.model.step(self.state, force, env.tau, env.substeps, env.integrator)
        self.steps += 1
        s = self.state
        terminated = (np.abs(s[:, 0]) > env.x_threshold) | (np.abs(s[:, 2]) > env.angle_threshold) \
            | (np.abs(s[:, 4]) > env.angle_threshold)
        truncated = (self.steps >= env.horizon) & ~terminated
        return self.observations(), np.ones(self.batch_size), terminated, truncated


def double_pendulum_kwargs(cfg: Any) -> dict[str, Any]:
    """The DoublePendulumCartEnv / DoublePendulumBatch keyword arguments of an env config."""
    from omegaconf import OmegaConf

    kwargs = (OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg)
              else dict(cfg))
    kwargs.pop("name", None)
    kwargs.pop("id", None)
    return kwargs


def _pendulum_env(kwargs: dict[str, Any]) -> DoublePendulumCartEnv:
    return DoublePendulumCartEnv(**kwargs)


def _pendulum_linear_model(kwargs: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, float]:
    env = _pendulum_env(kwargs)
    a, b = env.model.linear_model()
    return a, b, float(env.tau)


#: half-ranges of the velocities (x', theta', phi') in the pendulum's preprocessing: the 99th
#: percentile of |v| over the states visited before termination, random actions, 2,000
#: episodes from each of the start pairs (0, 0), (0.05, 0.05), (0.15, 0.15), (0.15, 0)
#: (1.04-1.27 m/s, 2.42-3.23 rad/s, 1.28-2.70 rad/s; docs/versus.md)
PENDULUM_VELOCITY_RANGES = (1.25, 3.2, 2.5)


def pendulum_preprocessing(x_threshold: float = 2.4,
                           angle_threshold_deg: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    """(scale, offset) of the eq. 5-3-style map x_p = scale (.) x + offset of the pendulum
    state (x, x', theta, theta', phi, phi') into about [0, 1]: each variable v with half-range
    h maps to v / (2h) + 1/2, so -h -> 0 and +h -> 1. The positions' half-ranges are the
    termination limits (|x| <= x_threshold, |theta|, |phi| <= angle_threshold): inside an
    episode they stay in [0, 1] exactly; the velocities, which no limit bounds, use
    :data:`PENDULUM_VELOCITY_RANGES` (about 99 % of the visited states inside [0, 1]).
    """
    angle = np.radians(float(angle_threshold_deg))
    v_x, v_theta, v_phi = PENDULUM_VELOCITY_RANGES
    half = np.array([float(x_threshold), v_x, angle, v_theta, angle, v_phi])
    return 1.0 / (2.0 * half), np.full(6, 0.5)


@register_env_declaration("double_pendulum")
def double_pendulum_declaration(cfg: Any) -> EnvDeclaration:
    """What the double pendulum offers a learner: 6 state variables, 2 discrete actions,
    reward 1 per balanced step, its linearised model (LQR), a gymnasium factory, the
    particular reward eqs. 5-5/5-6 (6 weights) and an eq. 5-3-style preprocessing."""
    kwargs = double_pendulum_kwargs(cfg)
    preprocessing = pendulum_preprocessing(float(kwargs.get("x_threshold", 2.4)),
                                           float(kwargs.get("angle_threshold_deg", 12.0)))
    return EnvDeclaration(name=str(config_value(cfg, "name", "double_pendulum")), observation_dim=6,
                   action="discrete", action_dim=2, rewards=("state_norm",),
                   episode_reward=True, preprocessing=preprocessing,
                   linear_model=partial(_pendulum_linear_model, kwargs),
                   make_env=partial(_pendulum_env, kwargs))
