"""crash_count termination rule (MSc 5-2) on scripted crash sequences.

The real protocol loop runs against a scripted session: each car crashes at given ticks of
given episodes, so every branch of the rule is checked with hand-known outcomes.
"""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from hebbrun.protocols import crash_count
from hebbrun.protocols.crash_count import CrashCountProtocol, episode_ends


def test_episode_ends_rule():
    ticks = np.array([100, 2499, 2500, 2600, 9999, 10000, 10000])
    crashes = np.array([1, 1, 1, 1, 0, 0, 2])
    ended, success = episode_ends(ticks, crashes, 2500, 10000)
    assert ended.tolist() == [False, False, True, True, False, True, True]
    assert success.tolist() == [False, False, False, False, False, True, False]


class ScriptedSim:
    def __init__(self, n):
        self.tick = np.zeros(n, dtype=np.int64)
        self.crashes = np.zeros(n, dtype=np.int64)
        self.laps = np.zeros(n)


class ScriptedSession:
    """Car ``c`` in episode ``e`` crashes at the ticks ``script[c][e]`` (empty: clean)."""

    script: list[list[list[int]]] = []

    def __init__(self, arm, jobs, rng, reward_cfg=None):
        n = len(jobs)
        self.sim = ScriptedSim(n)
        self.learner = _NoLearner()
        self.episode = np.zeros(n, dtype=np.int64)
        self.finished = np.zeros(n, dtype=bool)
        self.diverged = np.zeros(n, dtype=bool)
        self.learning_log = []

    def start_recording(self, cars):
        pass

    def recorded(self, car):
        return {}

    def tick(self, learning):
        self.learning_log.append(learning & ~self.finished)
        self.sim.tick += 1
        for car in range(len(self.sim.tick)):
            episodes = self.script[car]
            plan = episodes[min(self.episode[car], len(episodes) - 1)]
            if self.sim.tick[car] in plan:
                self.sim.crashes[car] += 1
        self.sim.laps = self.sim.tick / 1000.0

    def episode_rows(self, cars):
        return [{"ticks": int(self.sim.tick[c]), "laps": float(self.sim.laps[c]),
                 "crashes": int(self.sim.crashes[c]), "blocked_ticks": 0, "mean_reward": 1.0}
                for c in cars]

    def end_episodes(self, mask):
        self.sim.tick[mask] = 0
        self.sim.crashes[mask] = 0
        self.episode[mask] += 1


class _NoLearner:
    artifact_suffix = ".npz"

    def dump(self, index):
        return b""


class Job:
    def __init__(self, repeat):
        self.repeat = repeat
        self.seed = np.random.SeedSequence(0, spawn_key=(repeat,))


def run_script(monkeypatch, script, max_episodes=50):
    ScriptedSession.script = script
    monkeypatch.setattr(crash_count, "CarSession", ScriptedSession)
    cfg = OmegaConf.create({"name": "crash_count", "min_ticks": 2500, "success_ticks": 10000,
                            "max_episodes": max_episodes, "record_repeats": 0})
    protocol = CrashCountProtocol(cfg)
    jobs = [Job(r) for r in range(len(script))]
    arm = type("Arm", (), {"name": "scripted"})()
    results = list(protocol.run(arm=arm, jobs=jobs, progress=lambda *a, **k: _NoBar()))
    return {r.repeat: r for r in results}


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def test_crash_before_2500_ends_at_2500_and_crash_after_ends_at_once(monkeypatch):
    # car 0: episode 0 crashes at tick 100 -> ends at 2500; episode 1 crashes at 4000 ->
    # ends at 4000; episode 2 is clean -> success after 10,000 ticks
    results = run_script(monkeypatch, [[[100], [4000], []]])
    rows = results[0].episodes
    assert [row["ticks"] for row in rows] == [2500, 4000, 10000]
    assert [row["crashes"] for row in rows] == [1, 1, 0]
    assert [row["success"] for row in rows] == [False, False, True]
    run = results[0].run
    assert run["success"] and run["episodes_to_success"] == 3
    assert run["final_laps"] == pytest.approx(10.0) and run["total_crashes"] == 2


def test_several_crashes_before_2500_are_counted_in_one_episode(monkeypatch):
    results = run_script(monkeypatch, [[[10, 20, 2400], []]])
    assert [row["crashes"] for row in results[0].episodes] == [3, 0]
    assert [row["ticks"] for row in results[0].episodes] == [2500, 10000]


def test_episode_cap_ends_a_run_without_success(monkeypatch):
    results = run_script(monkeypatch, [[[3000]]], max_episodes=4)
    rows = results[0].episodes
    assert len(rows) == 4 and all(row["ticks"] == 3000 for row in rows)
    run = results[0].run
    assert not run["success"] and run["episodes_to_success"] is None
    assert run["final_laps"] is None and run["total_crashes"] == 4


def test_cars_of_one_batch_finish_independently(monkeypatch):
    results = run_script(monkeypatch, [[[]], [[50], []], [[2600], [2600], []]])
    assert [len(results[r].episodes) for r in range(3)] == [1, 2, 3]
    assert all(results[r].run["success"] for r in range(3))
