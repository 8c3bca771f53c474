"""hebbrun's default multirun sweeper: Hydra's basic sweeper, but a point that cannot be
composed fails alone. (It lives in the ``hydra_plugins`` namespace package because Hydra
instantiates sweepers only from there; Hydra imports it when it scans its plugins.)

Hydra's basic sweeper composes every point of a batch before it launches any and stops the
whole sweep at the first that fails (``hebbrun -m agent=raahn,rahn`` would run nothing). This
sweeper composes each point on its own: a point that fails records its one-line error like
any failed point (:mod:`hebbrun.engine.multirun`: ``<sweep dir>/<job number>/hebbrun-failed.json``,
listed in the end-of-sweep summary, non-zero exit) and the others are launched, with the job
numbers they would have had. A worker process of the launcher that dies (killed, out of
memory) fails only the point it was running: the sweep runs the others
(:meth:`HebbrunSweeper.launch_surviving`). It is the default (``hydra/sweeper: hebbrun`` in
hebbrun/conf/config.yaml); ``hydra/sweeper=basic`` restores Hydra's, ``hydra/sweeper=optuna`` tunes.
"""


import re
import sys
from collections import deque
from collections.abc import Sequence
from concurrent.futures import BrokenExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.config_store import ConfigStore
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from hebbrun.engine import multirun, tuning
from hebbrun.engine.messages import one_line


@dataclass
class HebbrunSweeperConf:
    """Config of ``hydra/sweeper=hebbrun`` (the basic sweeper's keys)."""

    _target_: str = "hydra_plugins.hebbrun_sweeper.hebbrun_sweeper.HebbrunSweeper"
    max_batch_size: int | None = None
    params: dict[str, str] | None = None


ConfigStore.instance().store(group="hydra/sweeper", name="hebbrun", node=HebbrunSweeperConf,
                             provider="hebbrun")

# hydra/sweeper=optuna: a resumed study draws no trial again, and its best trial is written
# next to the run folders (hebbrun.engine.tuning)
tuning.install()


def contiguous(points: Sequence[tuple[int, Sequence[str]]]) -> "list[tuple[int, list]]":
    """Split numbered points into runs of consecutive job numbers: [(first number, points)]."""
    runs: list[tuple[int, list]] = []
    for number, point in points:
        if runs and runs[-1][0] + len(runs[-1][1]) == number:
            runs[-1][1].append(point)
        else:
            runs.append((number, [point]))
    return runs


class HebbrunSweeper(BasicSweeper):
    """Hydra's basic sweeper with per-point composition (see the module docstring)."""

    def sweep(self, arguments: list[str]) -> Any:
        from hebbrun.engine.cli import composition_error

        assert self.config is not None and self.launcher is not None
        assert self.hydra_context is not None
        params_conf = [*self._parse_config(), *arguments]
        parser = OverridesParser.create(config_loader=self.hydra_context.config_loader)
        self.overrides = self.split_arguments(parser.parse_overrides(params_conf),
                                              self.max_batch_size)
        sweep_dir = Path(self.config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        returns = []
        first = 0
        while not self.is_done():
            batch = self.get_job_batch()
            composable = []
            for number, point in enumerate(batch, start=first):
                try:
                    self.hydra_context.config_loader.load_sweep_config(self.config, list(point))
                except (HydraException, OmegaConfBaseException) as err:
                    message = one_line(composition_error(err))
                    print(f"hebbrun: error: {message}", file=sys.stderr)
                    multirun.record_failure(sweep_dir / str(number), number, list(point), message,
                                         bad_input=True)
                    continue
                composable.append((number, point))
            returns.extend(self.launch_surviving(composable, sweep_dir))
            first += len(batch)
        return returns

    def launch_surviving(self, numbered: "list[tuple[int, Sequence[str]]]",
                         sweep_dir: Path) -> list:
        """Launch numbered points; a worker process that dies fails only its own point.

        A launcher whose worker process dies (joblib's loky raises TerminatedWorkerError, a
        BrokenExecutor, and kills the launch's other workers) returns nothing for the whole
        launch. Each point records in its job folder that it started and that it ended
        (:func:`hebbrun.engine.multirun.record_point`); after such a launch the points that
        ended are kept, those that were running run again one at a time (so the one whose
        process dies again is known: it alone is recorded as failed), and those that never
        started are launched together again.
        """
        returns = []
        groups = deque(contiguous(numbered))
        while groups:
            start, points = groups.popleft()
            numbers = range(start, start + len(points))
            for number in numbers:
                multirun.clear_point(sweep_dir / str(number))
            try:
                results = self.launcher.launch(points, initial_job_idx=start)
            except BrokenExecutor as err:
                reason = " ".join(str(err).split()) or type(err).__name__
                if len(points) == 1:
                    message = multirun_died_message(type(err).__name__, reason)
                    print(f"hebbrun: error: {message}", file=sys.stderr)
                    multirun.record_failure(sweep_dir / str(start), start, list(points[0]),
                                            message, bad_input=False)
                    continue
                states = {n: multirun.point_state(sweep_dir / str(n)) for n in numbers}
                running = [(n, p) for n, p in zip(numbers, points) if states[n] == "started"]
                waiting = [(n, p) for n, p in zip(numbers, points) if states[n] == ""]
                if not running:  # nothing says which point it was: each runs alone
                    running, waiting = waiting, []
                print(f"hebbrun: a worker process died ({type(err).__name__}); running again "
                      f"the {len(running)} point(s) it interrupted, one at a time, and the "
                      f"{len(waiting)} not started", file=sys.stderr)
                groups.extendleft(reversed([*((n, [p]) for n, p in running),
                                            *contiguous(waiting)]))
                continue
            for result in results:
                _ = result.return_value  # re-raises what a job did not handle itself
            returns.append(results)
        return returns


def multirun_died_message(kind: str, reason: str) -> str:
    """The one-line error of a point whose worker process died while running it alone:
    the exception's kind and the exit codes loky names (else its first sentence)."""
    codes = re.search(r"exit codes of the workers are (\{[^}]*\})", reason)
    why = f"exit codes {codes.group(1)}" if codes else reason.split(". ")[0]
    return one_line(f"the worker process running this point died ({kind}: {why})")
