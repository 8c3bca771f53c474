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
(``+arms.oval.env.track=oval``, as versus_generalise does).

What the run compares is never a mix of trained arms: the runner runs one arm per (trained
arm, place), named ``<trained arm>@<place>`` (``raahn@oval``: the agents raahn trained,
driven where the arm ``oval`` says), with the trained agent, its modulation and the env it is
driven on as that arm's configs. Its repeats are the trained run's saved repeats: repeat r
drives the agent repeat r saved, once, with its own seed stream (output noise of the Hebbian
agents, start noise of the pendulum), so each saved agent is one draw of its trained arm and
the summary of an arm is over the saved agents of one trained arm (n = saved agents).
``repeats`` is the most saved agents of each trained arm to drive (the first N; all of them
when the run saved fewer, as with the default 10 on a 5-repeat run). A second drive of the
same agent is not another draw of the trained arm, so evaluate offers none. The drive:

- an env with a tick simulation (capability ``tick_sim``: the car track): one episode of
  ``ticks`` ticks from the start pose, learning off (as the evaluation phase of train_eval):
  laps, crashes and blocked ticks;
- an env that ends its episodes itself (``episodic``: the double pendulum, cart-pole, a
  plugin's gymnasium env): ``episodes`` episodes of the agent's deterministic policy on its
  vector env: the mean return and the share that lasted the whole horizon (balanced).

``runs.csv`` has one row per (arm, repeat): the place (``place``), the saved agent
(``trained_arm``, ``trained_repeat``, ``trained_root_seed``; ``agent`` and
``trained_env``: the track or start pair it was trained on; ``env``: where it drove) and the
drive's metrics; ``episodes.csv`` the drive's metrics (one row). The metric columns are those
of the drives the run makes: a run on the car has no pendulum columns and the reverse. The run
records the trained run's config and every agent file (path, sha256) as inputs, so a resume
cannot mix them. An agent that does not fit the env (other observation or action sizes, a
modulation or agent that cannot run there) is refused with one line before anything runs.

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
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf, open_dict

from hebbrun.agents.base import learner_class
from hebbrun.core.config import ConfigError, bounded
from hebbrun.core.declarations import (
    EPISODIC,
    TICK_SIM,
    EnvDeclaration,
    env_declaration,
    widest_return_range,
)
from hebbrun.core.rng import BatchRNG, keys_from_seeds
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.engine.results import RepeatResult
from hebbrun.protocols.base import (
    FRACTION,
    Arm,
    Job,
    ProgressFactory,
    Protocol,
    Range,
    ReportContract,
    ShareRule,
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
    #: car track: drive each saved agent's frozen policy (``Learner.frozen_policy``: learning
    #: and every exploration or output noise off, PPO's and SAC's mean action, the Hebbian
    #: output without its noise), as the car protocols' frozen-policy evaluation does; false:
    #: the agent as trained with learning off (the Hebbian agents keep their output noise).
    #: Episodic envs always drive the deterministic policy.
    frozen: bool = False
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
    ``run(cfg, arm, jobs, paths, progress)`` returns one metric row per job (the agent file
    of each, driven with the job's seed stream);
    ``budget(cfg, env)`` is the ticks per agent (``env`` its EnvDeclaration)."""

    kind: str
    run: Callable[..., list[dict[str, Any]]]
    budget: Callable[[Any, EnvDeclaration], int]


def _run_ticks(cfg: Any, arm: Arm, jobs: list[Job], paths: list[Path],
               progress: ProgressFactory) -> list[dict[str, Any]]:
    """A tick simulation (the car track): one episode of ``ticks`` ticks from the start
    pose, learning off (as the evaluation phase of train_eval); with ``frozen`` the saved
    agents' frozen policies drive instead, on a simulator of their own."""
    from hebbrun.protocols.car_session import CarSession
    from hebbrun.protocols.frozen_eval import FrozenEvaluator

    rng = Protocol.batch_rng(jobs)
    session = CarSession(arm, jobs, rng)
    for index, path in enumerate(paths):
        session.learner.load(index, path)
    if cfg.frozen:  # one frozen-policy drive of every saved agent, from the start pose
        frozen = FrozenEvaluator(env_declaration(arm.env).make_sim, session.learner, rng.keys,
                                 eval_every=1, eval_ticks=int(cfg.ticks))
        frozen.drive(np.ones(len(paths), dtype=bool), np.zeros(len(paths), dtype=np.int64),
                     lambda ticks: progress(ticks, desc=f"{arm.name} frozen ticks",
                                            unit="tick"))
        return [{"steps": int(cfg.ticks), "laps": row["laps"], "crashes": row["crashes"],
                 "blocked_ticks": int(round(row["blocked_share"] * int(cfg.ticks)))}
                for (row,) in frozen.rows]
    learning = np.zeros(len(paths), dtype=bool)
    for _ in progress(range(int(cfg.ticks)), desc=f"{arm.name} ticks", unit="tick"):
        session.tick(learning)
    rows = session.episode_rows(np.arange(len(paths)))
    return [{"steps": row["ticks"], "laps": row["laps"], "crashes": row["crashes"],
             "blocked_ticks": row["blocked_ticks"]} for row in rows]


def _run_episodes(cfg: Any, arm: Arm, jobs: list[Job], paths: list[Path],
                  progress: ProgressFactory) -> list[dict[str, Any]]:
    """An episodic env: ``episodes`` episodes of each agent's deterministic policy, on a
    vector env seeded from the job's own stream."""
    env = env_declaration(arm.env)
    learner = build_learner(arm.agent, arm.modulation, env, len(paths), Protocol.batch_rng(jobs))
    rows = []
    for index, (path, job) in enumerate(progress(list(zip(paths, jobs)),
                                                 desc=f"{arm.name} agents", unit="agent")):
        learner.load(index, path)
        result = evaluate_episodes(learner.policy(index, deterministic=True),
                                   vector_env(env, int(cfg.episodes)), seed=job.seed)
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
    """One arm of the trained run: its resolved configs, saved agents (repeat, file) and the
    trained run's root seed."""

    name: str
    env: Any
    agent: Any
    modulation: Any
    agents: list[tuple[int, Path]]
    root_seed: int = 0


#: separates the trained arm from the place in the name of an arm the run compares
PLACE_SEPARATOR = "@"
#: runs.csv columns that say which saved agent drove where
#: (the trained run's id is in the manifest's inputs, not here: a CSV holds no run id, so the
#: same agents driven again give the same bytes whatever folder they were trained in)
IDENTITY = columns("place", "trained_arm", "trained_repeat", "trained_root_seed", "agent",
                   "trained_env", "env", place=str, trained_arm=str, trained_repeat=int,
                   trained_root_seed=int, agent=str, trained_env=str, env=str)
#: the metrics of a drive, by the evaluator that makes it
METRICS = {
    "ticks": columns("steps", "laps", "crashes", "blocked_ticks", steps=int, crashes=int,
                     blocked_ticks=int),
    "episodes": columns("steps", "episodes", "balanced_share", "mean_return", steps=int,
                        episodes=int),
}
STUCK = ShareRule.stuck_below("laps", "stuck_laps", "fewer than {threshold:g} lap(s) in the "
                              "drive (the car stopped moving forward around the track)")
FAILED = ShareRule.failed_unless("balanced_share", "balanced_share", "no evaluation episode "
                                 "lasted the whole horizon")


def evaluate_contract(kinds: tuple[str, ...] = ("ticks", "episodes"),
                      returns: Range = (None, None)) -> ReportContract:
    """The contract of an evaluate run whose drives are of ``kinds`` (``ticks``, ``episodes``):
    only their metric columns, their headline and share rules; ``returns`` is the range of an
    episode's return on the envs driven (horizon x highest step reward, where declared)."""
    metrics: dict[str, type] = {}
    for kind in kinds:
        metrics.update(METRICS[kind])
    car, episodic = "ticks" in kinds, "episodes" in kinds
    ranges: dict[str, Range] = {}
    if car:
        ranges.update(nonnegative("laps"))
    if episodic:
        ranges.update({"balanced_share": FRACTION, "mean_return": tuple(returns)})
    return ReportContract(
        episodes=metrics, runs={**IDENTITY, **metrics},
        headline=(("laps", "crashes") if car else ()) + (
            ("balanced_share", "mean_return") if episodic else ()),
        objective="laps:mean" if car else "balanced_share:mean",
        rules=((STUCK,) if car else ()) + ((FAILED,) if episodic else ()), ranges=ranges)


@register_protocol
class EvaluateProtocol(Protocol):
    name = "evaluate"
    config_class = EvaluateConfig
    #: every column an evaluate run can write; a run records the part its drives fill
    #: (:func:`evaluate_contract`), a return unbounded (a plugin env's rewards may be negative)
    contract = evaluate_contract()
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
                driven = driven_env(self.cfg, trained.env, arm.env)
                _check_fit(trained, arm, driven)
                if (self.cfg.frozen and evaluator_for(env_declaration(driven)) is TICKS
                        and not learner_class(trained.agent).has_frozen_policy):
                    raise ConfigError(f"protocol.frozen: agent '{trained.agent.name}' of the "
                                      f"trained arm '{trained.name}' has no frozen policy "
                                      "(Learner.frozen_policy); set protocol.frozen=false")
        for trained in saved:
            check_saved_agents(trained)

    def plan(self, arms: list[Arm], repeats: int) -> tuple[list[Arm], int]:
        """One arm per (place, trained arm), ``<trained arm>@<place>``, with the trained
        agent, its modulation and the env it drives on; its repeats are the first
        ``repeats`` saved repeats of the trained arm (all of them when it saved fewer). Also
        records this run's contract: the columns of the drives it makes."""
        saved = self.saved_arms()
        counts = {trained.name: [r for r, _ in trained.agents] for trained in saved}
        for name, saved_repeats in counts.items():
            if saved_repeats != list(range(len(saved_repeats))):
                raise ConfigError(f"protocol.agents: arm '{name}' of {self.cfg.agents} saved "
                                  f"repeats {saved_repeats}, not 0-{len(saved_repeats) - 1}; "
                                  "evaluate drives the saved repeats 0, 1, ... of each arm")
        if len({len(r) for r in counts.values()}) > 1:
            raise ConfigError(f"protocol.agents: the arms of {self.cfg.agents} saved different "
                              "numbers of agents (" + ", ".join(
                                  f"{name} {len(r)}" for name, r in counts.items())
                              + "); choose arms that saved as many (protocol.arms=[...])")
        driven = min(int(repeats), len(next(iter(counts.values()))))
        planned = []
        for place in arms:
            for trained in saved:
                planned.append(Arm(name=f"{trained.name}{PLACE_SEPARATOR}{place.name}",
                                   index=len(planned),
                                   env=driven_env(self.cfg, trained.env, place.env),
                                   agent=trained.agent, modulation=trained.modulation,
                                   inputs=dict(place.inputs)))
        names = [arm.name for arm in planned]
        if len(set(names)) < len(names):
            raise ConfigError("arms: the names <trained arm>@<arm> of this run repeat ("
                              + ", ".join(sorted({n for n in names if names.count(n) > 1}))
                              + "); rename the arms")
        envs = [env_declaration(arm.env) for arm in planned]
        kinds = tuple(kind for kind, evaluator in (("ticks", TICKS), ("episodes", EPISODES))
                      if any(evaluator_for(env) is evaluator for env in envs))
        self.contract = evaluate_contract(kinds, widest_return_range(
            env for env in envs if evaluator_for(env) is EPISODES))
        return planned, driven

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
        root_seed = int(config.get("seed") or 0)
        self._saved = [
            SavedArm(arm.name, arm.env, arm.agent, arm.modulation,
                     [(repeat, inside_run(run_dir, entry["file"])) for repeat, entry in
                      _saved_entries(manifest["agents"][arm.name], run_dir, "protocol.agents")],
                     root_seed)
            for arm in arms if arm.name in chosen]
        return self._saved

    def placed(self, arm: Arm) -> tuple[SavedArm, str]:
        """The trained arm and the place of an arm of this run (``raahn@oval``)."""
        for trained in self.saved_arms():
            prefix = f"{trained.name}{PLACE_SEPARATOR}"
            if arm.name.startswith(prefix):
                return trained, arm.name[len(prefix):]
        raise ConfigError(f"arms.{arm.name}: not <trained arm>@<arm> of the saved arms "
                          f"{', '.join(t.name for t in self.saved_arms())}")

    def budget(self, arm: Arm) -> int:
        env = env_declaration(arm.env)
        return evaluator_for(env).budget(self.cfg, env)

    # ------------------------------------------------------------------ run

    def run(self, arm: Arm, jobs: list[Job], progress: ProgressFactory) -> Iterator[RepeatResult]:
        trained, place = self.placed(arm)
        _check_files(trained, arm)
        env = env_declaration(arm.env)
        evaluator = evaluator_for(env)
        metrics = METRICS["ticks" if evaluator is TICKS else "episodes"]
        started = time.perf_counter()
        agents = [trained.agents[job.repeat] for job in jobs]
        results = evaluator.run(self.cfg, arm, jobs, [path for _, path in agents], progress)
        wall = time.perf_counter() - started
        identity = {"place": place, "trained_arm": trained.name,
                    "trained_root_seed": trained.root_seed, "agent": str(trained.agent.name),
                    "trained_env": env_declaration(trained.env).label or str(trained.env.name),
                    "env": env.label or str(arm.env.name)}
        for job, (repeat, _), result in zip(jobs, agents, results, strict=True):
            row = {column: result.get(column) for column in metrics}
            yield RepeatResult(
                repeat=job.repeat, episodes=[row],
                run={"status": "complete", **identity, "trained_repeat": repeat, **row},
                timing=[{"stage": "total", "wall_time_s": wall, "steps": int(row["steps"])}])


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
