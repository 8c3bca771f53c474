"""The fingerprint check of make check-numbers (tests/regression/preset_digests.py): a run
passes when it equals one recorded machine variant, and a changed CSV is named."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent / "regression" / "preset_digests.py"


def load():
    spec = importlib.util.spec_from_file_location("preset_digests", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_run_passes_on_any_recorded_machine_and_names_what_changed():
    digests = load()
    plain = {"episodes.csv": "a", "runs.csv": "b"}
    assert digests.compare(plain, dict(plain), "AVX2, x") == ("recorded", [])
    assert digests.compare(plain, {"episodes.csv": "a", "runs.csv": "c"}, "AVX2, x") == (
        None, ["runs.csv"])
    two = {"variants": {"recorded": plain,
                        "AVX2, x": {"episodes.csv": "e", "runs.csv": "f"}}}
    assert digests.compare(two, {"episodes.csv": "e", "runs.csv": "f"}, "AVX512, y") == (
        "AVX2, x", [])
    # a number that moved on this machine is named against this machine's variant
    assert digests.compare(two, {"episodes.csv": "e", "runs.csv": "z"}, "AVX2, x") == (
        None, ["runs.csv"])
    # a CSV that appears or disappears is a change too
    assert digests.compare(plain, {"episodes.csv": "a"}, "AVX2, x") == (None, ["runs.csv"])


def test_add_machine_never_overwrites_this_machines_variant():
    digests = load()
    plain = {"runs.csv": "b"}
    expected = {"new_cpu": dict(plain),
                "moved": {"variants": {"recorded": dict(plain), "AVX2, x": {"runs.csv": "f"}}}}
    found = {"new_cpu": {"runs.csv": "c"}, "moved": {"runs.csv": "z"}}
    assert digests.add_machine(expected, found, ["new_cpu", "moved"], "AVX2, x") == ["moved"]
    assert expected["new_cpu"] == {"variants": {"recorded": plain, "AVX2, x": {"runs.csv": "c"}}}
    # the number that moved on this machine keeps its recorded variant, so --check still fails
    assert expected["moved"]["variants"]["AVX2, x"] == {"runs.csv": "f"}
