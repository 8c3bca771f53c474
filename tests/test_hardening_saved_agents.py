"""Saved agents are data: a tampered run folder is refused by ``protocol=evaluate`` in one line
naming the file, exit code 2, before the evaluate run creates anything.

The hostile user of these cases rewrites the manifest's sha256 as well (it sits in the same
folder, so it proves nothing): what holds is the content check of
:mod:`hebbrun.core.saved_state` and the confinement of every manifest path to its run folder.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_bad_inputs import in_process, listing  # noqa: E402

TRAIN = ["runner.progress=false", "agent=hebbian", "protocol=laps", "protocol.ticks=30",
         "repeats=2", "experiment_name=trained"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A tiny laps run of the hebbian agent (2 repeats, each saving its final state)."""
    from cli_harness import run_case

    cwd = tmp_path_factory.mktemp("trained")
    here, argv = os.getcwd(), list(sys.argv)
    try:
        os.chdir(cwd)
        done = run_case(TRAIN, str(cwd))
    finally:
        os.chdir(here)
        sys.argv = argv
    assert done["code"] == 0, done
    return next((cwd / "results" / "trained").iterdir())


def tampered(trained: Path, where: Path, change) -> Path:
    """A copy of the trained run with ``change(run_dir)`` applied and the manifest's sha256
    of every saved agent rewritten to match (as a hostile user would)."""
    run_dir = where / "run"
    shutil.copytree(trained, run_dir, symlinks=True)
    change(run_dir)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    for entries in manifest["agents"].values():
        for saved in entries.values():
            path = run_dir / saved["file"]
            if path.is_file():
                saved["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    return run_dir


def agent_file(run_dir: Path) -> Path:
    return run_dir / "artifacts" / "hebbian_r0_agent.npz"


def npz(**arrays) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def write(**arrays):
    return lambda run_dir: agent_file(run_dir).write_bytes(npz(**arrays))


def garbage(run_dir: Path) -> None:
    agent_file(run_dir).write_bytes(b"PK\x03\x04 this is not a zip at all")


def truncated(run_dir: Path) -> None:
    data = agent_file(run_dir).read_bytes()
    agent_file(run_dir).write_bytes(data[: len(data) // 2])


def object_array(run_dir: Path) -> None:
    buffer = io.BytesIO()
    np.savez(buffer, output=np.array([[{"payload": 1}] * 11], dtype=object),
             diverged=np.array(False))
    agent_file(run_dir).write_bytes(buffer.getvalue())


def bad_crc(run_dir: Path) -> None:
    data = bytearray(agent_file(run_dir).read_bytes())
    with zipfile.ZipFile(io.BytesIO(bytes(data))) as archive:
        info = archive.getinfo("output.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 128
    data[start] ^= 0xFF  # one byte of the array's data
    agent_file(run_dir).write_bytes(bytes(data))


def sb3_style_payload(run_dir: Path) -> None:
    """A zip as SB3 writes one, its ``data`` member a pickled payload (the marker file of
    the payload would show that it ran)."""
    import pickle

    class Payload:
        def __reduce__(self):
            return (Path.write_text, (run_dir.parent / "marker", "ran"))

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("data", pickle.dumps(Payload()))
        archive.writestr("policy.pth", b"")
    agent_file(run_dir).write_bytes(buffer.getvalue())


def manifest_file(name: str):
    def change(run_dir: Path) -> None:
        manifest = json.loads((run_dir / "manifest.json").read_text())
        manifest["agents"]["hebbian"]["0"]["file"] = name.format(run_dir=run_dir)
        (run_dir / "manifest.json").write_text(json.dumps(manifest))
    return change


def symlink_out(run_dir: Path) -> None:
    outside = run_dir.parent / "elsewhere.npz"
    outside.write_bytes(agent_file(run_dir).read_bytes())
    agent_file(run_dir).unlink()
    os.symlink(outside, agent_file(run_dir))


NAN = np.full((1, 11), np.nan)
OK = np.zeros((1, 11))
FILE = "{run}/artifacts/hebbian_r0_agent.npz"
CASES = [
    ("saved-garbage", garbage,
     f"protocol.agents: {FILE}: not a readable saved agent (an npz file): BadZipFile: File is "
     "not a zip file"),
    ("saved-truncated", truncated,
     f"protocol.agents: {FILE}: not a readable saved agent (an npz file): BadZipFile: File is "
     "not a zip file"),
    ("saved-bad-crc", bad_crc,
     f"protocol.agents: {FILE}: output is damaged (BadZipFile: Bad CRC-32 for file "
     "'output.npy')"),
    ("saved-object-array", object_array,
     f"protocol.agents: {FILE}: output is an object array (pickled Python objects); a saved "
     "agent holds plain numbers only"),
    ("saved-missing-key", write(diverged=np.array(False)),
     f"protocol.agents: {FILE}: no output in the saved agent"),
    ("saved-extra-key", write(output=OK, diverged=np.array(False), payload=np.zeros(3)),
     f"protocol.agents: {FILE}: unexpected payload in the saved agent (this agent saves "
     "diverged, output)"),
    ("saved-wrong-shape", write(output=np.zeros((1, 12)), diverged=np.array(False)),
     f"protocol.agents: {FILE}: output has shape (1, 12), this agent needs (1, 11)"),
    ("saved-huge-shape", write(output=np.zeros((1, 11)), diverged=np.zeros(10**6, bool)),
     f"protocol.agents: {FILE}: diverged has shape (1000000,), this agent needs ()"),
    ("saved-wrong-dtype", write(output=OK, diverged=np.array(0.5)),
     f"protocol.agents: {FILE}: diverged has dtype float64, this agent needs bool"),
    ("saved-nan-weights", write(output=NAN, diverged=np.array(False)),
     f"protocol.agents: {FILE}: output has non-finite values (NaN or inf: a diverged seed or "
     "a damaged file); a saved agent is never driven or averaged with them"),
    ("saved-inf-weights", write(output=np.full((1, 11), np.inf), diverged=np.array(False)),
     f"protocol.agents: {FILE}: output has non-finite values (NaN or inf: a diverged seed or "
     "a damaged file); a saved agent is never driven or averaged with them"),
    ("saved-pickle-payload-zip", sb3_style_payload,
     f"protocol.agents: {FILE}: not a saved agent (an npz file holds .npy arrays only; it "
     "has data, policy.pth)"),
    ("manifest-absolute-path", manifest_file("{run_dir}/artifacts/hebbian_r1_agent.npz"),
     "protocol.agents: {run}/manifest.json names '{run}/artifacts/hebbian_r1_agent.npz', not "
     "a file inside the run folder (a relative path without '..')"),
    ("manifest-dotdot-path", manifest_file("artifacts/../../elsewhere.npz"),
     "protocol.agents: {run}/manifest.json names 'artifacts/../../elsewhere.npz', not a file "
     "inside the run folder (a relative path without '..')"),
    ("symlink-out-of-run", symlink_out,
     f"protocol.agents: {FILE} leads out of the run folder (to {{run}}/../elsewhere.npz); a "
     "run folder's files stay inside it"),
]


@pytest.mark.parametrize("case_id, change, expected", CASES, ids=[c[0] for c in CASES])
def test_a_tampered_saved_agent_is_refused_before_the_evaluate_run(trained, tmp_path,
                                                                   monkeypatch, case_id, change,
                                                                   expected):
    run_dir = tampered(trained, tmp_path, change)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    outcome = in_process(monkeypatch, cwd, ["runner.progress=false", "protocol=evaluate",
                                            f"protocol.agents={run_dir}", "protocol.ticks=10",
                                            "repeats=1"])
    assert outcome["code"] == 2, outcome
    message = expected.format(run=run_dir).replace(f"{run_dir}/../", f"{tmp_path}/")
    assert outcome["stderr"].splitlines() == [f"hebbrun: error: {message}"]
    assert listing(cwd) == []
    assert not (tmp_path / "marker").exists()


def test_a_planted_newest_run_of_an_experiment_folder_is_checked_like_any(trained, tmp_path,
                                                                          monkeypatch):
    """protocol.agents=<experiment folder> evaluates its newest complete run: a planted one
    is chosen, and its files are data, checked as any run's (nothing of it runs)."""
    planted = tampered(trained, tmp_path, sb3_style_payload)
    experiment = tmp_path / "experiment"
    experiment.mkdir()
    shutil.copytree(trained, experiment / trained.name)
    newest = experiment / "99991231-000000-planted"
    planted.rename(newest)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    outcome = in_process(monkeypatch, cwd, ["runner.progress=false", "protocol=evaluate",
                                            f"protocol.agents={experiment}", "repeats=1"])
    assert outcome["code"] == 2, outcome
    assert outcome["stderr"].splitlines() == [
        f"hebbrun: error: protocol.agents: {newest}/artifacts/hebbian_r0_agent.npz: not a saved "
        "agent (an npz file holds .npy arrays only; it has data, policy.pth)"]
    assert listing(cwd) == [] and not (tmp_path / "marker").exists()


def test_an_untampered_copy_evaluates(trained, tmp_path, monkeypatch):
    """The cases above differ from a working evaluation only by their tampering."""
    run_dir = tampered(trained, tmp_path, lambda run_dir: None)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    outcome = in_process(monkeypatch, cwd, ["runner.progress=false", "protocol=evaluate",
                                            f"protocol.agents={run_dir}", "protocol.ticks=10",
                                            "repeats=1"])
    assert outcome["code"] == 0, outcome
    assert (cwd / "results").is_dir()


def test_learner_load_never_unpickles(tmp_path):
    """Learner.load reads an npz with a pickled object array without running it: the
    payload's __reduce__ would write a marker file."""
    from hebbrun.core.config import ConfigError
    from hebbrun.core.saved_state import read_state

    marker = tmp_path / "marker"

    class Payload:
        def __reduce__(self):
            return (Path.write_text, (marker, "ran"))

    buffer = io.BytesIO()
    np.savez(buffer, output=np.array([Payload()], dtype=object))
    with pytest.raises(ConfigError) as refused:
        read_state(buffer.getvalue(), {"output": np.zeros(1)}, "agent.npz")
    assert str(refused.value) == ("agent.npz: output is an object array (pickled Python "
                                  "objects); a saved agent holds plain numbers only")
    assert not marker.exists()


def test_a_novelty_buffer_index_out_of_range_is_refused(tmp_path):
    """raahn's saved novelty-buffer indices feed compiled kernels without bounds checks: a
    hand-made file with an index beyond the buffer is refused in one line naming it."""
    from omegaconf import OmegaConf

    from hebbrun.core.config import ConfigError, validate_node
    from hebbrun.core.declarations import env_declaration
    from hebbrun.core.rng import BatchRNG
    from hebbrun.engine.assembly import build_learner
    from hebbrun.envs.tracks import load_track

    def raahn():
        agent = validate_node("agent", OmegaConf.create({"name": "raahn", "buffer_capacity": 20}))
        modulation = validate_node("modulation", OmegaConf.create({"name": "none"}))
        env = env_declaration(OmegaConf.create({"name": "car_track"}))
        return build_learner(agent, modulation, env.with_data(walls=load_track("cross").walls),
                             1, BatchRNG(np.arange(1, 2, dtype=np.uint64)))

    source = raahn()
    state = {key: value[0] for key, value in source.state_dict().items()}
    state["buffer_knn_index"] = state["buffer_knn_index"].copy()
    state["buffer_knn_index"].flat[0] = 10**9
    path = tmp_path / "agent.npz"
    np.savez(path, **state)
    with pytest.raises(ConfigError) as refused:
        raahn().load(0, path)
    assert str(refused.value) == (f"{path}: buffer_knn_index: values must lie in 0 .. 19, "
                                  f"got 0 .. 1000000000")
    source.save(0, tmp_path / "genuine")  # the untampered state loads
    raahn().load(0, tmp_path / "genuine.npz")
