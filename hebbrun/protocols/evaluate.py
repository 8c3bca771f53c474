"""``evaluate``: drive the saved agents of a finished run with learning off, on any env/track.

``hebbrun protocol=evaluate protocol.agents=results/crash_count/<run id> env.track=oval``
loads every saved repeat of the trained run (``artifacts/<arm>_r<repeat>_agent.*``, recorded
in its manifest) into the agent its config describes and drives it on this experiment's env:
the generalisation test (trained on one track, driven on another). ``protocol.agents`` is a
run folder or an experiment folder (``results/versus_car``: its newest complete run).

The experiment's arms say *where* to evaluate: each saved agent drives the env it was trained
on with the keys ``protocol.env_keys`` taken from the arm's env (default: the keys the env
declares as its variant, ``EnvDeclaration.variant_keys``: ``track`` on the car, ``theta0`` and
``phi0`` on the pendulum), so ``env.track=oval`` moves every agent to the oval
and keeps its own controls, sensors and physics; ``protocol.env_keys=[track,controls]
env.controls=1`` also imposes the controls. When the arm's env is another env altogether, it
is used as it is. The arms' agent and modulation nodes are not used (each saved agent is
rebuilt from the trained run's config); without ``arms`` the experiment's one arm is named
after the top-level agent as always, so name the arms by where they drive
(``+arms.oval.env.track=oval``, as versus_generalise does). Each repeat evaluates every saved
agent once, with its own seed stream (output noise of the Hebbian agents, start noise of the
pendulum):

- an env with a tick simulation (capability ``tick_sim``: the car track): one episode of
  ``ticks`` ticks from the start pose, learning off (as the evaluation phase of train_eval):
  laps, crashes and blocked ticks;
- an env that ends its episodes itself (``episodic``: the double pendulum, cart-pole, a
  plugin's gymnasium env): ``episodes`` episodes of the agent's deterministic policy on its
  vector env: the mean return and the share that lasted the whole horizon (balanced).

``episodes.csv`` has one row per saved agent (``trained_arm``, ``trained_repeat``; the
column ``trained_env`` names the track or start pair it was trained on), ``runs.csv`` one per
(arm, repeat) with the means over the saved agents. The run records the trained run's
config and every agent file (path, sha256) as inputs, so a resume cannot mix them. An agent
that does not fit the env (other observation or action sizes, a modulation or agent that
cannot run there) is refused with one line before anything runs.

A run folder is data, whoever wrote it: every file its manifest names must lie inside it
(:func:`inside_run`: no absolute path, no ``..``, no symlink out), and every saved agent is
loaded into a one-seed learner of its trained config before the evaluate run creates its
folder (:func:`check_saved_agents`; :meth:`hebbrun.agents.base.Learner.load` never unpickles
and refuses other keys, shapes or dtypes and NaN or inf), so a damaged or planted file is one
line naming it, never a traceback inside the run nor a NaN averaged into the results.
"""

from __future__ import annotations

import hashlib
import time
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf, open_dict

from hebbrun.agents.base import learner_class
from hebbrun.core.config import ConfigError, bounded
from hebbrun.core.declarations import EPISODIC, TICK_SIM, EnvDeclaration, env_declaration
from hebbrun.core.rng import BatchRNG, keys_from_seeds
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.engine.results import RepeatResult
from hebbrun.protocols.base import (
    FRACTION,
    Arm,
    Job,
    ProgressFactory,
    Protocol,
    ReportContract,
    columns,
    nonnegative,
    register_protocol,
)
from hebbrun.protocols.drivers import evaluate_episodes, vector_env


