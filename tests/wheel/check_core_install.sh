#!/usr/bin/env bash
# The Hebbian core installs and runs without torch, from the public index alone: build the
# wheel, install it (no [rl] extra) into a fresh venv with pip's machine-local configuration
# switched off (PIP_CONFIG_FILE=/dev/null: no pip.conf, no find-links or extra index; the
# PIP_* variables that would point pip at a local wheel folder are unset), run a Hebbian
# experiment from an empty folder, and check that torch is not importable there and that a
# PPO agent is refused in one line naming the [rl] extra. Prints the install's size and time.
#   bash tests/wheel/check_core_install.sh        (make test-core-install)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
python=${PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "core install check in $work"
"$python" -m pip wheel -q --disable-pip-version-check --no-deps -w "$work/dist" "$root"
"$python" -m venv "$work/venv"
public_pip() {
  env -u PIP_FIND_LINKS -u PIP_INDEX_URL -u PIP_EXTRA_INDEX_URL -u PIP_NO_INDEX \
    PIP_CONFIG_FILE=/dev/null "$work/venv/bin/pip" "$@"
}
# what pip would still read of an index or a wheel folder (the CA bundle may stay)
if public_pip config list | grep -E 'find-links|index-url|no-index'; then
  echo "pip still reads a local index or wheel folder" >&2; exit 1
fi
started=$(date +%s)
# pip's download cache only spares downloads; what resolves is the public index's
public_pip install -q --disable-pip-version-check "$work"/dist/hebbrun-*.whl
seconds=$(( $(date +%s) - started ))
site=$("$work/venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "installed in ${seconds} s; site-packages $(du -sh "$site" | cut -f1), venv $(du -sh "$work/venv" | cut -f1)"
if "$work/venv/bin/python" -c 'import torch' 2>/dev/null; then
  echo "torch is importable in the core install" >&2; exit 1
fi
if "$work/venv/bin/python" -c 'import stable_baselines3' 2>/dev/null; then
  echo "stable_baselines3 is importable in the core install" >&2; exit 1
fi
# the typing marker ships; the enjoy command is installed
"$work/venv/bin/python" -c 'import hebbrun, pathlib; assert (pathlib.Path(hebbrun.__file__).parent / "py.typed").is_file()'
"$work/venv/bin/hebbrun-enjoy" --version >/dev/null
mkdir "$work/empty"
cd "$work/empty"
"$work/venv/bin/hebbrun" experiment=convergence repeats=1 protocol.episodes=1 \
  protocol.ticks_per_episode=200 runner.progress=false
ls results/convergence/*/episodes.csv >/dev/null
"$work/venv/bin/hebbrun-report" results/ >/dev/null
set +e
refusal=$("$work/venv/bin/hebbrun" experiment=ppo_cartpole_solve repeats=1 2>&1 >/dev/null)
code=$?
set -e
if [ "$code" != 2 ] || ! grep -q "pip install 'hebbrun\[rl\]'" <<<"$refusal" \
   || [ "$(wc -l <<<"$refusal")" != 1 ]; then
  echo "a PPO agent without the [rl] extra: exit $code, '$refusal'" >&2; exit 1
fi
echo "PPO refused: $refusal"
echo "core install check passed: torch not installed, a Hebbian experiment ran"
