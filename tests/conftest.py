"""Shared fixtures: the runner-test plugin and paths to shared reference material."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: the original RAAHN map, shipped as the built-in track ``raahn``
REFERENCE_MAP = ROOT / "hebbrun" / "envs" / "tracks" / "raahn.xml"

# The counting protocol used by runner tests is loaded like a user's plugin.
sys.path.insert(0, str(ROOT / "tests"))
os.environ["HEBBRUN_PLUGINS"] = ",".join(
    filter(None, [os.environ.get("HEBBRUN_PLUGINS", ""), "plugins.counting_protocol"]))
os.environ["PYTHONPATH"] = os.pathsep.join(
    filter(None, [str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")]))


@pytest.fixture
def reference_map() -> Path:
    """The original RAAHN map file (the built-in track ``raahn``)."""
    return REFERENCE_MAP


@pytest.fixture
def one_torch_thread():
    """torch on one thread for the test (the batched-RL equivalence tests compare float
    results that a multi-threaded reduction could order differently); restored after."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