@dataclass
class EvaluateConfig:
    """Schema of ``conf/protocol/evaluate.yaml``."""

    name: str = "evaluate"
    #: the trained run: its folder, or an experiment folder (its newest complete run);
    #: relative paths resolve against the directory hebbrun was started in
    agents: str | None = None
    #: only these arms of the trained run (empty: every arm with saved agents)
    arms: list[str] = field(default_factory=list)
    #: car track: ticks each saved agent drives (learning off, one episode)
    ticks: int = bounded(10_000, min=1)
    #: double pendulum: deterministic episodes per saved agent
    episodes: int = bounded(100, min=1)
    #: env keys the arms' env sets for the saved agents (the rest is the env each was trained
    #: on); null: the keys the env declares as its variant (track on the car, theta0 and phi0
    #: on the pendulum; none on cart-pole)
    env_keys: list[str] | None = None

    @staticmethod
    def prepare(node: Any, cwd: Any, where: str) -> dict[str, dict[str, str]]:
        """Resolve ``agents`` to a complete run folder (absolute), check that every saved
        agent it records exists with its recorded sha256, and return the records of its
        config and agent files (``<where>.agents.config``, ``<where>.agents.<arm>.r<n>``)."""
        run_dir = resolve_run(node.agents, Path(cwd), f"{where}.agents")
        node.agents = str(run_dir)
        manifest = _manifest(run_dir, f"{where}.agents")
        agents = manifest.get("agents") or {}
        chosen = list(node.arms) or list(agents)
        unknown = [arm for arm in chosen if arm not in agents]
        if unknown:
            raise ConfigError(f"{where}.arms: no saved agents of arm {', '.join(unknown)} in "
                              f"{run_dir} (saved: {', '.join(agents) or 'none'})")
        config = inside_run(run_dir, "config.yaml", f"{where}.agents")
        records = {f"{where}.agents.config": _record(config, str(config))}
        for arm in chosen:
            for repeat, saved in _saved_entries(agents[arm], run_dir, f"{where}.agents"):
                path = inside_run(run_dir, saved["file"], f"{where}.agents")
                record = _record(path, saved["file"], f"{where}.agents")
                if record["sha256"] != saved["sha256"]:
                    raise ConfigError(f"{where}.agents: {path} changed since the run saved it "
                                      f"(sha256 {saved['sha256'][:12]} -> "
                                      f"{record['sha256'][:12]})")
                records[f"{where}.agents.{arm}.r{int(repeat)}"] = record
        return records


def _saved_entries(entries: Any, run_dir: Path, where: str) -> list[tuple[int, dict]]:
    """A manifest's saved agents of one arm as (repeat, {"file", "sha256"}), sorted by repeat;
    ConfigError for an entry that is not one."""
    if not isinstance(entries, dict):
        raise ConfigError(f"{where}: {run_dir}/manifest.json: the saved agents of an arm are "
                          "not a mapping of repeat -> file")
    out = []
    for repeat, saved in entries.items():
        if not str(repeat).isdigit() or not isinstance(saved, dict) \
                or not isinstance(saved.get("file"), str) \
                or not isinstance(saved.get("sha256"), str):
            raise ConfigError(f"{where}: {run_dir}/manifest.json: saved agent {repeat!r} is not "
                              "a repeat number with a file and a sha256")
        out.append((int(repeat), saved))
    return sorted(out, key=lambda item: item[0])


def inside_run(run_dir: Path, name: Any, where: str = "protocol.agents") -> Path:
    """The file a manifest names (``artifacts/raahn_r0_agent.npz``), resolved inside
    ``run_dir``: a relative path without ``..`` whose real location (symlinks followed)
    lies in the run folder. Anything else is refused: files in a run folder are data, and a
    run folder never makes hebbrun read a file elsewhere.

    Raises:
        ConfigError: an absolute path, a ``..``, a symlink out of the run folder.
    """
    text = str(name)
    relative = Path(text)
    if not text or relative.is_absolute() or ".." in relative.parts or "\x00" in text:
        raise ConfigError(f"{where}: {run_dir}/manifest.json names {text!r}, not a file inside "
                          "the run folder (a relative path without '..')")
    root = run_dir.resolve()
    path = (root / relative).resolve()
    if not path.is_relative_to(root):
        raise ConfigError(f"{where}: {root / relative} leads out of the run folder (to "
                          f"{path}); a run folder's files stay inside it")
    return path


