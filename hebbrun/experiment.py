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
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hebbrun import registry
from hebbrun.config import ConfigError, prepare_inputs, validate_node
from hebbrun.protocols.base import PROTOCOLS, Arm, Job, Protocol

ARM_KEYS = ("agent", "modulation", "env")


@dataclass
class RunnerConfig:
    """Schema of ``conf/runner/default.yaml`` (see the comments there)."""

    results_dir: str = "results"
    workers: int = 1
    batch_size: int = 0
    resume: str | None = None
    dry_run: bool = False
    progress: bool = True
    threads: int = 0


@dataclass
class TopLevelConfig:
    """Schema of the top level of ``conf/config.yaml``."""

    experiment_name: str = "run"
    seed: int = 0
    repeats: int = 1
    arms: dict = field(default_factory=dict)
    env: dict = field(default_factory=dict)
    agent: dict = field(default_factory=dict)
    modulation: dict = field(default_factory=dict)
    protocol: dict = field(default_factory=dict)
    runner: dict = field(default_factory=dict)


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

    def jobs(self, arm: Arm) -> list[Job]:
        """All (arm, repeat) jobs of ``arm`` with their seed streams."""
        return [Job(arm=arm, repeat=r, seed=job_seed(self.root_seed, arm.name, r))
                for r in range(self.repeats)]


def job_seed(root_seed: int, arm_name: str, repeat: int) -> np.random.SeedSequence:
    """The independent seed stream of one (arm, repeat) pair."""
    return np.random.SeedSequence(root_seed, spawn_key=(zlib.crc32(arm_name.encode()), repeat))


def _merge_component(group: str, top: DictConfig, override: DictConfig | None) -> DictConfig:
    if override is None:
        return top
    if "name" in override and override.name != top.get("name"):
        return override
    merged = OmegaConf.merge(OmegaConf.to_container(top), override)
    return merged


def _check_keys(node: DictConfig, schema: type, where: str) -> None:
    allowed = {f.name for f in dataclasses.fields(schema)} | {"hydra"}
    for key in node:
        if key not in allowed:
            accepted = ", ".join(sorted(allowed - {"hydra"}))
            raise ConfigError(f"{where}{key}: unknown key (accepts: {accepted})")


def build_arms(cfg: DictConfig, cwd: Path | None = None) -> list[Arm]:
    """Validated arms of a composed config (see the module docstring); each group node's
    ``prepare`` hook loads and checks the files it names (paths resolved against ``cwd``)."""
    cwd = Path.cwd() if cwd is None else Path(cwd)
    specs = cfg.get("arms") or {}
    if not specs:
        specs = {str(cfg.agent.name): {}}
    arms = []
    for index, (name, spec) in enumerate(specs.items()):
        spec = spec or {}
        for key in spec:
            if key not in ARM_KEYS:
                raise ConfigError(f"arms.{name}.{key}: unknown key "
                                  f"(an arm may set {', '.join(ARM_KEYS)})")
        nodes, inputs = {}, {}
        for group in ARM_KEYS:
            node = _merge_component(group, cfg[group], spec.get(group))
            where = f"arms.{name}.{group}" if group in spec else group
            nodes[group] = validate_node(group, node, where=where)
            inputs.update(prepare_inputs(group, nodes[group], cwd, where))
        arms.append(Arm(name=str(name), index=index, env=nodes["env"], agent=nodes["agent"],
                        modulation=nodes["modulation"], inputs=inputs))
    return arms


def build_experiment(cfg: DictConfig, cwd: Path | None = None) -> Experiment:
    """Validate a composed config and build the experiment; raises ConfigError on bad input.

    ``cwd`` is the directory hebbrun was started in (relative input paths resolve there)."""
    registry.load_all()
    _check_keys(cfg, TopLevelConfig, "")
    runner_node = OmegaConf.merge(OmegaConf.structured(RunnerConfig), cfg.get("runner") or {})
    if runner_node.workers < 1:
        raise ConfigError(f"runner.workers: must be >= 1, got {runner_node.workers}")
    if runner_node.batch_size < 0:
        raise ConfigError(f"runner.batch_size: must be >= 0, got {runner_node.batch_size}")
    if int(cfg.repeats) < 1:
        raise ConfigError(f"repeats: must be >= 1, got {cfg.repeats}")
    protocol_cfg = validate_node("protocol", cfg.protocol)
    protocol = PROTOCOLS[protocol_cfg.name](protocol_cfg)
    arms = build_arms(cfg, cwd)
    for arm in arms:
        protocol.check_arm(arm)
    protocol.check_arms(arms)
    runner = RunnerConfig(**OmegaConf.to_container(runner_node))
    return Experiment(name=str(cfg.experiment_name), root_seed=int(cfg.seed),
                      repeats=int(cfg.repeats), protocol=protocol, arms=arms, runner=runner,
                      config=cfg)
