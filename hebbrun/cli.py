"""The ``hebbrun`` command: a Hydra app composing env x agent x modulation x protocol.

    hebbrun experiment=crash_count
    hebbrun experiment=laps_original runner.dry_run=true
    hebbrun -m agent=hebbian,raahn protocol=laps repeats=5 hydra/launcher=joblib
    hebbrun runner.resume=results/crash_count/<run id>

Bad input (unknown keys, wrong types, impossible pairings, broken maps) is reported as one
line ``hebbrun: error: <field or file>: <problem>`` with exit code 2, before anything runs.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import hydra
from hydra.utils import get_original_cwd
from omegaconf import DictConfig

from hebbrun import registry

#: the config tree ships inside the package (``conf/`` at the top of the checkout links here),
#: so an installed wheel finds it from any working directory
CONFIG_DIR = str(Path(__file__).resolve().parent / "conf")

# Every component registers its schema (and its Hydra defaults, <group>/<name>_schema) on
# import; the group YAML files build on those defaults, so they must exist before Hydra
# composes anything.
registry.load_all()


def compose_group(group: str, option: str) -> DictConfig:
    """The composed config of one group option (``compose_group("agent", "ppo_seed")``): its
    YAML over its schema's defaults, as the ``hebbrun`` command would compose it."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose("config", overrides=[f"{group}={option}"])[group]


def _original_cwd() -> Path:
    try:
        return Path(get_original_cwd())
    except ValueError:  # not inside a Hydra app (tests calling run_config directly)
        return Path.cwd()


def run_config(cfg: DictConfig) -> Path | None:
    """Run a composed config; returns the run folder (None for a dry run)."""
    from hebbrun.runner import start_or_resume

    return start_or_resume(cfg, _original_cwd())


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def _app(cfg: DictConfig) -> None:
    from hebbrun import requeue
    from hebbrun.config import ConfigError
    from hebbrun.runner import RunError

    try:
        # a requeued cluster job continues its own run folder (hebbrun.requeue)
        run_dir = requeue.resume_own_run(cfg) or run_config(cfg)
    except ConfigError as err:
        print(f"hebbrun: error: {err}", file=sys.stderr)
        sys.exit(2)
    except RunError as err:
        print(f"hebbrun: error: {err}", file=sys.stderr)
        sys.exit(1)
    if run_dir is not None:
        print(f"hebbrun: results in {run_dir} (episodes.csv, runs.csv, timings.csv)")


def main() -> None:
    """Console entry point (``hebbrun``)."""
    # One BLAS thread per process: batching and worker processes provide the parallelism.
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    _app()


if __name__ == "__main__":
    main()