def _record(path: Path, spec: str, where: str = "protocol.agents") -> dict[str, str]:
    try:
        data = path.read_bytes()
    except OSError as err:
        raise ConfigError(f"{where}: {path}: {err.strerror or err}") from None
    return {"spec": spec, "path": str(path), "sha256": hashlib.sha256(data).hexdigest()}


def _manifest(run_dir: Path, where: str) -> dict[str, Any]:
    import json

    try:
        manifest = json.loads((run_dir / "manifest.json").read_text())
    except (OSError, ValueError) as err:
        raise ConfigError(f"{where}: {run_dir}: unreadable manifest.json "
                          f"({str(err).splitlines()[0]})") from None
    if manifest.get("status") != "complete":
        raise ConfigError(f"{where}: {run_dir} is not complete (status "
                          f"'{manifest.get('status')}'); evaluate a finished run")
    if not manifest.get("agents"):
        raise ConfigError(f"{where}: {run_dir} saved no agents (a run made before hebbrun "
                          "saved final learner states, or a protocol that trains none)")
    return manifest


def resolve_run(spec: Any, cwd: Path, where: str = "protocol.agents") -> Path:
    """The run folder ``spec`` names: a run folder itself, or the newest complete run of an
    experiment folder (run ids start with their UTC start time, so they sort by age).

    Raises:
        ConfigError: missing, not a folder, or no complete run in it.
    """
    import json

    if spec is None or not str(spec):
        raise ConfigError(f"{where}: missing: the run whose saved agents to evaluate "
                          "(protocol.agents=results/<experiment>/<run id>, or "
                          "results/<experiment> for its newest complete run)")
    path = Path(str(spec)).expanduser()
    path = (path if path.is_absolute() else cwd / path).resolve()
    if not path.is_dir():
        raise ConfigError(f"{where}: {path} is not a folder")
    if (path / "manifest.json").is_file():
        return path
    for run_dir in sorted((p for p in path.iterdir() if p.is_dir()), reverse=True):
        try:
            manifest = json.loads((run_dir / "manifest.json").read_text())
        except (OSError, ValueError):
            continue
        if manifest.get("status") == "complete" and manifest.get("agents"):
            return run_dir
    raise ConfigError(f"{where}: {path} holds no complete run with saved agents (run the "
                      "training experiment first, or name a run folder)")


# --------------------------------------------------------------------------- evaluators


@dataclass(frozen=True)
class Evaluator:
    """How saved agents are driven on a kind of env, chosen by what the env declares:
    ``run(cfg, arm, saved, seeds, progress)`` returns one metric row per saved agent;
    ``budget(cfg, env)`` is the ticks per agent (``env`` its EnvDeclaration)."""

    kind: str
    run: Callable[..., list[dict[str, Any]]]
    budget: Callable[[Any, EnvDeclaration], int]


def _run_ticks(cfg: Any, arm: Arm, saved: list[tuple[int, Path]], seeds: list,
               progress: ProgressFactory) -> list[dict[str, Any]]:
    """A tick simulation (the car track): one episode of ``ticks`` ticks from the start
    pose, learning off (as the evaluation phase of train_eval)."""
    from hebbrun.protocols.car_session import CarSession

    jobs = [Job(arm=arm, repeat=repeat, seed=seed) for (repeat, _), seed in zip(saved, seeds)]
    session = CarSession(arm, jobs, BatchRNG(keys_from_seeds(seeds)))
    for index, (_, path) in enumerate(saved):
        session.learner.load(index, path)
    learning = np.zeros(len(saved), dtype=bool)
    for _ in progress(range(int(cfg.ticks)), desc=f"{arm.name} ticks", unit="tick"):
        session.tick(learning)
    rows = session.episode_rows(np.arange(len(saved)))
    return [{"steps": row["ticks"], "laps": row["laps"], "crashes": row["crashes"],
             "blocked_ticks": row["blocked_ticks"]} for row in rows]


