"""The deep-RL agents' optional dependencies: torch and stable-baselines3, the ``[rl]`` extra.

The Hebbian core installs and runs without them; every RL learner calls
:func:`require_rl_extra` in its pre-run check, so a missing extra is one line before any run
folder exists, never an ImportError inside the run.
"""

from __future__ import annotations

from hebbrun.core.config import ConfigError

#: how to get the extra (and PyTorch's CPU build), for the one-line refusal
RL_EXTRA = ("needs PyTorch and stable-baselines3, the optional extra: pip install "
            "'hebbrun[rl]' (for PyTorch's CPU build, first: pip install torch --index-url "
            "https://download.pytorch.org/whl/cpu)")


def require_rl_extra(where: str, agent: str) -> None:
    """Raise ConfigError (``<where>.name: agent '<agent>' needs ...``, one line) unless torch
    and stable-baselines3 import."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as err:
        raise ConfigError(f"{where}.name: agent '{agent}' {RL_EXTRA} ({err})") from None
