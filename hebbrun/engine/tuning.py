"""Optuna studies that resume without repeating themselves, and say their best trial.

``hydra/sweeper=optuna`` with a database storage (``hydra.sweeper.storage=sqlite:///study.db``)
keeps a study between invocations: running the same command again continues it with
``hydra.sweeper.n_trials`` more trials. Two things are added to Hydra's Optuna sweeper
(:func:`install`, applied by hebbrun's sweeper plugin when Hydra loads its plugins):

- **No duplicate trials on a resume.** The sampler is seeded from ``sampler.seed``; a resumed
  study would draw the same start-up trials again (trials 2-3 copies of 0-1). When the
  storage already holds trials, the sampler is rebuilt with the seed
  :func:`resumed_seed` ``(seed, trials stored)``; a new study keeps the seed as given, so its
  trials are what they always were.
- **The best trial, where the runs are.** At the end the best value, its parameters, the
  command that reproduces it and its run folder are printed and written to
  ``<runner.results_dir>/<experiment_name>/<study name>_best.yaml``, next to the trials' run
  folders (Hydra's own ``optimization_results.yaml`` stays in the hidden sweep folder).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

#: the suffix of the best-trial file in the experiment's results folder
BEST_SUFFIX = "_best.yaml"


def resumed_seed(seed: int, stored_trials: int) -> int:
    """The sampler seed of a study resumed with ``stored_trials`` trials in its storage:
    ``seed`` itself for a new study, else a 31-bit seed drawn from
    ``SeedSequence([seed, stored_trials])`` (each resume point its own stream)."""
    if stored_trials == 0:
        return int(seed)
    state = np.random.SeedSequence([int(seed), int(stored_trials)]).generate_state(1)[0]
    return int(state) & 0x7FFFFFFF


def stored_trials(storage: Any, study_name: str | None) -> int:
    """How many trials the study ``study_name`` already holds in ``storage`` (0: no storage,
    no name, or no such study yet)."""
    if not storage or not study_name:
        return 0
    import optuna

    for summary in optuna.study.get_all_study_summaries(storage=str(storage)):
        if summary.study_name == study_name:
            return int(summary.n_trials)
    return 0


def reseed_for_resume(impl: Any) -> int:
    """Before Hydra's Optuna sweeper creates (or loads) its study: rebuild its sampler with
    :func:`resumed_seed` when the storage already holds trials. Returns the stored count."""
    from hydra.utils import instantiate

    sampler_cfg = impl.config.hydra.sweeper.get("sampler")
    n = stored_trials(impl.storage, impl.study_name)
    if n and sampler_cfg is not None and sampler_cfg.get("seed") is not None:
        seed = resumed_seed(int(sampler_cfg.seed), n)
        impl.sampler = instantiate(sampler_cfg, seed=seed)
        print(f"hebbrun: resuming Optuna study '{impl.study_name}' ({n} trial(s) stored); "
              f"sampler seed {int(sampler_cfg.seed)} -> {seed} so that no trial repeats",
              flush=True)
    return n


def _resolved(cfg: Any, key: str) -> Any:
    from omegaconf import OmegaConf

    return OmegaConf.select(cfg, key, default=None)


def launched_value(key: str, value: Any) -> Any:
    """A best-trial parameter as its trial's config got it. Optuna keeps a categorical
    choice as text when it is not a plain number (``choice([64, 64], [128, 128])``:
    ``'[64,64]'``, ``choice(auto, "-0.5")``: ``'-0.5'``); the trial's override
    ``key=[64,64]`` parsed that text (into a list, a number...), so it is parsed the same way
    here; a value that is not text is returned as stored."""
    if not isinstance(value, str):
        return value
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        return OverridesParser.create().parse_override(f"{key}={value}").value()
    except Exception:  # not an override value: keep the text
        return value


def _matches(config: dict, params: dict[str, Any]) -> bool:
    for key, wanted in params.items():
        node: Any = config
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                return False
            node = node[part]
        if isinstance(wanted, float) and isinstance(node, (int, float)):
            if not math.isclose(float(node), wanted, rel_tol=1e-12, abs_tol=1e-15):
                return False
        elif node != wanted:
            return False
    return True


def best_run_folder(experiment_dir: Path, params: dict[str, Any]) -> Path | None:
    """The newest complete run of ``experiment_dir`` whose config.yaml has ``params``."""
    if not experiment_dir.is_dir():
        return None
    for run_dir in sorted((p for p in experiment_dir.iterdir() if p.is_dir()), reverse=True):
        try:
            manifest = json.loads((run_dir / "manifest.json").read_text())
            config = yaml.safe_load((run_dir / "config.yaml").read_text())
        except (OSError, ValueError, yaml.YAMLError):
            continue
        if manifest.get("status") == "complete" and _matches(config, params):
            return run_dir
    return None


def write_best(impl: Any) -> Path | None:
    """After the sweep: print the best trial and write it next to the run folders (see the
    module docstring); None when the sweeper wrote no single-objective result."""
    sweep_dir = Path(str(impl.config.hydra.sweep.dir))
    try:
        result = yaml.safe_load((sweep_dir / "optimization_results.yaml").read_text())
    except (OSError, yaml.YAMLError):
        return None
    if not isinstance(result, dict) or "best_params" not in result:
        return None  # several objectives: Hydra's file holds the Pareto front
    stored = dict(result["best_params"])
    params = {key: launched_value(key, value) for key, value in stored.items()}
    results_dir = Path(str(_resolved(impl.config, "runner.results_dir") or "results")).resolve()
    experiment = str(_resolved(impl.config, "experiment_name") or "")
    experiment_dir = results_dir / experiment
    run_dir = best_run_folder(experiment_dir, params)
    name = impl.study_name or "study"
    # the sweep's own overrides (its scale: repeats=...), then the best parameters
    given = [str(o) for o in (_resolved(impl.config, "hydra.overrides.task") or [])
             if not str(o).startswith("hydra.") and str(o).split("=", 1)[0] not in params]
    command = " ".join(["hebbrun", *given,
                        *(f"{key}={value!r}" if isinstance(value, str)
                          else f"{key}={stored[key]}" for key, value in params.items())])
    record = {"study_name": name, "storage": impl.storage, "best_value": result["best_value"],
              "best_params": params, "run_dir": None if run_dir is None else str(run_dir),
              "command": command}
    experiment_dir.mkdir(parents=True, exist_ok=True)
    path = experiment_dir / f"{name}{BEST_SUFFIX}"
    path.write_text(yaml.safe_dump(record, sort_keys=False))
    shown = " ".join(f"{key}={value:.6g}" if isinstance(value, float) else f"{key}={value}"
                     for key, value in params.items())
    print(f"best trial: {result['best_value']:.6g} at {shown}\n"
          f"  run folder: {run_dir or 'not found'}\n  reproduce: {command}\n"
          f"  written to {path}", flush=True)
    return path


def install() -> None:
    """Wrap Hydra's Optuna sweeper (when installed) with :func:`reseed_for_resume` and
    :func:`write_best`. Idempotent; imports nothing of Optuna until a sweep runs."""
    try:
        from hydra_plugins.hydra_optuna_sweeper.optuna_sweeper import OptunaSweeper
    except ImportError:  # the [tune] extra is not installed
        return
    if getattr(OptunaSweeper.sweep, "hebbrun", False):
        return
    original = OptunaSweeper.sweep

    def sweep(self, arguments):
        reseed_for_resume(self.sweeper)
        returned = original(self, arguments)
        write_best(self.sweeper)
        return returned

    sweep.hebbrun = True
    OptunaSweeper.sweep = sweep
