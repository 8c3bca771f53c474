#!/usr/bin/env bash
# A regular install works: build the wheel, install it into a fresh venv outside the
# checkout (with the [rl] extra and the CPU torch pin), then run an experiment and a report from an empty folder.
#   bash tests/wheel/check_wheel.sh        (make test-wheel)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
python=${PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
pip_install() { "$work/venv/bin/pip" install -q --disable-pip-version-check -c "$root/constraints.txt" "$@"; }

echo "wheel check in $work"
"$python" -m venv "$work/venv"
pip_install torch==2.13.0
"$work/venv/bin/pip" wheel -q --disable-pip-version-check --no-deps -w "$work/dist" "$root"
wheel=$(ls "$work"/dist/hebbrun-*.whl)
pip_install "$wheel[rl]"  # the PPO baseline too (the CPU torch pinned above)
"$work/venv/bin/python" -c "import stable_baselines3, torch"
mkdir "$work/empty"
cd "$work/empty"
"$work/venv/bin/hebbrun" experiment=convergence repeats=1 runner.progress=false
"$work/venv/bin/hebbrun-report" results/
ls results/reports/*/index.md >/dev/null
if find . -name '*.py' | grep -q .; then echo "unexpected Python files in the run folder" >&2; exit 1; fi
echo "wheel check passed: $(ls "$work"/dist)"
