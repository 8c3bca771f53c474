"""Saved agents in Python and on the command line: hebbrun.load_agent (a policy with SB3's
predict, rebuilt from config.yaml and the learner's own load), hebbrun-enjoy (a drive and
its GIF), runner.save_agents (all / none / first N)."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

import hebbrun
from hebbrun.core.config import ConfigError

TRAIN = ["protocol=laps", "agent=raahn", "protocol.ticks=3000", "repeats=2"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A RAAHN agent trained 3,000 ticks on the default track (cross), two repeats."""
    where = tmp_path_factory.mktemp("trained")
    return hebbrun.run(None, TRAIN, cwd=where)


def test_load_agent_holds_the_saved_state(trained):
    policy = hebbrun.load_agent(trained, arm="raahn", repeat=1)
    manifest = json.loads((trained / "manifest.json").read_text())
    saved = trained / manifest["agents"]["raahn"]["1"]["file"]
    with np.load(saved, allow_pickle=False) as state:
        for key, value in policy.learner.state_dict().items():
            np.testing.assert_array_equal(value[0], state[key])
    # the experiment folder names its newest complete run; one arm needs no name
    assert hebbrun.load_agent(trained.parent).run_dir == trained


def test_load_agent_drives_a_saved_raahn_agent_on_the_oval(trained):
    """Trained on cross, driven on the oval through gymnasium's env (learning off): the
    saved state laps the oval without a crash (measured: 3.19 laps in 2,000 ticks)."""
    policy = hebbrun.load_agent(trained, arm="raahn", repeat=0)
    env = gym.make("hebbrun/CarTrack-v0", track="oval", controls=1)
    observation, _ = env.reset(seed=0)
    batch = []
    for _ in range(2000):
        action, state = policy.predict(observation, deterministic=True)
        assert state is None and action.shape == (1,)
        batch.append(observation)
        observation, _, _, _, info = env.step(action)
    assert info["laps"] > 2 and info["crashes"] == 0
    # a batch of observations gives the actions one by one
    actions, _ = policy.predict(np.array(batch[:50]))
    np.testing.assert_array_equal(actions, [policy.predict(o)[0] for o in batch[:50]])
    with pytest.raises(NotImplementedError, match="only the deterministic policy"):
        policy.predict(observation, deterministic=False)


def test_hebbrun_enjoy_films_the_drive(trained, tmp_path):
    gif = tmp_path / "oval.gif"
    done = subprocess.run([sys.executable, "-m", "hebbrun.enjoy", str(trained), "--arm", "raahn",
                           "--repeat", "0", "--track", "oval", "--ticks", "500", "--gif",
                           str(gif)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("raahn r0 on oval: 500 ticks, ")
    assert done.stdout.rstrip().endswith(f"crashes; gif: {gif}")
    with Image.open(gif) as image:
        assert image.n_frames == 50  # a frame every 10 ticks


def enjoy(args: list[str], **env) -> subprocess.CompletedProcess:
    import os

    return subprocess.run([sys.executable, "-m", "hebbrun.enjoy", *args], capture_output=True,
                          text=True, timeout=300, env={**os.environ, **env})


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed")
def test_hebbrun_enjoy_films_the_drive_as_an_mp4(trained, tmp_path):
    """--video: the replay's frames (one every 10 ticks) as H.264 through matplotlib's
    FFMpegWriter, read back with ffprobe; --gif beside it draws the same frames."""
    video, gif = tmp_path / "films" / "oval.mp4", tmp_path / "oval.gif"
    done = enjoy([str(trained), "--arm", "raahn", "--track", "oval", "--ticks", "500",
                  "--video", str(video), "--gif", str(gif), "--fps", "20"])
    assert done.returncode == 0, done.stderr
    assert done.stdout.rstrip().endswith(f"crashes; gif: {gif}; video: {video}")
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                            "-show_entries", "stream=codec_name,nb_read_frames,r_frame_rate,"
                            "width,height", "-of", "json", str(video)],
                           capture_output=True, text=True, timeout=120, check=True)
    [stream] = json.loads(probe.stdout)["streams"]
    with Image.open(gif) as image:
        width, height = image.size
        assert image.n_frames == 50
    assert stream["codec_name"] == "h264" and stream["r_frame_rate"] == "20/1"
    assert int(stream["nb_read_frames"]) == 50
    assert (stream["width"], stream["height"]) == (width - width % 2, height - height % 2)