def _run_episodes(cfg: Any, arm: Arm, saved: list[tuple[int, Path]], seeds: list,
                  progress: ProgressFactory) -> list[dict[str, Any]]:
    """An episodic env: ``episodes`` episodes of each agent's deterministic policy, on a
    vector env seeded from the agent's own stream."""
    env = env_declaration(arm.env)
    learner = build_learner(arm.agent, arm.modulation, env, len(saved),
                            BatchRNG(keys_from_seeds(seeds)))
    rows = []
    for index, ((_, path), seed) in enumerate(zip(saved, seeds)):
        learner.load(index, path)
        result = evaluate_episodes(learner.policy(index, deterministic=True),
                                   vector_env(env, int(cfg.episodes)), seed=seed)
        rows.append({"steps": int(result["length"].sum()), "episodes": int(cfg.episodes),
                     "balanced_share": float(result["balanced"].mean()),
                     "mean_return": float(result["return"].mean())})
    return rows


TICKS = Evaluator("a tick simulation (capability tick_sim)", _run_ticks,
                  lambda cfg, env: int(cfg.ticks))
EPISODES = Evaluator("episodes it ends itself on a vector env (capability episodic)",
                     _run_episodes, lambda cfg, env: int(cfg.episodes) * int(env.horizon or 0))


def evaluator_for(env: EnvDeclaration, where: str = "env") -> Evaluator:
    """The evaluator of what ``env`` declares; ConfigError (one line) when it declares
    neither a tick simulation nor episodes on a vector env."""
    if TICK_SIM in env.capabilities and env.make_sim is not None:
        return TICKS
    if EPISODIC in env.capabilities and env.make_vector_env is not None:
        return EPISODES
    raise ConfigError(f"{where}.name: evaluate drives saved agents on an env with "
                      f"{TICKS.kind} or {EPISODES.kind}; env '{env.name}' declares "
                      f"{', '.join(sorted(env.capabilities)) or 'no capabilities'}")


# --------------------------------------------------------------------------- the protocol


@dataclass
class SavedArm:
    """One arm of the trained run: its resolved configs and saved agents (repeat, file)."""

    name: str
    env: Any
    agent: Any
    modulation: Any
    agents: list[tuple[int, Path]]


