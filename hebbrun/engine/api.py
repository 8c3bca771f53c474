"""``hebbrun.run``: run an experiment from Python (a notebook) as the command would.

    >>> import hebbrun
    >>> run_dir = hebbrun.run("crash_count", overrides=["repeats=2"])
    >>> hebbrun.load(run_dir).groupby("arm")["final_laps"].mean()
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


def run(experiment: str | None, overrides: Sequence[str] = (), *,
        config_dir: str | Path | None = None, progress: bool = False,
        cwd: str | Path | None = None) -> Path | None:
    """Compose ``experiment=<experiment>`` plus ``overrides`` as ``hebbrun`` does, run it and
    return the run folder.

    Args:
        experiment: a preset of ``hebbrun/conf/experiment`` (``"crash_count"``), or None for
            the bare config (``hebbrun`` without ``experiment=``).
        overrides: Hydra overrides, as on the command line (``["repeats=2", "agent=hebbian"]``).
        config_dir: a folder of your own config groups, searched before the built-in ones
            (the command's ``-cd``/``--config-dir``).
        progress: draw tqdm progress bars (off by default; drawn only when stderr is a
            terminal). ``runner.progress=...`` in ``overrides`` wins.
        cwd: where relative paths (``runner.results_dir``, track files) resolve; default the
            current directory.

    Returns:
        The run folder (``results/<experiment_name>/<run id>``), or None for a dry run
        (``runner.dry_run=true``). The end-of-run summary is printed, as by the command.

    Raises:
        hebbrun.core.config.ConfigError: bad input (an unknown key or option, a wrong value, an
            unparsable override...), with the command's one-line message; nothing is created.
        hebbrun.engine.runner.RunError: a job failed (the run folder says ``failed``).
        hebbrun.engine.results.StorageError: a file of the run could not be written.
        hebbrun.engine.runner.RunInterrupted: Ctrl-C (the run is resumable:
            ``hebbrun.run(None, ["runner.resume=<run dir>"])``).
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from hydra.initialize import get_gh_backup, restore_gh_from_backup
    from omegaconf.errors import OmegaConfBaseException

    from hebbrun.core.config import ConfigError
    from hebbrun.engine.cli import CONFIG_DIR, composition_error
    from hebbrun.engine.runner import start_or_resume

    if isinstance(overrides, str):
        raise ConfigError(f"overrides: a list of overrides, not the string {overrides!r}")
    overrides = [str(item) for item in overrides]
    head = [f"runner.progress={'true' if progress else 'false'}"]
    if experiment is not None:
        head.insert(0, f"experiment={experiment}")
    if config_dir is not None:
        folder = Path(config_dir).expanduser().resolve()
        if not folder.is_dir():
            raise ConfigError(f"config_dir: {folder} is not a folder")
        head.append(f"hydra.searchpath=[file://{folder}]")
    backup = get_gh_backup()  # a Hydra app or compose() of the caller's stays as it was
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            cfg = compose("config", overrides=[*head, *overrides])
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(composition_error(err)) from None
    finally:
        restore_gh_from_backup(backup)
    where = Path.cwd() if cwd is None else Path(cwd).expanduser().resolve()
    typed = [f"experiment={experiment}"] if experiment is not None else []
    return start_or_resume(cfg, where, [*typed, *overrides], echo=True)
