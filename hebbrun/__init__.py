"""hebbrun: experiment runner for reward-modulated Hebbian learning and its deep-RL baselines.

Public entry points: :func:`run` (an experiment, as the ``hebbrun`` command runs it),
:func:`load` (every run of a results folder as one DataFrame), :func:`load_agent` (a saved
agent as a policy with stable-baselines3's ``predict``) and :class:`ConfigError` (bad input,
with the command's one-line message).
"""

from hebbrun import envs as _envs  # noqa: F401  (registers the gymnasium environments)
from hebbrun.core.config import ConfigError
from hebbrun.engine.api import load_agent, run
from hebbrun.report.frames import load

__version__ = "0.1.0"
__all__ = ["ConfigError", "__version__", "load", "load_agent", "run"]