@register_protocol
class EvaluateProtocol(Protocol):
    name = "evaluate"
    config_class = EvaluateConfig
    contract = ReportContract(
        episodes=columns("trained_arm", "trained_repeat", "agent", "trained_env", "env",
                         "steps", "laps", "crashes", "blocked_ticks", "episodes",
                         "balanced_share", "mean_return", trained_arm=str, trained_repeat=int,
                         agent=str, trained_env=str, env=str, steps=int, crashes=int,
                         blocked_ticks=int, episodes=int),
        runs=columns("agents", "mean_laps", "mean_crashes", "mean_balanced_share", agents=int),
        headline=("mean_laps", "mean_crashes", "mean_balanced_share"),
        objective="mean_laps:mean",
        # mean_return is left unbounded: a plugin env's rewards may be negative
        ranges={**nonnegative("laps", "mean_laps", "mean_crashes"),
                "balanced_share": FRACTION, "mean_balanced_share": FRACTION})
    report = "hebbrun.protocols.reports.evaluate:EVALUATE"

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self._saved: list[SavedArm] | None = None

    # ------------------------------------------------------------------ inputs and checks

    def check_arm(self, arm: Arm) -> None:
        where = f"arms.{arm.name}.env"
        evaluator_for(env_declaration(arm.env, where), where)

    def check_arms(self, arms: list[Arm]) -> None:
        """Prepare the inputs (EvaluateConfig.prepare, against the process's working
        directory: the directory hebbrun was started in; the experiment runs the prepare
        hooks of the arm groups only), record them in every arm (the manifest's inputs: a
        resume whose ``protocol.agents`` resolves to another run or file content is
        refused), and refuse a saved agent that does not fit an arm's env."""
        with open_dict(self.cfg):
            records = EvaluateConfig.prepare(self.cfg, Path.cwd(), "protocol")
        for arm in arms:
            arm.inputs.update(records)
        saved = self.saved_arms()
        for arm in arms:
            env_declaration(arm.env, f"arms.{arm.name}.env")
            for trained in saved:
                _check_fit(trained, arm, driven_env(self.cfg, trained.env, arm.env))
        for trained in saved:
            check_saved_agents(trained)

    def saved_arms(self) -> list[SavedArm]:
        """The trained run's arms with saved agents (``protocol.arms`` only, when given)."""
        if self._saved is not None:
            return self._saved
        from hebbrun.engine.experiment import build_arms

        run_dir = Path(str(self.cfg.agents))
        manifest = _manifest(run_dir, "protocol.agents")
        config = OmegaConf.load(run_dir / "config.yaml")
        chosen = list(self.cfg.arms) or list(manifest["agents"])
        try:
            arms = build_arms(config, Path(manifest.get("cwd") or run_dir))
        except ConfigError as err:
            raise ConfigError(f"protocol.agents: {run_dir}/config.yaml no longer builds: "
                              f"{err}") from None
        self._saved = [
            SavedArm(arm.name, arm.env, arm.agent, arm.modulation,
                     [(repeat, inside_run(run_dir, entry["file"])) for repeat, entry in
                      _saved_entries(manifest["agents"][arm.name], run_dir, "protocol.agents")])
            for arm in arms if arm.name in chosen]
        return self._saved

    def budget(self, arm: Arm) -> int:
        evaluator = evaluator_for(env_declaration(arm.env))
        return sum(evaluator.budget(self.cfg, env_declaration(
            driven_env(self.cfg, saved.env, arm.env))) * len(saved.agents)
            for saved in self.saved_arms())

    # ------------------------------------------------------------------ run

    def run(self, arm: Arm, jobs: list[Job], progress: ProgressFactory) -> Iterator[RepeatResult]:
        evaluator = evaluator_for(env_declaration(arm.env))
        for job in jobs:
            started = time.perf_counter()
            rows: list[dict[str, Any]] = []
            for trained in self.saved_arms():
                env = driven_env(self.cfg, trained.env, arm.env)
                _check_fit(trained, arm, env)
                _check_files(trained, arm)
                driven = Arm(name=trained.name, index=arm.index, env=env,
                             agent=trained.agent, modulation=trained.modulation)
                seeds = [_agent_seed(job.seed, trained.name, repeat)
                         for repeat, _ in trained.agents]
                results = evaluator.run(self.cfg, driven, trained.agents, seeds, progress)
                trained_on = env_declaration(trained.env).label or str(trained.env.name)
                label = env_declaration(env).label or str(env.name)
                for (repeat, _), result in zip(trained.agents, results, strict=True):
                    rows.append({"trained_arm": trained.name, "trained_repeat": repeat,
                                 "agent": str(trained.agent.name), "trained_env": trained_on,
                                 "env": label, **result})
            wall = time.perf_counter() - started
            yield RepeatResult(
                repeat=job.repeat, episodes=rows,
                run={"status": "complete", "agents": len(rows),
                     "mean_laps": _mean(rows, "laps"), "mean_crashes": _mean(rows, "crashes"),
                     "mean_balanced_share": _mean(rows, "balanced_share")},
                timing=[{"stage": "total", "wall_time_s": wall,
                         "steps": int(sum(row["steps"] for row in rows))}],
                message=f"{arm.name} r{job.repeat}: {len(rows)} saved agents evaluated")


