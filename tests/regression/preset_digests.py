"""Fingerprints of every preset's metric CSVs, to show that a refactor moved no number.

    python tests/regression/preset_digests.py --write tests/regression/preset_digests.json
    python tests/regression/preset_digests.py --check tests/regression/preset_digests.json
    make check-numbers        # the same --check through the project venv

Every preset in ``conf/experiment`` (and a few option variants that reach code paths the
presets do not: the eq. 2-13 wall-avoidance variant, immediate global-reward credit, the
car structure on cart-pole with episodic modulation, N(0, 1) initial weights, ...) runs at a
reduced but non-trivial scale (the novelty buffer fills and starts replacing, crash_count
episodes end both ways) with root seed 0. The sha256 of each metric CSV (``episodes.csv``,
``runs.csv``, extra tables; never ``timings.csv``) is recorded. ``--check`` re-runs
everything and lists every CSV whose bytes changed; exit code 1 if any did.

The car presets are pinned to explicit tracks (``cross`` and ``raahn``), so a change
of a preset's default track does not show up as a changed number. Re-record the digests
(``--write``) only in the commit that changes numbers on purpose, and say why there.

Bytes are identical for the same config and seed on one machine, not on every CPU: torch's
BLAS (MKL) picks its kernels by the CPU's vector instructions, and the deep-RL learners'
float32 sums round differently between them (the car presets with PPO or SAC differ between
an AVX2 AMD EPYC and the machine of the earlier recordings; every other preset is the same).
A label may therefore hold several machine variants, ``{"variants": {machine: {csv: sha256}}}``;
``--check`` accepts a run that equals one of them and names it. ``--add-machine`` records this
machine's digests as a new variant where no recorded one matches (never over a variant this
machine already has: those labels are reported and the exit code is 1): only on a commit whose
numbers are known not to have moved (the previous commit run on this machine gives the same
digests), never to make a changed number pass.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import tempfile
from pathlib import Path

from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[2]
from hebbrun.engine.cli import CONFIG_DIR, run_config  # noqa: E402

#: reduced scales per protocol (large enough to exercise learning, small enough for minutes)
SCALE = {
    "laps": ["protocol.ticks=3000", "repeats=3"],
    "train_eval": ["protocol.train_ticks=900", "protocol.eval_ticks=600", "repeats=3"],
    "convergence": ["protocol.episodes=3", "protocol.ticks_per_episode=500", "repeats=3"],
    "crash_count": ["protocol.min_ticks=150", "protocol.success_ticks=600",
                    "protocol.max_episodes=6", "repeats=4"],
    "cartpole_solve": ["protocol.max_episodes=60", "protocol.window=10", "repeats=3"],
    "angle_sweep": ["protocol.max_steps=2048", "protocol.checkpoints=[5,10]",
                    "protocol.max_episodes=30", "protocol.eval_episodes=3",
                    "protocol.accuracy_window=5", "repeats=1"],
    # drives the agents of the newest complete run it names (versus_generalise: versus_car,
    # whose cases run before it in the same results folder: the cases go alphabetically)
    "evaluate": ["protocol.ticks=1000", "repeats=2"],
}

CAR_PROTOCOLS = ("laps", "train_eval", "convergence", "crash_count")

#: what a preset's digest run reduces beyond its protocol's scale: versus_car's SAC arm
#: (agent=sac_car_tuned: 256-256 networks, minibatches of 256, a gradient step every tick)
#: would cost 1-2 minutes per label even at the reduced scale; at 64-64, 64 and every 4 ticks
#: it runs the same code in seconds
SMALLER_ARMS = ["arms.sac.agent.net_arch=[64,64]", "arms.sac.agent.batch_size=64",
                "arms.sac.agent.train_freq=4"]
PRESET_SCALE = {"versus_car": SMALLER_ARMS}

#: option variants beyond the presets: (label, preset or None, extra overrides)
VARIANTS = [
    ("laps_original+equation", "laps_original", ["modulation.variant=equation"]),
    ("laps_original+normal_init", "laps_original", ["agent.init=normal"]),
    ("laps+raahn_none", None, ["protocol=laps", "agent=raahn", "modulation=none"]),
    ("convergence+immediate", "convergence", ["arms.global_reward.modulation.credit=immediate"]),
    ("convergence+front_distance", "convergence",
     ["arms.global_reward.modulation.reward=front_distance"]),
    ("crash_count+no_speed_reset", "crash_count", ["env.crash_resets_speed=false"]),
    ("laps+hebbian_controls2", None, ["protocol=laps", "agent=hebbian", "env.controls=2"]),
    ("train_eval+global_reward", None,
     ["protocol=train_eval", "agent=global_reward", "modulation=global_reward",
      "env.controls=2"]),
    ("cartpole+car_structure_episodic", None,
     ["protocol=cartpole_solve", "env=cartpole", "agent=raahn", "modulation=episodic"]),
    ("cartpole+hebbian_global_reward", None,
     ["protocol=cartpole_solve", "env=cartpole", "agent=hebbian", "modulation=global_reward"]),
    ("cartpole+sign_net_sum", "cartpole_solve",
     ["arms.sign_net.agent.episode_update=sum", "arms.sign_net_optimum.agent.init=uniform"]),
]


def presets() -> list[str]:
    return sorted(p.stem for p in (Path(CONFIG_DIR) / "experiment").glob("*.yaml"))


def compose_cfg(preset: str | None, overrides: list[str]):
    head = [f"experiment={preset}"] if preset else []
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=[*head, *overrides])


def cases() -> list[tuple[str, str, list[str]]]:
    """(label, preset, overrides) of every run to fingerprint."""
    out = []
    for preset in presets():
        out.append((preset, preset, []))
    out.extend(VARIANTS)
    expanded = []
    for label, preset, extra in out:
        protocol = str(compose_cfg(preset, extra).protocol.name)
        if protocol not in SCALE:
            raise SystemExit(f"no reduced scale for protocol '{protocol}' (preset {preset})")
        base = [*extra, *SCALE[protocol], *PRESET_SCALE.get(str(preset), [])]
        if protocol in CAR_PROTOCOLS:
            expanded.append((f"{label}@cross", preset, [*base, "env.track=cross"]))
            if label == preset:  # the original map (recorded from the original RAAHN XMap file)
                expanded.append((f"{label}@raahn-xmap", preset, [*base, "env.track=raahn"]))
        else:
            expanded.append((label, preset, base))
    return expanded


def fingerprint(preset: str | None, overrides: list[str], results_dir: Path,
                keep: Path | None = None) -> dict[str, str]:
    cfg = compose_cfg(preset, [*overrides, f"runner.results_dir={results_dir}",
                               "runner.progress=false", "seed=0"])
    run_dir = run_config(cfg)
    digests = {}
    for path in sorted(run_dir.glob("*.csv")):
        if path.name == "timings.csv":
            continue
        digests[path.name] = hashlib.sha256(path.read_bytes()).hexdigest()
        if keep is not None:
            keep.mkdir(parents=True, exist_ok=True)
            shutil.copy(path, keep / path.name)
    return digests


def machine() -> str:
    """This machine as a variant name: torch's CPU capability and the CPU model."""
    import platform

    import torch

    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{torch.backends.cpu.get_cpu_capability()}, {model}"


