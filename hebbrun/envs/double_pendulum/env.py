"""``hebbrun/DoublePendulumCart-v0``: one cart with two rods (the gymnasium env), after BSc
Table 4; the batched form is :mod:`hebbrun.envs.double_pendulum.vector`."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hebbrun.envs.double_pendulum.config import DoublePendulumConfig, as_pendulum_config
from hebbrun.envs.double_pendulum.dynamics import DoublePendulumDynamics


def observation_space(config: DoublePendulumConfig, dtype: Any = np.float32) -> spaces.Box:
    """The (6,) observation box: twice the termination limits on x, theta, phi."""
    x, angle = config.x_threshold, math.radians(config.angle_threshold_deg)
    high = np.array([2 * x, np.inf, 2 * angle, np.inf, 2 * angle, np.inf], dtype=dtype)
    return spaces.Box(-high, high, dtype=dtype)


def is_terminal(config: DoublePendulumConfig, x, theta, phi):
    """The termination rule: |x| > x_threshold or |theta| or |phi| > angle_threshold
    (floats or arrays)."""
    angle = math.radians(config.angle_threshold_deg)
    return (abs(x) > config.x_threshold) | (abs(theta) > angle) | (abs(phi) > angle)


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

    ``config``: a validated :class:`DoublePendulumConfig` (None: the defaults), or its fields
    as keyword arguments (``gymnasium.make(ENV_ID, theta0=0.1)``), validated by the schema;
    plus ``render_mode="rgb_array"``. The physical defaults live only in the config.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, config: DoublePendulumConfig | None = None,
                 render_mode: str | None = None, **fields: Any) -> None:
        self.config = config = as_pendulum_config(config, **fields)
        self.model = DoublePendulumDynamics(config)
        self.force_mag = config.force
        self.tau = config.tau
        self.integrator = config.integrator
        self.substeps = config.substeps
        self.x_threshold = config.x_threshold
        self.angle_threshold = math.radians(config.angle_threshold_deg)
        self.horizon = config.horizon
        self.start = np.array([0.0, 0.0, config.theta0, 0.0, config.phi0, 0.0])
        self.start_noise = config.start_noise
        self.action_space = spaces.Discrete(2)
        self.observation_space = observation_space(config)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: unsupported '{render_mode}' (supported: rgb_array)")
        self.render_mode = render_mode
        self.state: tuple[float, ...] | None = None
        self.steps = 0

    # the physics on the unwrapped env (what a model-based controller reads)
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
        terminated = bool(is_terminal(self.config, x, theta, phi))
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