def driven_env(cfg: Any, trained_env: Any, arm_env: Any) -> Any:
    """The env a saved agent is evaluated on: its training env with the ``env_keys`` of the
    arm's env (the arm's env as it is when it is another env)."""
    if str(trained_env.name) != str(arm_env.name):
        return arm_env
    keys = (cfg.env_keys if cfg.env_keys is not None
            else env_declaration(arm_env).variant_keys)
    env = OmegaConf.create(OmegaConf.to_container(trained_env, resolve=True))
    for key in keys:
        if key not in arm_env:
            raise ConfigError(f"protocol.env_keys: env '{arm_env.name}' has no key '{key}'")
        env[key] = arm_env[key]
    return env


def _mean(rows: list[dict[str, Any]], key: str) -> float | None:
    values = [row[key] for row in rows if row.get(key) is not None]
    return float(np.mean(values)) if values else None


def _agent_seed(seed: np.random.SeedSequence, arm: str, repeat: int) -> np.random.SeedSequence:
    """The evaluation stream of one saved agent: a child of the job's seed."""
    return np.random.SeedSequence(seed.entropy,
                                  spawn_key=(*seed.spawn_key, zlib.crc32(arm.encode()), repeat))


def _check_fit(trained: SavedArm, arm: Arm, env: Any) -> None:
    """ConfigError (one line) when the saved agents of ``trained`` cannot drive ``arm``.

    Where the learner's declaration leaves a size open (``None``: PPO's networks, the
    cart-pole/pendulum car structure's input layer), its saved state was built for the sizes
    of the env it was trained on, so the target env must have the same; sizes it declares
    and the modulation are checked by the pairing check on the target env.
    """
    source, target = env_declaration(trained.env), env_declaration(env)
    spec = learner_class(trained.agent).declaration(trained.agent, source)
    where = f"protocol.agents: saved arm '{trained.name}'"
    trained_on = f"was trained on env '{source.name}' with"
    problem = None
    if source.action != target.action or (spec.action_dims is None
                                          and source.action_dim != target.action_dim):
        problem = (f"{trained_on} {source.describe_actions()}; arms.{arm.name}.env "
                   f"'{target.name}' takes {target.describe_actions()}")
    elif spec.observation_dims is None and source.observation_dim != target.observation_dim:
        problem = (f"{trained_on} {source.observation_dim} observations; arms.{arm.name}.env "
                   f"'{target.name}' gives {target.observation_dim}")
    if problem:
        raise ConfigError(f"{where} {problem}")
    try:
        check_pairing(trained.agent, trained.modulation, target)
    except ConfigError as err:
        raise ConfigError(f"{where} cannot drive arms.{arm.name}.env: {err}") from None


def check_saved_agents(trained: SavedArm) -> None:
    """Load every saved agent of ``trained`` into a one-seed learner of its trained config
    (:meth:`~hebbrun.agents.base.Learner.load`: never unpickled; keys, shapes, dtypes and
    finiteness checked), before the evaluate run creates its folder.

    Raises:
        ConfigError: one line naming the first file that is not a saved agent of this arm.
    """
    env = env_declaration(trained.env)
    rng = BatchRNG(keys_from_seeds([np.random.SeedSequence(0)]))
    if env.statics and env.make_sim is not None:  # the statics a modulation is built with
        sim = env.make_sim(1, rng.keys)
        env = env.with_data(**{name: getattr(sim, name) for name in env.statics})
    learner = build_learner(trained.agent, trained.modulation, env, 1, rng)
    for _, path in trained.agents:
        try:
            learner.load(0, path)
        except ConfigError as err:
            raise ConfigError(f"protocol.agents: {err}") from None


def _check_files(trained: SavedArm, arm: Arm) -> None:
    """The agent files are the recorded inputs (same path and content)."""
    for repeat, path in trained.agents:
        record = arm.inputs.get(f"protocol.agents.{trained.name}.r{repeat}")
        if record is None or record["path"] != str(path):
            raise ConfigError(f"protocol.agents: {path} is not an input of the run")
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if digest != record["sha256"]:
            raise ConfigError(f"protocol.agents: {path} changed since the run started")
