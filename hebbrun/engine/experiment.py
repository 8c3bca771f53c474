"""From a composed Hydra config to a validated experiment: protocol, arms and jobs.

An experiment is protocol x arms x repeats. ``cfg.arms`` maps arm names to optional
``agent``, ``modulation`` and ``env`` nodes; each is merged over the top-level node of the
same group when it names the same component (or no component), and replaces it when it
names another one. With no arms, the experiment has one arm named after the agent.

Seeds: the job of (arm, repeat) gets ``SeedSequence(cfg.seed, spawn_key=(crc32(arm name),
repeat))``: independent streams, stable when arms are added, removed or reordered, and
independent of batching and worker count.
"""

from __future__ import annotations

import dataclasses
import unicodedata
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

from hebbrun.core import registry
from hebbrun.core.config import (
    ConfigError,
    bounded,
    merge_into_schema,
    prepare_inputs,
    register_schema,
    validate_node,
)
from hebbrun.engine.objective import Objective, resolve_objective
from hebbrun.protocols.base import PROTOCOLS, Arm, Job, Protocol

ARM_KEYS = ("agent", "modulation", "env")


@register_schema("runner", "default")
@dataclass
class RunnerConfig:
    """How to run an experiment (``runner.*``); none of these keys changes a number.

    Attributes:
        results_dir: where run folders go (``<results_dir>/<experiment_name>/<run id>``);
            a relative path resolves against the directory hebbrun was started in. It must
            be a writable folder (created when missing).
        workers: worker processes; the repeats of an arm are split into contiguous batches
            over them.
        batch_size: largest batch of repeats simulated together in one process (0: all
            pending repeats of an arm).
        resume: path of an unfinished run folder to complete: re-runs only the missing
            (arm, repeat) pairs, refusing if any input or the code differs from the run's.
        dry_run: print the jobs and the ticks they would simulate (for a resume: the missing
            jobs), run every check, create nothing.
        progress: tqdm progress bars, drawn only when stderr is a terminal (never into a log
            file).
        threads: BLAS/numba threads per worker process (0: the cores divided by workers).
        allow_changed_code: resume even when the code (source or package versions) differs
            from the run's; each resume is listed in the manifest with its own code state.
        progress_interval: seconds between the progress lines logged outside a terminal
            (hebbrun.engine.progress), where no bar is drawn.
        loggers: experiment trackers every stored CSV row streams to: ``tensorboard``,
            ``mlflow`` (hebbrun.engine.tracking; the ``[track]`` extra).
        mlflow_uri: MLflow's tracking URI; null: ``sqlite:///<results_dir>/mlflow.db``.
        save_agents: which final learner states go to ``artifacts/`` (what
            ``protocol=evaluate`` and ``hebbrun.load_agent`` drive): ``all``, ``none``, or a
            number N (the first N repeats of each arm).
    """

    results_dir: str = "results"
    workers: int = bounded(1, min=1)
    batch_size: int = bounded(0, min=0)
    resume: str | None = None
    dry_run: bool = False
    progress: bool = True
    threads: int = bounded(0, min=0)
    allow_changed_code: bool = False
    progress_interval: float = bounded(60.0, above=0)
    loggers: list = field(default_factory=list)
    mlflow_uri: str | None = None
    save_agents: str = "all"


@dataclass
class TopLevelConfig:
    """Schema of the top level of ``conf/config.yaml`` (stored as the primary config
    ``hebbrun_schema``; ``config.yaml`` builds on it).

    Attributes:
        experiment_name: the results folder ``<results_dir>/<experiment_name>``: one plain
            folder name (no ``/``, not ``.`` or ``..``, not hidden, not empty).
        seed: root seed (an integer >= 0); spawns one independent stream per (arm, repeat).
        repeats: repeats (independent seeds) per arm, an integer >= 1.
        objective: what the run returns to a sweeper (Optuna): ``<runs.csv column>:<aggregate>``
            with the aggregate one of mean, median, min, max over the complete runs of all
            arms (``final_laps:mean``); null: the protocol's default (``Protocol.objective``).
            config.yaml records the resolved spec (hebbrun.engine.objective).
        arms: arms compared by the experiment: name -> {agent, modulation, env overrides}.
            Empty: one arm from the top-level agent/modulation/env, named after the agent.
    """

    experiment_name: str = "${protocol.name}"
    seed: int = bounded(0, min=0)
    repeats: int = bounded(10, min=1)
    objective: str | None = None
    arms: dict = field(default_factory=dict)
    env: dict = field(default_factory=dict)
    agent: dict = field(default_factory=dict)
    modulation: dict = field(default_factory=dict)
    protocol: dict = field(default_factory=dict)
    runner: dict = field(default_factory=dict)