def test_enjoy_video_without_ffmpeg_is_one_line_exit_2(trained, tmp_path):
    video = tmp_path / "oval.mp4"
    done = enjoy([str(trained), "--video", str(video)], PATH=str(tmp_path / "no-bin"))
    assert done.returncode == 2 and not video.exists()
    assert done.stderr == ("hebbrun-enjoy: error: --video: writing an MP4 needs the ffmpeg "
                           "program, which is not on the PATH (matplotlib's FFMpegWriter; e.g. "
                           "apt-get install ffmpeg), or use --gif\n")
    done = enjoy([str(trained), "--video", str(tmp_path / "oval.avi")])
    assert done.returncode == 2 and not (tmp_path / "oval.avi").exists()
    assert done.stderr == f"hebbrun-enjoy: error: --video: '{tmp_path / 'oval.avi'}' is not an " \
                          ".mp4 file\n"


@pytest.mark.parametrize("args, message", [
    (["--arm", "rahn"], "arm: no saved agents of arm 'rahn' in {run} (did you mean 'raahn'?) "
                        "(saved: raahn)"),
    (["--repeat", "5"], "repeat: arm 'raahn' of {run} saved no agent of repeat 5 (saved "
                        "repeats: 0-1)"),
    (["--env", "trak=oval"], "env.trak: env 'car_track' has no such key"),
    (["--track", "nowhere"], None),
])
def test_enjoy_bad_input_is_one_line_exit_2(trained, tmp_path, args, message):
    done = subprocess.run([sys.executable, "-m", "hebbrun.enjoy", str(trained), *args,
                           "--gif", str(tmp_path / "x.gif")], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("hebbrun-enjoy: error: ")
    if message is not None:
        assert done.stderr == f"hebbrun-enjoy: error: {message.format(run=trained)}\n"
    assert not (tmp_path / "x.gif").exists()


def test_a_changed_agent_file_is_refused(trained, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(trained, copy)
    path = copy / "artifacts" / "raahn_r0_agent.npz"
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    with np.load(path) as state:
        arrays = {key: state[key] * 2 for key in state.files}
    np.savez(path, **arrays)
    after = hashlib.sha256(path.read_bytes()).hexdigest()
    with pytest.raises(ConfigError) as err:
        hebbrun.load_agent(copy, "raahn", 0)
    assert str(err.value) == (f"run: {path} changed since the run saved it (sha256 "
                              f"{before[:12]} -> {after[:12]})")


def test_save_agents_keeps_the_first_n_or_none(tmp_path):
    small = ["protocol=laps", "agent=hebbian", "protocol.ticks=50", "repeats=3"]
    first = hebbrun.run(None, [*small, "runner.save_agents=1"], cwd=tmp_path)
    manifest = json.loads((first / "manifest.json").read_text())
    assert list(manifest["agents"]["hebbian"]) == ["0"]
    assert sorted(p.name for p in (first / "artifacts").glob("*_agent.npz")) == \
        ["hebbian_r0_agent.npz"]
    with pytest.raises(ConfigError, match=r"saved no agent of repeat 2 \(saved repeats: 0\)"):
        hebbrun.load_agent(first, "hebbian", 2)
    none = hebbrun.run(None, [*small, "runner.save_agents=none"], cwd=tmp_path)
    assert not json.loads((none / "manifest.json").read_text()).get("agents")
    assert not list((none / "artifacts").glob("*_agent.npz"))
    every = hebbrun.run(None, small, cwd=tmp_path)  # default: all, as before
    assert len(json.loads((every / "manifest.json").read_text())["agents"]["hebbian"]) == 3
    # the CSVs do not depend on which agents were kept
    for name in ("episodes.csv", "runs.csv"):
        assert (first / name).read_bytes() == (none / name).read_bytes() == \
            (every / name).read_bytes()


def test_a_bad_save_agents_value_is_refused(tmp_path):
    with pytest.raises(ConfigError) as err:
        hebbrun.run(None, ["protocol=laps", "runner.save_agents=some"], cwd=tmp_path)
    assert str(err.value) == ("runner.save_agents: 'some' is not all, none or a number of "
                              "repeats (the first N of each arm)")
    assert not (tmp_path / "results").exists()
