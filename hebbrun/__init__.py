"""hebbrun: experiment runner for reward-modulated Hebbian learning and its PPO baseline."""

from hebbrun import envs as _envs  # noqa: F401  (registers the gymnasium environments)

__version__ = "0.1.0"
from hebbrun.api import run  # noqa: E402,F401  (an experiment from Python, as the command runs it)
from hebbrun.report.frames import load  # noqa: E402,F401  (every run as one DataFrame)
