"""Run the ``hebbrun`` entry point (``hebbrun.engine.cli.main``) for many argument lists in one
process, each in its own working directory: the bad-input table of test_bad_inputs.py costs
one interpreter start instead of one per case.

    python tests/cli_harness.py cases.json   # [{"args": [...], "cwd": "..."}, ...]

prints one JSON list of ``{"code", "stdout", "stderr"}``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys


def run_case(args: list[str], cwd: str) -> dict:
    from hydra.core.global_hydra import GlobalHydra

    from hebbrun.engine import cli, multirun

    GlobalHydra.instance().clear()
    multirun.FAILED.clear()
    cli._task_error = None
    os.chdir(cwd)
    sys.argv = ["hebbrun", *args]
    out, err = io.StringIO(), io.StringIO()
    code = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            cli.main()
        except SystemExit as done:
            code = done.code if isinstance(done.code, int) else 1
        except BaseException as crash:  # noqa: BLE001  (reported to the test)
            code = f"crashed: {type(crash).__name__}: {crash}"
    return {"code": code, "stdout": out.getvalue(), "stderr": err.getvalue()}


def main() -> None:
    with open(sys.argv[1]) as handle:
        cases = json.load(handle)
    outcomes = [run_case(case["args"], case["cwd"]) for case in cases]
    sys.stdout.write(json.dumps(outcomes))


if __name__ == "__main__":
    main()