def variants(recorded: dict) -> dict[str, dict[str, str]]:
    """A label's recorded digests by machine (a plain entry: one unnamed machine)."""
    return recorded["variants"] if "variants" in recorded else {"recorded": recorded}


def compare(recorded: dict, found: dict[str, str], this_machine: str) -> tuple[str | None,
                                                                               list[str]]:
    """(the recorded machine whose digests ``found`` equals, or None; the CSVs that differ
    from this machine's variant, or from the first one when this machine has none)."""
    by_machine = variants(recorded)
    for name, want in by_machine.items():
        if want == found:
            return name, []
    want = by_machine.get(this_machine, next(iter(by_machine.values())))
    return None, sorted(k for k in set(want) | set(found) if want.get(k) != found.get(k))


def add_machine(expected: dict, found: dict[str, dict[str, str]], changed: list[str],
                this_machine: str) -> list[str]:
    """Record ``found`` as this machine's variant of each ``changed`` label that has no
    variant of this machine yet (in place); returns the labels that already had one: their
    numbers moved on this machine, which a new variant must never hide."""
    moved = [label for label in changed if this_machine in variants(expected[label])]
    for label in changed:
        if label not in moved:
            expected[label] = {"variants": {**variants(expected[label]),
                                            this_machine: found[label]}}
    return moved


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path, help="record the digests into this JSON file")
    group.add_argument("--check", type=Path, help="compare against this JSON file")
    group.add_argument("--add-machine", type=Path,
                       help="compare, and record this machine's digests as a new variant "
                            "of every label that matches no recorded one")
    parser.add_argument("--only", nargs="*", help="labels to run (default: all)")
    parser.add_argument("--keep", type=Path, help="copy each run's CSVs to KEEP/<label>/")
    args = parser.parse_args()
    reference = args.check or args.add_machine
    this_machine = machine()  # once: a variant name, the same for every label
    expected = json.loads(reference.read_text()) if reference else {}
    found: dict[str, dict[str, str]] = {}
    changed = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, preset, overrides in cases():
            if args.only and label not in args.only:
                continue
            print(f"{label:<45}", end=" ", flush=True)
            found[label] = fingerprint(preset, overrides, Path(tmp),
                                       args.keep / label if args.keep else None)
            if reference:
                recorded = expected.get(label)
                if recorded is None:
                    print("NEW (not in the recorded digests)")
                    continue
                matched, names = compare(recorded, found[label], this_machine)
                if matched is not None:
                    print("identical" if "variants" not in recorded else f"identical ({matched})")
                    continue
                changed.append(label)
                print("CHANGED: " + ", ".join(names))
            else:
                print("recorded")
    if args.write:
        args.write.write_text(json.dumps(found, indent=1, sort_keys=True) + "\n")
        print(f"wrote {len(found)} fingerprints to {args.write}")
        return 0
    if args.add_machine:
        moved = add_machine(expected, found, changed, this_machine)
        added = [label for label in changed if label not in moved]
        args.add_machine.write_text(json.dumps(expected, indent=1, sort_keys=True) + "\n")
        print(f"added this machine ({this_machine}) as a variant of {len(added)} label(s): "
              + ", ".join(added))
        if moved:
            print("not added, this machine's recorded numbers moved: " + ", ".join(moved))
        return 1 if moved else 0
    missing = sorted(set(expected) - set(found)) if not args.only else []
    for label in missing:
        print(f"{label:<45} MISSING (recorded, not run)")
    print(f"{len(found) - len(changed)} of {len(found)} identical")
    return 1 if changed or missing else 0


if __name__ == "__main__":
    sys.exit(main())