#: groups of the top level that are component nodes (not plain values)
GROUPS = ("env", "agent", "modulation", "protocol", "runner")
TOP_LEVEL_FIELDS = tuple(f.name for f in dataclasses.fields(TopLevelConfig))
RUNNER_FIELDS = tuple(f.name for f in dataclasses.fields(RunnerConfig))


def _store_primary_schema() -> None:
    from hydra.core.config_store import ConfigStore

    defaults = {f.name: f.default for f in dataclasses.fields(TopLevelConfig)
                if f.name not in GROUPS and f.default is not dataclasses.MISSING}
    defaults["arms"] = {}
    ConfigStore.instance().store(name="hebbrun_schema", node=defaults)


_store_primary_schema()


#: most (arm, repeat) jobs in one run: each has its own part file and its seed in the
#: manifest, which every heartbeat rewrites, so a run folder of more jobs is unusable
MAX_JOBS = 1_000_000


def control_characters(text: str) -> list[str]:
    """The control characters in ``text`` as escapes (``['\\t']``): a name with one prints
    as something else on a terminal, in a log line or a CSV cell."""
    found = [ch for ch in dict.fromkeys(text)
             if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp")]
    return [repr(ch)[1:-1] for ch in found]


def check_plain_text(name: str, where: str) -> None:
    """Raise ConfigError when ``name`` holds control characters (tab, newline, escape...)."""
    bad = control_characters(name)
    if bad:
        raise ConfigError(f"{where}: {name!r} has a control character ({', '.join(bad)}); "
                          "use letters, digits, '_', '-' or '.'")


def check_folder_name(name: str, where: str = "experiment_name") -> None:
    """Raise ConfigError unless ``name`` is one plain, visible folder name."""
    if not name:
        raise ConfigError(f"{where}: empty (it names the folder results/<{where}>)")
    check_plain_text(name, where)
    if "/" in name or "\\" in name or "\0" in name:
        raise ConfigError(f"{where}: '{name}' is not one plain folder name (no '/')")
    if name in (".", ".."):
        raise ConfigError(f"{where}: '{name}' is not one plain folder name")
    if name.startswith("."):
        raise ConfigError(f"{where}: '{name}' starts with '.' (a hidden folder)")
    if len(name.encode()) > 255:
        raise ConfigError(f"{where}: longer than 255 bytes")


@dataclass
class Experiment:
    """A validated experiment ready to run."""

    name: str
    root_seed: int
    repeats: int
    protocol: Protocol
    arms: list[Arm]
    runner: RunnerConfig
    config: DictConfig
    #: what the run returns to a sweeper (None: the protocol declares no default)
    objective: Objective | None = None

    def jobs(self, arm: Arm) -> list[Job]:
        """All (arm, repeat) jobs of ``arm`` with their seed streams."""
        return [Job(arm=arm, repeat=r, seed=job_seed(self.root_seed, arm.name, r))
                for r in range(self.repeats)]


def job_seed(root_seed: int, arm_name: str, repeat: int) -> np.random.SeedSequence:
    """The independent seed stream of one (arm, repeat) pair."""
    return np.random.SeedSequence(root_seed, spawn_key=(zlib.crc32(arm_name.encode()), repeat))


def merge_component(group: str, top: DictConfig, override: DictConfig | None) -> DictConfig:
    """An arm's ``group`` node: ``override`` merged over the top-level node when it names the
    same component (or none), ``override`` alone when it names another one."""
    if override is None:
        return top
    if "name" in override and override.name != top.get("name"):
        return override
    merged = OmegaConf.merge(OmegaConf.to_container(top), override)
    return merged


def build_arms(cfg: DictConfig, cwd: Path | None = None) -> list[Arm]:
    """Validated arms of a composed config (see the module docstring); each group node's
    ``prepare`` hook loads and checks the files it names (paths resolved against ``cwd``)."""
    cwd = Path.cwd() if cwd is None else Path(cwd)
    specs = cfg.get("arms") or {}
    if not specs:
        specs = {str(cfg.agent.name): {}}
    arms = []
    for index, (name, spec) in enumerate(specs.items()):
        # an arm name is a folder (.parts/<arm>), a file name prefix and a CSV cell
        check_plain_text(str(name), "arms")
        if not str(name) or "/" in str(name) or str(name).startswith("."):
            raise ConfigError(f"arms.{name}: not a plain arm name (it names the folder "
                              ".parts/<arm>: no '/', not empty, not starting with '.')")
        spec = spec or {}
        for key in spec:
            if key not in ARM_KEYS:
                raise ConfigError(f"arms.{name}.{key}: unknown key "
                                  f"(an arm may set {', '.join(ARM_KEYS)})")
        nodes, inputs = {}, {}
        for group in ARM_KEYS:
            node = merge_component(group, cfg[group], spec.get(group))
            where = f"arms.{name}.{group}" if group in spec else group
            nodes[group] = validate_node(group, node, where=where)
            inputs.update(prepare_inputs(group, nodes[group], cwd, where))
        arms.append(Arm(name=str(name), index=index, env=nodes["env"], agent=nodes["agent"],
                        modulation=nodes["modulation"], inputs=inputs))
    return arms


def resolved(cfg: DictConfig) -> DictConfig:
    """``cfg`` with every interpolation resolved (ConfigError naming a key that fails)."""
    try:
        container = OmegaConf.to_container(cfg, resolve=True)
    except OmegaConfBaseException as err:
        key = getattr(err, "full_key", None) or "?"
        raise ConfigError(f"{key}: {str(err).splitlines()[0]}") from None
    container.pop("hydra", None)
    return OmegaConf.create(container)


def build_experiment(cfg: DictConfig, cwd: Path | None = None) -> Experiment:
    """Validate a composed config and build the experiment; raises ConfigError on bad input.

    ``cwd`` is the directory hebbrun was started in (relative input paths resolve there).
    The experiment's ``config`` is the validated top level (defaults filled, resolved).
    """
    registry.load_all()
    top = merge_into_schema(TopLevelConfig, resolved(cfg), "")
    top = resolved(top)  # the schema's default experiment_name is an interpolation
    check_folder_name(str(top.experiment_name))
    runner_node = merge_into_schema(RunnerConfig, top.runner, "runner")
    protocol_cfg = validate_node("protocol", top.protocol)
    protocol = PROTOCOLS[protocol_cfg.name](protocol_cfg)
    objective = resolve_objective(top.get("objective"), protocol)
    arms = build_arms(top, cwd)
    jobs = len(arms) * int(top.repeats)
    if jobs > MAX_JOBS:
        raise ConfigError(f"repeats: {int(top.repeats):,} repeats x {len(arms)} arm(s) = "
                          f"{jobs:,} jobs, more than the {MAX_JOBS:,} a run holds (one part "
                          "file and one manifest seed per job); split it into several runs")
    for arm in arms:
        protocol.check_arm(arm)
    protocol.check_arms(arms)
    arms, repeats = protocol.plan(arms, int(top.repeats))
    runner = RunnerConfig(**OmegaConf.to_container(runner_node))
    with open_dict(top):
        top.runner = OmegaConf.to_container(runner_node)
        top.objective = None if objective is None else str(objective)
    return Experiment(name=str(top.experiment_name), root_seed=int(top.seed),
                      repeats=repeats, protocol=protocol, arms=arms, runner=runner,
                      config=top, objective=objective)
