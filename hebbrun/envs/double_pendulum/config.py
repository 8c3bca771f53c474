"""The double pendulum's config schema (``conf/env/double_pendulum.yaml``) and the
eq. 5-3-style preprocessing of its state.

The physical parameters and their defaults (BSc thesis Table 4) live only in
:class:`DoublePendulumConfig`: the dynamics, the env and the vector env are built from the
validated dataclass (:func:`pendulum_config` validates keyword fields given in Python).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from hebbrun.core.config import bounded, merge_into_schema, register_schema, schema_instance

ENV_ID = "hebbrun/DoublePendulumCart-v0"


@register_schema("env", "double_pendulum")
@dataclass
class DoublePendulumConfig:
    """Schema of ``conf/env/double_pendulum.yaml`` (BSc Table 4 with uniform rods).

    ``rod_inertia`` null means a uniform rod, ``m * l**2 / 12`` about its centre of mass.
    """

    name: str = "double_pendulum"
    id: str = ENV_ID
    cart_mass: float = bounded(1.0, above=0.0)
    #: each rod
    rod_mass: float = bounded(0.2, above=0.0)
    #: each rod
    rod_length: float = bounded(0.5, above=0.0)
    #: about the rod's centre of mass; null = m * l^2 / 12
    rod_inertia: float | None = bounded(None, min=0.0)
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
    x_threshold: float = bounded(2.4, above=0.0)
    #: terminate when |theta| or |phi| > 12 degrees
    angle_threshold_deg: float = bounded(12.0, above=0.0)
    #: truncate after 500 steps
    horizon: int = bounded(500, min=1)
    #: start angle of the lower rod (rad, from upright, + towards +x)
    theta0: float = 0.0
    #: start angle of the upper rod (absolute)
    phi0: float = 0.0
    #: U(-noise, noise) added to every state component at reset
    start_noise: float = bounded(0.01, min=0.0)
    #: true: accelerations at the constant start angles, as the BSc code does
    thesis_bug: bool = False


def pendulum_config(where: str = "env", **fields: Any) -> DoublePendulumConfig:
    """A validated :class:`DoublePendulumConfig` from keyword fields (``name``/``id``
    optional): the schema's one-line ConfigErrors for envs built in Python."""
    fields = {"name": "double_pendulum", **fields}
    node = merge_into_schema(DoublePendulumConfig, fields, where, what="env 'double_pendulum'")
    return schema_instance(DoublePendulumConfig, node)


def as_pendulum_config(cfg: Any = None, **overrides: Any) -> DoublePendulumConfig:
    """The :class:`DoublePendulumConfig` of a validated node, a mapping or the dataclass
    (None: the defaults), with ``overrides`` validated on top."""
    if cfg is None:
        base: dict[str, Any] = {}
    elif isinstance(cfg, DoublePendulumConfig):
        if not overrides:
            return cfg
        base = asdict(cfg)
    else:
        base = asdict(schema_instance(DoublePendulumConfig, cfg))
    return pendulum_config(**{**base, **overrides})


#: half-ranges of the velocities (x', theta', phi') in the pendulum's preprocessing: the 99th
#: percentile of |v| over the states visited before termination, random actions, 2,000
#: episodes from each of the start pairs (0, 0), (0.05, 0.05), (0.15, 0.15), (0.15, 0)
#: (1.04-1.27 m/s, 2.42-3.23 rad/s, 1.28-2.70 rad/s; docs/versus.md)
PENDULUM_VELOCITY_RANGES = (1.25, 3.2, 2.5)


def pendulum_preprocessing(x_threshold: float = DoublePendulumConfig.x_threshold,
                           angle_threshold_deg: float = DoublePendulumConfig.angle_threshold_deg
                           ) -> tuple[np.ndarray, np.ndarray]:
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
