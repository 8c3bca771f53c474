"""Runner mechanics: seeds, run folders, byte-identical CSVs, resume, workers, errors."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd
import pytest
from omegaconf import OmegaConf

from hebbrun.core.config import ConfigError
from hebbrun.engine.cli import run_config
from hebbrun.engine.experiment import job_seed
from hebbrun.engine.runner import RunError


def counting_cfg(tmp_path: Path, **runner) -> OmegaConf:
    return OmegaConf.create({
        "experiment_name": "counting", "seed": 7, "repeats": 4,
        "arms": {"first": {}, "second": {"agent": {"rate": 0.25}}},
        "env": {"name": "counting_env"}, "agent": {"name": "counting_agent"},
        "modulation": {"name": "counting_modulation"},
        "protocol": {"name": "counting", "episodes": 3},
        "runner": {"results_dir": str(tmp_path / "results"), "progress": False, **runner},
    })


def read_bytes(run_dir: Path) -> dict[str, bytes]:
    return {name: (run_dir / name).read_bytes() for name in ("episodes.csv", "runs.csv")}


def test_run_folder_contents_and_schema(tmp_path):
    run_dir = run_config(counting_cfg(tmp_path))
    assert run_dir.parent == tmp_path / "results" / "counting"
    for name in ("config.yaml", "manifest.json", "episodes.csv", "runs.csv", "timings.csv",
                 "run.log"):
        assert (run_dir / name).is_file(), name
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert list(episodes.columns) == ["arm", "repeat", "episode", "value", "flag"]
    assert len(episodes) == 2 * 4 * 3
    assert list(episodes.arm.unique()) == ["first", "second"]
    assert set(episodes.flag.unique()) <= {0, 1}
    runs = pd.read_csv(run_dir / "runs.csv")
    assert list(runs.columns) == ["arm", "repeat", "seed", "status", "total"]
    assert (runs.status == "complete").all()
    timings = pd.read_csv(run_dir / "timings.csv")
    assert list(timings.columns) == ["arm", "repeat", "stage", "wall_time_s", "steps"]
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["jobs_done"] == 8
    assert {"commit", "dirty"} <= set(manifest["git"]) and manifest["packages"]["numpy"]
    assert manifest["seeds"]["first/0"] == runs.seed[0]


def test_same_seed_gives_byte_identical_csvs_and_new_folders(tmp_path):
    first = run_config(counting_cfg(tmp_path))
    second = run_config(counting_cfg(tmp_path))
    assert first != second  # a finished run is never overwritten
    assert read_bytes(first) == read_bytes(second)


def test_batching_and_workers_do_not_change_numbers(tmp_path):
    reference = read_bytes(run_config(counting_cfg(tmp_path)))
    assert read_bytes(run_config(counting_cfg(tmp_path, batch_size=1))) == reference
    assert read_bytes(run_config(counting_cfg(tmp_path, workers=2))) == reference


def test_seed_streams_are_independent_per_arm_and_repeat():
    keys = {(arm, r): tuple(job_seed(0, arm, r).generate_state(2))
            for arm in ("a", "b") for r in range(3)}
    assert len(set(keys.values())) == 6
    assert keys[("a", 1)] == tuple(job_seed(0, "a", 1).generate_state(2))


def test_resume_completes_only_missing_pairs(tmp_path):
    reference = read_bytes(run_config(counting_cfg(tmp_path)))
    run_dir = run_config(counting_cfg(tmp_path))
    # simulate a run killed after some repeats: drop parts and CSVs, mark it running
    for part in ("second/r00002.json", "second/r00003.json", "first/r00001.json"):
        (run_dir / ".parts" / part).unlink()
    for name in ("episodes.csv", "runs.csv"):
        (run_dir / name).unlink()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    manifest["status"] = "running"
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    kept = (run_dir / ".parts" / "first" / "r00000.json").stat().st_mtime_ns
    resumed = run_config(OmegaConf.create({"runner": {"resume": str(run_dir),
                                                      "progress": False}}))
    assert resumed == run_dir
    assert read_bytes(run_dir) == reference
    assert (run_dir / ".parts" / "first" / "r00000.json").stat().st_mtime_ns == kept
    assert json.loads((run_dir / "manifest.json").read_text())["resumed"]


def test_resume_refuses_a_complete_run(tmp_path):
    run_dir = run_config(counting_cfg(tmp_path))
    with pytest.raises(ConfigError, match="is complete"):
        run_config(OmegaConf.create({"runner": {"resume": str(run_dir)}}))


@pytest.mark.parametrize("workers", [1, 2])
def test_worker_error_names_arm_and_seed_and_keeps_finished_repeats(tmp_path, workers):
    cfg = counting_cfg(tmp_path, batch_size=1, workers=workers)
    cfg.protocol.fail_repeat = 2
    with pytest.raises(RunError, match=r"arm 'first' repeats 2 \(seeds 7:") as failed:
        run_config(cfg)
    assert "\n" not in str(failed.value)
    run_dir = next((tmp_path / "results" / "counting").iterdir())
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "scripted failure" in manifest["error"]
    log_text = (run_dir / "run.log").read_text()
    assert "Traceback" in log_text and 'raise ValueError("scripted failure")' in log_text
    assert (run_dir / ".parts" / "first" / "r00001.json").is_file()
    assert not (run_dir / "runs.csv").exists()


@pytest.mark.parametrize("mutate, message", [
    (lambda c: c.agent.update({"ratee": 1.0}), "agent.ratee: unknown key"),
    (lambda c: c.agent.update({"rate": "fast"}), "agent.rate"),
    (lambda c: c.env.update({"name": "nowhere"}), "env.name: unknown env 'nowhere'"),
    (lambda c: c.arms.first.update({"agnet": {}}), "arms.first.agnet: unknown key"),
    (lambda c: c.update({"repeats": 0}), "repeats: must be >= 1"),
    (lambda c: c.runner.update({"workers": 0}), "runner.workers"),
    (lambda c: c.update({"sed": 3}), "sed: unknown key"),
])
def test_bad_config_is_one_line_error_and_creates_nothing(tmp_path, mutate, message):
    cfg = counting_cfg(tmp_path)
    mutate(cfg)
    with pytest.raises(ConfigError) as info:
        run_config(cfg)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not (tmp_path / "results").exists()


def test_dry_run_prints_jobs_and_ticks(tmp_path, capsys):
    cfg = counting_cfg(tmp_path, dry_run=True)
    assert run_config(cfg) is None
    out = capsys.readouterr().out
    assert "first" in out and "second" in out and "total: 8 jobs, at most 24 ticks" in out
    assert not (tmp_path / "results").exists()


def test_run_ids_are_unique_within_a_second(tmp_path):
    from hebbrun.engine.results import create_run_dir

    dirs = {create_run_dir(tmp_path, "x") for _ in range(50)}
    assert len(dirs) == 50


def test_a_protocol_can_check_the_whole_list_of_arms(tmp_path):
    from hydra import compose, initialize_config_dir

    from hebbrun.engine.cli import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "experiment=ppo_angle_sweep", "+protocol.arm_max_steps.theta9_phi9=10",
            f"runner.results_dir={tmp_path}"])
    with pytest.raises(ConfigError, match="protocol.arm_max_steps: no arm named theta9_phi9"):
        run_config(cfg)


# --------------------------------------------------------------------------- resumes


def make_resumable(run_dir: Path, drop: tuple[str, ...] = ("second/r00003.json",)) -> None:
    """Turn a finished run into one killed midway: drop parts and CSVs, status failed."""
    for part in drop:
        (run_dir / ".parts" / part).unlink()
    for name in ("episodes.csv", "runs.csv", "timings.csv"):
        (run_dir / name).unlink()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    manifest["status"] = "failed"
    (run_dir / "manifest.json").write_text(json.dumps(manifest))


def resume_cfg(run_dir: Path, **runner) -> OmegaConf:
    return OmegaConf.create({"runner": {"resume": str(run_dir), "progress": False, **runner}})


def snapshot(run_dir: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*"))
            if p.is_file()}


def test_manifest_records_inputs_code_and_lock(tmp_path):
    run_dir = run_config(counting_cfg(tmp_path))
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["inputs"] == {"first": {}, "second": {}}
    assert len(manifest["code_sha256"]) == 64 and manifest["cwd"]
    lock = manifest["lock"]
    assert lock["pid"] == os.getpid() and lock["released"] and lock["heartbeat"]


def test_part_files_carry_a_checksum_of_their_content(tmp_path):
    from hebbrun.engine.results import read_part

    run_dir = run_config(counting_cfg(tmp_path))
    path = run_dir / ".parts" / "first" / "r00000.json"
    data = json.loads(path.read_text())
    assert set(data) == {"sha256", "part"} and data["part"]["repeat"] == 0
    seed = json.loads((run_dir / "manifest.json").read_text())["seeds"]["first/0"]
    assert read_part(path, "first", 0, seed)[1] == ""
    data["part"]["run"]["total"] += 1e-9  # a value changed: the checksum no longer matches
    path.write_text(json.dumps(data))
    assert read_part(path, "first", 0, seed) == (
        None, "checksum mismatch (the file was altered or damaged)")
    assert read_part(path, "first", 0, "7:1-2")[0] is None


def test_damaged_parts_are_reported_by_path_and_their_repeats_re_run(tmp_path, caplog):
    reference = read_bytes(run_config(counting_cfg(tmp_path)))
    run_dir = run_config(counting_cfg(tmp_path))
    make_resumable(run_dir, drop=())
    parts = run_dir / ".parts"
    text = (parts / "first" / "r00001.json").read_text()
    (parts / "first" / "r00001.json").write_text(text[: len(text) // 2])  # truncated
    (parts / "second" / "r00000.json").write_text("")  # empty
    (parts / "second" / "r00002.json").write_text("{not json")  # unparsable
    caplog.set_level("WARNING", logger="hebbrun")
    assert run_config(resume_cfg(run_dir)) == run_dir
    assert read_bytes(run_dir) == reference
    for name, problem in (("first/r00001.json", "truncated or unparsable"),
                          ("second/r00000.json", "empty"),
                          ("second/r00002.json", "truncated or unparsable")):
        assert f"{parts / name}: {problem}" in caplog.text
        assert (parts / f"{name}.corrupt").is_file()
    assert "its repeat is re-run" in (run_dir / "run.log").read_text()
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "complete"


def test_dry_run_resume_lists_missing_jobs_and_changes_nothing(tmp_path, capsys):
    run_dir = run_config(counting_cfg(tmp_path))
    make_resumable(run_dir, drop=("second/r00002.json", "second/r00003.json",
                                  "first/r00001.json"))
    (run_dir / ".parts" / "first" / "r00000.json").write_text("")
    before = snapshot(run_dir)
    capsys.readouterr()
    assert run_config(resume_cfg(run_dir, dry_run=True)) is None
    captured = capsys.readouterr()
    assert f"resume {run_dir}: 4 of 8 jobs missing" in captured.out
    assert "missing: arm 'first' repeats 0-1" in captured.out
    assert "missing: arm 'second' repeats 2-3" in captured.out
    assert "total: 4 jobs, at most 12 ticks" in captured.out
    assert "r00000.json: empty; its repeat would be re-run" in captured.err
    assert snapshot(run_dir) == before


def test_resume_refuses_changed_code_unless_allowed(tmp_path, monkeypatch):
    from hebbrun.engine import results

    reference = read_bytes(run_config(counting_cfg(tmp_path)))
    run_dir = run_config(counting_cfg(tmp_path))
    make_resumable(run_dir)
    monkeypatch.setattr(results, "code_sha256", lambda: "f" * 64)
    before = snapshot(run_dir)
    with pytest.raises(ConfigError) as refused:
        run_config(resume_cfg(run_dir))
    assert str(refused.value).startswith(
        "runner.resume: the code differs from the run's (hebbrun source ")
    assert " -> ffffffffffff, commit " in str(refused.value)
    assert str(refused.value).endswith("runner.allow_changed_code=true resumes anyway")
    assert snapshot(run_dir) == before
    assert run_config(resume_cfg(run_dir, allow_changed_code=True)) == run_dir
    assert read_bytes(run_dir) == reference
    manifest = json.loads((run_dir / "manifest.json").read_text())
    [entry] = manifest["resumed"]
    assert entry["code_sha256"] == "f" * 64 and {"commit", "dirty"} <= set(entry["git"])
    assert entry["code_changes"] and manifest["code_sha256"] != "f" * 64


def test_resume_refuses_changed_package_versions(tmp_path):
    run_dir = run_config(counting_cfg(tmp_path))
    make_resumable(run_dir)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    manifest["packages"]["numpy"] = "0.0.1"
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ConfigError, match=r"\(numpy 0\.0\.1 -> \d"):
        run_config(resume_cfg(run_dir))


def test_editing_a_plugin_changes_the_code_fingerprint(tmp_path, monkeypatch):
    import importlib

    from hebbrun.engine import results

    (tmp_path / "edited_plugin.py").write_text("VALUE = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("HEBBRUN_PLUGINS", os.environ["HEBBRUN_PLUGINS"] + ",edited_plugin")
    importlib.import_module("edited_plugin")
    before = results.code_sha256()
    assert tmp_path / "edited_plugin.py" in results.source_files()
    (tmp_path / "edited_plugin.py").write_text("VALUE = 2\n")
    assert results.code_sha256() != before


def test_resume_refuses_other_command_line_overrides_by_name():
    from hebbrun.engine.runner import resume_override_problem

    assert resume_override_problem(["runner.resume=x", "runner.workers=2"]) is None
    assert resume_override_problem(["experiment=laps", "seed=3"]) is None  # no resume asked
    assert resume_override_problem(["runner.resume=x", "experiment=crash_count",
                                    "+repeats=3"]) == (
        "experiment, repeats: a resume takes only runner.* overrides (the run's config.yaml "
        "is what resumes; start a new run to change them)")


def test_resume_refuses_a_run_held_by_a_live_process(tmp_path):
    from hebbrun.engine.lock import RunLock, run_status

    run_dir = run_config(counting_cfg(tmp_path))
    make_resumable(run_dir)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    held = RunLock.acquire(run_dir, manifest)  # another "process" runs it
    held.update(status="running")
    try:
        assert run_status(run_dir) == "running"
        with pytest.raises(ConfigError, match=rf"runner.resume: {run_dir} is being run by pid "
                                              rf"{os.getpid()} on .* \(heartbeat \d+ s ago\)"):
            run_config(resume_cfg(run_dir))
    finally:
        held.release(status="failed")
    assert run_status(run_dir) == "failed"
    assert run_config(resume_cfg(run_dir)) == run_dir


def test_status_of_a_run_whose_process_died(tmp_path, monkeypatch):
    import socket

    from hebbrun.engine import lock

    run_dir = run_config(counting_cfg(tmp_path))
    manifest = json.loads((run_dir / "manifest.json").read_text())
    manifest["status"] = "running"
    fresh = lock.holder_record()
    dead = subprocess_pid_that_exited()
    # same host, no flock held, pid gone
    manifest["lock"] = {**fresh, "pid": dead}
    assert lock.run_status(run_dir, manifest) == "interrupted"
    # another host: the heartbeat decides
    manifest["lock"] = {**fresh, "host": "elsewhere"}
    assert lock.run_status(run_dir, manifest) == "running"
    manifest["lock"]["heartbeat"] = "2020-01-01T00:00:00+00:00"
    assert lock.run_status(run_dir, manifest) == "interrupted"
    # a requeued Slurm job takes over its own run at once (fresh heartbeat, other host)
    manifest["lock"] = {**fresh, "host": "elsewhere", "slurm_job": "42", "slurm_restart": "0"}
    with pytest.raises(ConfigError, match="is being run by pid"):
        lock.check_not_live(run_dir, manifest)
    monkeypatch.setenv("SLURM_JOB_ID", "42")
    monkeypatch.setenv("SLURM_RESTART_COUNT", "1")
    monkeypatch.delenv("SLURM_ARRAY_JOB_ID", raising=False)
    lock.check_not_live(run_dir, manifest)
    assert socket.gethostname() != "elsewhere"


def subprocess_pid_that_exited() -> int:
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_disk_full_ends_the_run_as_failed_and_leaves_no_temporary_files(tmp_path, monkeypatch):
    import errno

    from hebbrun.engine import results

    real_sync = results._sync
    writes = []

    def full_disk(handle):
        if ".parts" in handle.name:
            writes.append(handle.name)
            if len(writes) == 3:
                raise OSError(errno.ENOSPC, "No space left on device")
        real_sync(handle)

    monkeypatch.setattr(results, "_sync", full_disk)
    with pytest.raises(results.StorageError) as failed:
        run_config(counting_cfg(tmp_path))
    run_dir = next((tmp_path / "results" / "counting").iterdir())
    part = run_dir / ".parts" / "first" / "r00002.json"
    assert str(failed.value) == f"{part}: cannot write (No space left on device)"
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "failed" and manifest["error"] == str(failed.value)
    assert manifest["jobs_done"] == 2
    assert not list(run_dir.rglob("*.tmp")) and not part.exists()
    monkeypatch.setattr(results, "_sync", real_sync)
    assert run_config(resume_cfg(run_dir)) == run_dir  # resumable once there is space


def test_disk_full_through_the_command_is_one_line_exit_1(tmp_path, monkeypatch, capsys):
    import errno
    import sys

    from hydra.core.global_hydra import GlobalHydra

    from hebbrun.engine import cli, results

    real_sync = results._sync

    def full_disk(handle):
        if ".parts" in handle.name:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_sync(handle)

    monkeypatch.setattr(results, "_sync", full_disk)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["hebbrun", "-cd", str(PLUGIN_CONF), *COUNTING_GROUPS,
                                      "runner.progress=false", "repeats=2"])
    GlobalHydra.instance().clear()
    with pytest.raises(SystemExit) as done:
        cli.main()
    assert done.value.code == 1
    run_dir = next((tmp_path / "results" / "counting").iterdir())
    part = run_dir / ".parts" / "counting_agent" / "r00000.json"
    message = f"{part}: cannot write (No space left on device)"
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert errors == [f"hebbrun: error: {message}"]
    assert json.loads((run_dir / "manifest.json").read_text())["error"] == message
    assert f"run failed: {message}" in (run_dir / "run.log").read_text()
    assert not list(tmp_path.rglob("*.tmp"))


def test_disk_full_when_the_run_starts_leaves_no_run_folder(tmp_path, monkeypatch):
    import errno

    from hebbrun.engine import results

    def full_disk(handle):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(results, "_sync", full_disk)
    with pytest.raises(results.StorageError, match=r"config.yaml: cannot write \(No space"):
        run_config(counting_cfg(tmp_path))
    assert list((tmp_path / "results" / "counting").iterdir()) == []


PLUGIN_CONF = Path(__file__).resolve().parent / "plugins" / "conf"
COUNTING_GROUPS = ["protocol=counting", "env=counting_env", "agent=counting_agent",
                   "modulation=counting_modulation"]


def test_repeat_result_lives_in_results():
    from hebbrun.engine import results
    from hebbrun.protocols import base

    assert base.RepeatResult is results.RepeatResult


def car_cfg(tmp_path: Path, track: str):
    from hydra import compose, initialize_config_dir

    from hebbrun.engine.cli import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=[
            "protocol=laps", "protocol.ticks=20", "agent=hebbian", "repeats=2",
            f"env.track={track}", f"runner.results_dir={tmp_path / 'results'}",
            "runner.progress=false"])


def test_resume_refuses_a_changed_map_or_a_relative_map_resolved_elsewhere(
        tmp_path, monkeypatch, reference_map):
    started_in, elsewhere = tmp_path / "a", tmp_path / "b"
    for folder in (started_in, elsewhere):
        (folder / "maps").mkdir(parents=True)
        (folder / "maps" / "m.xml").write_bytes(reference_map.read_bytes())
    monkeypatch.chdir(started_in)
    run_dir = run_config(car_cfg(tmp_path, "maps/m.xml"))
    manifest = json.loads((run_dir / "manifest.json").read_text())
    record = manifest["inputs"]["hebbian"]["env.track"]
    assert record["path"] == str(started_in / "maps" / "m.xml")
    assert record["spec"] == "maps/m.xml"
    make_resumable(run_dir, drop=("hebbian/r00001.json",))
    before = snapshot(run_dir)

    monkeypatch.chdir(elsewhere)  # the same relative path names another file
    with pytest.raises(ConfigError) as refused:
        run_config(resume_cfg(run_dir))
    assert str(refused.value) == (
        f"env.track: 'maps/m.xml' resolves to {elsewhere}/maps/m.xml from {elsewhere}, the "
        f"run used {started_in}/maps/m.xml (resume from {started_in})")

    monkeypatch.chdir(started_in)
    with open(started_in / "maps" / "m.xml", "a") as handle:
        handle.write("<!-- edited -->\n")
    with pytest.raises(ConfigError, match=rf"^env.track: {started_in}/maps/m.xml changed since "
                                          r"the run started \(sha256 [0-9a-f]{12} -> "):
        run_config(resume_cfg(run_dir))
    assert snapshot(run_dir) == before

    (started_in / "maps" / "m.xml").write_bytes(reference_map.read_bytes())
    assert run_config(resume_cfg(run_dir)) == run_dir


def test_a_held_run_keeps_its_heartbeat_fresh(tmp_path, monkeypatch):
    import time

    from hebbrun.engine import lock

    monkeypatch.setattr(lock, "HEARTBEAT_S", 0.05)
    run_dir = run_config(counting_cfg(tmp_path))
    manifest = json.loads((run_dir / "manifest.json").read_text())
    held = lock.RunLock.acquire(run_dir, manifest)
    first = manifest["lock"]["heartbeat"]
    time.sleep(0.3)
    held.set(jobs_done=5)
    time.sleep(0.2)
    on_disk = json.loads((run_dir / "manifest.json").read_text())
    held.release()
    assert on_disk["lock"]["heartbeat"] > first and on_disk["jobs_done"] == 5
    assert lock.heartbeat_age(on_disk["lock"]) < 5


def test_a_process_exit_mid_run_leaves_an_interrupted_resumable_run(tmp_path, monkeypatch):
    """submitit ends a cluster job at its time limit with SystemExit after requeueing it: the
    run is interrupted (resumable), not failed, and the SystemExit reaches submitit."""
    from hebbrun.engine import results

    real_write = results.write_part
    written = []

    def exit_after_two(run_dir, *args, **kwargs):
        real_write(run_dir, *args, **kwargs)
        written.append(1)
        if len(written) == 2:
            raise SystemExit(-1)

    monkeypatch.setattr(results, "write_part", exit_after_two)
    with pytest.raises(SystemExit):
        run_config(counting_cfg(tmp_path))
    run_dir = next((tmp_path / "results" / "counting").iterdir())
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    assert manifest["error"].startswith("interrupted: the process exited (code -1)")
    monkeypatch.setattr(results, "write_part", real_write)
    assert run_config(resume_cfg(run_dir)) == run_dir
