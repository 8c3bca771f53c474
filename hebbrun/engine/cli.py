"""The ``hebbrun`` command: a Hydra app composing env x agent x modulation x protocol.

    hebbrun experiment=crash_count
    hebbrun experiment=laps_original runner.dry_run=true
    hebbrun -m agent=hebbian,raahn protocol=laps repeats=5 hydra/launcher=joblib
    hebbrun runner.resume=results/crash_count/<run id>

Bad input (unknown keys, wrong types, impossible pairings, broken maps, a results folder
that cannot be written, a resume that would mix inputs) is reported as one line
``hebbrun: error: <field or file>: <problem>`` with exit code 2, before anything is
created; that includes Hydra's own composition errors (an unknown key or option on the
command line, an unparsable override), translated with a did-you-mean. A failed job or a
disk error exits with 1, Ctrl-C with 130, SIGTERM with 143 (the run is then resumable). A
multirun goes on past failing points and exits non-zero at the end (hebbrun.engine.multirun).
Error lines are bounded and escape control characters (hebbrun.engine.messages).

Hydra's ``HYDRA_FULL_ERROR`` in the user's environment does not change that contract: bad
input is one line with exit code 2 whether it is set or not (hebbrun sets it for Hydra
itself, to receive Hydra's errors as exceptions and translate them), and a bug (an
unexpected exception) always prints its full traceback and exits with 1, so there is
nothing left for the variable to reveal. A module of ``HEBBRUN_PLUGINS`` that cannot be
imported is bad input naming the variable.

A run ends with its summary table on stdout (hebbrun.engine.summary). Each point returns its
objective (hebbrun.engine.objective) to the sweeper, so ``hydra/sweeper=optuna`` works::

    hebbrun -m experiment=tune_global_reward
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import re
import sys
import traceback
from pathlib import Path

import hydra
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.core.object_type import ObjectType
from hydra.errors import HydraException, MissingConfigException, OverrideParseException
from hydra.types import RunMode
from hydra.utils import get_original_cwd
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

from hebbrun.core import registry
from hebbrun.core.config import SCHEMAS, ConfigError, did_you_mean, unknown_key
from hebbrun.engine import experiment, multirun
from hebbrun.engine.messages import one_line

#: the config tree ships inside the package (``conf/`` at the top of the checkout links here),
#: so an installed wheel finds it from any working directory
CONFIG_DIR = str(Path(__file__).resolve().parents[1] / "conf")

# Every component registers its schema (and its Hydra defaults, <group>/<name>_schema) on
# import; the group YAML files build on those defaults, so they must exist before Hydra
# composes anything. (hebbrun.engine.experiment stores the top-level and runner schemas.)
# A plugin of HEBBRUN_PLUGINS that cannot be imported is bad input, reported by main().
_plugin_error: ConfigError | None = None
try:
    registry.load_all()
except ConfigError as _err:
    _plugin_error = _err

#: Hydra's job logging for hebbrun (``hydra/job_logging: hebbrun`` in conf/config.yaml): log
#: lines go to stderr (and to the run folder's run.log, added by the runner); Hydra writes
#: no log file of its own, so a run creates nothing outside its run folder
JOB_LOGGING = {
    "version": 1,
    "formatters": {"simple": {"format": "[%(asctime)s][%(levelname)s] %(message)s"}},
    "handlers": {"console": {"class": "logging.StreamHandler", "formatter": "simple",
                             "stream": "ext://sys.stderr"}},
    "root": {"level": "INFO", "handlers": ["console"]},
    "disable_existing_loggers": False,
}
ConfigStore.instance().store(group="hydra/job_logging", name="hebbrun", node=JOB_LOGGING)
# Optuna's storage layer (alembic) logs one INFO line per plugin it sets up when the Optuna
# sweeper starts; they say nothing about the sweep
logging.getLogger("alembic").setLevel(logging.WARNING)



def _without_schemas(get_group_options):
    """Hydra's group options without the ``<name>_schema`` entries: they are the schema
    dataclasses the group YAML files build on (hebbrun.core.config), never a choice, so
    ``--help``, shell completion and ``glob(*)`` sweeps do not offer them."""
    def options(self, group_name, results_filter=ObjectType.CONFIG, *args, **kwargs):
        found = get_group_options(self, group_name, results_filter, *args, **kwargs)
        if results_filter != ObjectType.CONFIG:
            return found
        return [name for name in found if not name.endswith("_schema")]
    options.__wrapped__ = get_group_options
    return options


if not hasattr(ConfigLoaderImpl.get_group_options, "__wrapped__"):
    ConfigLoaderImpl.get_group_options = _without_schemas(ConfigLoaderImpl.get_group_options)

#: the exception the task function raised last (anything else Hydra raises is its own:
#: a composition error, reported as one line)
_task_error: BaseException | None = None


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


def run_config(cfg: DictConfig, overrides: list[str] | None = None,
               sweep: dict | None = None, echo: bool = False) -> Path | None:
    """Run a composed config; returns the run folder (None for a dry run). ``echo`` prints
    the end-of-run summary (the command does; scripts calling this need not)."""
    from hebbrun.engine.runner import start_or_resume

    return start_or_resume(cfg, _original_cwd(), overrides, sweep, echo)


# --------------------------------------------------------------------------- Hydra errors


def _fields_at(key: str, parent) -> tuple[list[str], str]:
    """The keys accepted where ``key`` (dotted) was not found, and how to name the owner."""
    path = key.split(".")
    if len(path) == 1:
        return list(experiment.TOP_LEVEL_FIELDS), ""
    if path[0] == "runner" and len(path) == 2:
        return list(experiment.RUNNER_FIELDS), ""
    name = parent.get("name") if hasattr(parent, "get") else None
    if path[0] in experiment.GROUPS and len(path) == 2 and (path[0], name) in SCHEMAS:
        schema = SCHEMAS[(path[0], name)]
        return [f.name for f in dataclasses.fields(schema)], f"{path[0]} '{name}'"
    keys = [str(k) for k in parent.keys()] if hasattr(parent, "keys") else []
    return [k for k in keys if k != "hydra"], ""


def composition_error(err: Exception) -> str:
    """One line (``<field>: <problem>``) for an error Hydra raised while composing."""
    text = str(err)
    cause = err.__cause__
    if isinstance(err, MissingConfigException) and err.missing_cfg_file:
        group, _, option = str(err.missing_cfg_file).rpartition("/")
        options = [o for o in (err.options or []) if not o.endswith("_schema")]
        if group and options:
            hint = (" (the Optuna sweeper is the optional extra: pip install 'hebbrun[tune]')"
                    if (group, option) == ("hydra/sweeper", "optuna") else "")
            return (f"{group}: no option '{option}'{did_you_mean(option, options)} "
                    f"(options: {', '.join(options)}){hint}")
        return f"{err.missing_cfg_file}: config not found"
    if isinstance(err, OverrideParseException):
        override = getattr(err, "override", "") or ""
        reason = str(getattr(err, "message", "") or text).splitlines()[0]
        return f"{override}: not an override of the form key=value ({reason})"
    if isinstance(cause, (ConfigAttributeError, ConfigKeyError)) and text.startswith(
            "Could not override"):
        key = str(getattr(cause, "full_key", "") or re.findall(r"'([^']*)'", text)[0])
        fields, what = _fields_at(key, getattr(cause, "parent_node", None))
        if not fields:
            wanted = re.findall(r"'([^']*)'", text)[0]
            return f"{key}: no such key (to add one: +{wanted}=...)"
        return str(unknown_key(key.replace("/", "."), fields, what))
    quoted = re.findall(r"'([^']*)'", text)
    if text.startswith("Could not append to config") and quoted:
        return f"{quoted[0]}: already set (override it without the '+')"
    if text.startswith("Could not delete from config") and quoted:
        return f"{quoted[0]}: nothing to delete (no such key)"
    if text.startswith("Could not override") and quoted:
        return str(unknown_key(quoted[0].replace("/", "."), list(experiment.TOP_LEVEL_FIELDS)))
    return " ".join(text.split())


# --------------------------------------------------------------------------- the app


def _task_overrides(hydra_cfg) -> list[str]:
    """The command-line overrides of this job, as typed (``${...}`` not resolved)."""
    return [str(item) for item in OmegaConf.to_container(hydra_cfg.overrides.task,
                                                          resolve=False)]


def _fail_point(message: str, bad_input: bool) -> float:
    """In a multirun: report and record a failed point, and let the sweep go on.

    Returns NaN (a sweeper without a direction, as the basic one, ignores return values);
    to a sweeper that optimises them (Optuna) it raises :class:`hebbrun.engine.multirun.PointFailed`
    instead, so that the trial is marked failed (see hebbrun.engine.multirun).
    """
    hydra_cfg = HydraConfig.get()
    overrides = _task_overrides(hydra_cfg)
    message = one_line(message)
    print(f"hebbrun: error: {message}", file=sys.stderr)
    multirun.record_failure(Path(hydra_cfg.runtime.output_dir), int(hydra_cfg.job.num),
                         overrides, message, bad_input)
    if multirun.optimising(hydra_cfg):
        raise multirun.PointFailed(message)
    return math.nan


def objective_value(run_dir: Path | None) -> float:
    """The run's objective (manifest ``objective``, hebbrun.engine.objective); NaN for a dry run,
    a run without an objective or one whose objective has no finite value."""
    if run_dir is None:
        return math.nan
    from hebbrun.engine.results import read_manifest

    value = (read_manifest(run_dir).get("objective") or {}).get("value")
    return math.nan if value is None else float(value)


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def _app(cfg: DictConfig) -> float:
    global _task_error
    try:
        return _task(cfg)
    except BaseException as err:
        _task_error = err
        raise


def _task(cfg: DictConfig) -> float:
    """One point: run it and return its objective to the sweeper (hebbrun.engine.objective); see
    hebbrun.engine.multirun for a point that fails."""
    hydra_cfg = HydraConfig.get()
    in_sweep = hydra_cfg.mode == RunMode.MULTIRUN
    overrides = _task_overrides(hydra_cfg)
    if in_sweep:  # the sweeper reads it should this point's worker process die
        multirun.record_point(Path(hydra_cfg.runtime.output_dir), "started")
    value, run_dir = _run_point(cfg, hydra_cfg, in_sweep, overrides)
    if in_sweep:
        multirun.record_point(Path(hydra_cfg.runtime.output_dir), "done", run_dir)
    return value


def _run_point(cfg: DictConfig, hydra_cfg, in_sweep: bool,
               overrides: list[str]) -> tuple[float, Path | None]:
    """The body of :func:`_task`: run the point, report its failure, return its value and
    its run folder."""
    from hebbrun.engine import requeue
    from hebbrun.engine.results import StorageError
    from hebbrun.engine.runner import RunError, RunInterrupted

    try:
        # a requeued cluster job continues its own run folder (hebbrun.engine.requeue)
        finished = requeue.resume_own_run(cfg)
        run_dir = finished or run_config(
            cfg, overrides, sweep_record(hydra_cfg) if in_sweep else None, echo=True)
    except RunInterrupted as err:
        where = f"; finished repeats are kept: hebbrun runner.resume={err.run_dir}" \
            if err.run_dir else ""
        print(f"hebbrun: interrupted by {err.signal_name}{where}", file=sys.stderr)
        sys.exit(143 if err.signal_name == "SIGTERM" else 130)
    except ConfigError as err:
        if in_sweep:
            return _fail_point(str(err), bad_input=True), None
        print(f"hebbrun: error: {one_line(str(err))}", file=sys.stderr)
        sys.exit(2)
    except (RunError, StorageError) as err:
        if in_sweep:
            return _fail_point(str(err), bad_input=False), None
        print(f"hebbrun: error: {one_line(str(err))}", file=sys.stderr)
        sys.exit(1)
    except Exception as err:  # a bug: show where, and in a sweep go on with the others
        if not in_sweep:
            raise
        traceback.print_exc()
        return _fail_point(f"{type(err).__name__}: {err}".splitlines()[0],
                           bad_input=False), None
    if finished is not None:  # nothing ran here, so no summary was printed
        # the summary's last two lines, so a log reads the same either way
        print(f"results: {run_dir}\nnext: hebbrun-report {run_dir}")
    value = objective_value(run_dir)
    if in_sweep and math.isnan(value) and multirun.optimising(hydra_cfg):
        spec = cfg.get("objective") or "the protocol's default"
        raise multirun.PointFailed(f"{run_dir}: objective {spec} has no finite value (no "
                                "complete run has one, or the run is a dry run)")
    return value, run_dir


def sweep_record(hydra_cfg) -> dict:
    """The manifest's ``sweep`` entry of a multirun point: which sweeper, its direction
    (``maximize``/``minimize``, a list for several objectives, None when the sweeper has
    none, as the basic one), the job number and the sweep folder."""
    direction = hydra_cfg.sweeper.get("direction") if "sweeper" in hydra_cfg else None
    if isinstance(direction, (list, tuple)) or OmegaConf.is_list(direction):
        direction = [str(getattr(d, "name", d)) for d in direction]
    elif direction is not None:
        direction = str(getattr(direction, "name", direction))
    return {"sweeper": hydra_cfg.runtime.choices.get("hydra/sweeper"), "direction": direction,
            "job": int(hydra_cfg.job.num),
            "dir": str(_original_cwd() / Path(str(hydra_cfg.sweep.dir)))}


def main() -> None:
    """Console entry point (``hebbrun``)."""
    # One BLAS thread per process: batching and worker processes provide the parallelism.
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    if _plugin_error is not None:
        print(f"hebbrun: error: {one_line(str(_plugin_error))}", file=sys.stderr)
        sys.exit(2)
    arguments = sys.argv[1:]
    if "--version" in arguments:  # hebbrun's own version (Hydra's flag would print Hydra's)
        from hebbrun import __version__

        print(f"hebbrun {__version__}")
        sys.exit(0)
    if "--help" in arguments or "-h" in arguments:  # Hydra names the app after this module
        sys.argv.append("hydra.help.app_name=hebbrun")
    # Hydra re-raises its errors (instead of printing several lines and exiting with 1), so
    # that composition errors become the promised one line. The user's own HYDRA_FULL_ERROR
    # changes nothing of that contract: bad input is one line with exit code 2 whatever it
    # says, and a bug prints its full traceback (exit code 1) whatever it says.
    user_full_error = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        _app()
    except (HydraException, OmegaConfBaseException) as err:
        if err is _task_error:
            raise
        print(f"hebbrun: error: {one_line(composition_error(err))}", file=sys.stderr)
        sys.exit(2)
    except OSError as err:
        if err is _task_error:
            raise
        # e.g. the multirun sweep folder cannot be created under runner.results_dir
        print(f"hebbrun: error: {err.filename or 'hydra'}: cannot create "
              f"({err.strerror or err})", file=sys.stderr)
        sys.exit(2)
    except Exception as err:
        # the sweeper stopped the sweep: its own error, or a failed point it re-raised
        # (Optuna, when the share of failed trials exceeds its max_failure_rate)
        stopped = isinstance(err, multirun.PointFailed) or err is not _task_error
        if multirun.SWEEP_DIR is None or not stopped:
            raise
        sys.exit(multirun.sweeper_stopped(err))
    finally:
        if user_full_error is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = user_full_error
    if multirun.FAILED:
        sys.exit(multirun.exit_code(multirun.FAILED))


if __name__ == "__main__":
    main()
