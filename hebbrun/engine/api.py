"""``hebbrun.run``: run an experiment from Python (a notebook) as the command would.

    >>> import hebbrun
    >>> run_dir = hebbrun.run("crash_count", overrides=["repeats=2"])
    >>> hebbrun.load(run_dir).groupby("arm")["final_laps"].mean()
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from hebbrun.core.config import ConfigError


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


class SavedPolicy:
    """One saved agent of a run as a policy with stable-baselines3's ``predict``.

    Made by :func:`load_agent`; learning is off and only the deterministic policy exists
    for the Hebbian agents (their output noise is drawn in lockstep with a batch).

    Attributes:
        run_dir: the run folder; ``arm`` and ``repeat``: which saved agent.
        agent, modulation, env: the arm's validated config nodes, as the run had them.
        learner: the batched learner (one seed) holding the saved state.
    """

    def __init__(self, run_dir: Path, arm: str, repeat: int, arm_spec, learner) -> None:
        self.run_dir = run_dir
        self.arm = arm
        self.repeat = repeat
        self.agent = arm_spec.agent
        self.modulation = arm_spec.modulation
        self.env = arm_spec.env
        self.learner = learner
        self._act = learner.policy(0, deterministic=True)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """The action for an observation (or a batch of them, leading axis) and ``None``
        (no recurrent state), as ``stable_baselines3``'s ``predict``. Only
        ``deterministic=True`` exists for agents without a stochastic policy."""
        import numpy as np

        if not deterministic:
            raise NotImplementedError(f"agent '{self.agent.name}': only the deterministic "
                                      "policy is saved (predict(obs, deterministic=True))")
        x = np.asarray(observation, dtype=np.float64)
        single = x.ndim == 1
        actions = np.asarray(self._act(x[None] if single else x))
        return (actions[0] if single else actions), None

    def env_config(self, **overrides):
        """The arm's env config with ``overrides`` (``track="oval"``), validated."""
        from omegaconf import OmegaConf

        from hebbrun.core.config import validate_node

        node = OmegaConf.create(OmegaConf.to_container(self.env, resolve=True))
        for key, value in overrides.items():
            if key not in node:
                raise ConfigError(f"env.{key}: env '{node.name}' has no such key")
            node[key] = value
        return validate_node("env", node)

    def __repr__(self) -> str:
        return (f"SavedPolicy({self.run_dir.name}, arm={self.arm!r}, repeat={self.repeat}, "
                f"agent={self.agent.name!r})")


def load_agent(run: str | Path, arm: str | None = None, repeat: int = 0) -> SavedPolicy:
    """A saved agent of a finished run, ready to drive: ``policy.predict(obs)``.

        >>> policy = hebbrun.load_agent("results/crash_count", arm="raahn", repeat=0)
        >>> action, _ = policy.predict(observation, deterministic=True)

    The learner is rebuilt from the run's ``config.yaml`` (its agent, modulation and env)
    and its state read from the run's ``artifacts/<arm>_r<repeat>_agent.*`` by the learner's
    own ``Learner.load`` (an npz read without pickle; the file must have the sha256 the
    manifest recorded). Observations are the env's (``hebbrun/CarTrack-v0`` on the car track:
    the rangefinder activations).

    Args:
        run: a run folder, or an experiment folder (its newest complete run with saved agents).
        arm: the trained arm (may be omitted when the run has one arm with saved agents).
        repeat: the repeat whose final state to load.

    Raises:
        hebbrun.core.config.ConfigError: no such run, arm or saved repeat, or a file that
            changed since the run saved it (one line).
    """
    import hashlib

    import numpy as np
    from omegaconf import OmegaConf

    from hebbrun.core import registry
    from hebbrun.core.config import did_you_mean
    from hebbrun.core.declarations import env_declaration
    from hebbrun.core.rng import BatchRNG, keys_from_seeds
    from hebbrun.engine.assembly import build_learner
    from hebbrun.engine.experiment import build_arms
    from hebbrun.protocols.evaluate import _manifest, resolve_run

    run_dir = resolve_run(str(run), Path.cwd(), "run")
    manifest = _manifest(run_dir, "run")
    saved = manifest["agents"]
    if arm is None:
        if len(saved) != 1:
            raise ConfigError(f"arm: {run_dir} saved agents of {len(saved)} arms "
                              f"({', '.join(saved)}); name one")
        arm = next(iter(saved))
    if arm not in saved:
        raise ConfigError(f"arm: no saved agents of arm '{arm}' in {run_dir}"
                          f"{did_you_mean(str(arm), list(saved))} (saved: {', '.join(saved)})")
    entry = saved[arm].get(str(int(repeat)))
    if entry is None:
        kept = sorted(int(r) for r in saved[arm])
        raise ConfigError(f"repeat: arm '{arm}' of {run_dir} saved no agent of repeat {repeat} "
                          f"(saved repeats: {_spans(kept)})")
    path = (run_dir / entry["file"]).resolve()
    if run_dir.resolve() not in path.parents:
        raise ConfigError(f"run: {run_dir}/manifest.json names {entry['file']}, outside the "
                          "run folder")
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as err:
        raise ConfigError(f"run: {path}: {err.strerror or err}") from None
    if digest != entry["sha256"]:
        raise ConfigError(f"run: {path} changed since the run saved it (sha256 "
                          f"{entry['sha256'][:12]} -> {digest[:12]})")
    config = OmegaConf.load(run_dir / "config.yaml")
    registry.load_all()  # every component registers its schema
    try:
        arms = {a.name: a for a in build_arms(config, Path(manifest.get("cwd") or run_dir))}
    except ConfigError as err:
        raise ConfigError(f"run: {run_dir}/config.yaml no longer builds: {err}") from None
    spec = arms[arm]
    env = env_declaration(spec.env)
    if env.statics and env.make_sim is not None:  # e.g. the walls, for the modulation
        sim = env.make_sim(1, np.zeros(1, dtype=np.uint64))
        env = env.with_data(**{name: getattr(sim, name) for name in env.statics})
    rng = BatchRNG(keys_from_seeds([np.random.SeedSequence(0)]))
    learner = build_learner(spec.agent, spec.modulation, env, 1, rng)
    try:
        learner.load(0, path)
    except ValueError as err:
        raise ConfigError(f"run: {one_line_text(err)}") from None
    return SavedPolicy(run_dir, arm, int(repeat), spec, learner)


def one_line_text(err: BaseException) -> str:
    from hebbrun.engine.messages import one_line

    return one_line((str(err).splitlines() or [""])[0])


def _spans(values: list[int]) -> str:
    from hebbrun.engine.messages import spans

    return spans(values) or "none"
