#!/usr/bin/env bash
# A real report opened in headless Chromium: installs Debian's chromium when it is missing,
# then runs the tests marked browser (every image and link of index.html loads, no console
# error; a screenshot is kept). Idempotent: with chromium there it installs nothing.
#   bash tests/browser/check_report.sh         (from the checkout; needs the .venv of make)
# HEBBRUN_SCREENSHOT=<path.png> keeps the screenshot there.
set -euo pipefail
cd "$(dirname "$0")/../.."
say() { echo "check-report: $*" >&2; }

if ! command -v chromium >/dev/null && [ -z "${CHROMIUM:-}" ]; then
    command -v apt-get >/dev/null || { say "error: no chromium and no apt-get (Debian expected)"; exit 1; }
    [ "$(id -u)" = 0 ] || { say "error: chromium missing; installing it needs root"; exit 1; }
    say "installing chromium"
    export DEBIAN_FRONTEND=noninteractive
    apt_install() { apt-get install -y -q --no-install-recommends chromium fonts-dejavu-core \
        >/dev/null; }
    apt_install || { apt-get update -q >/dev/null && apt_install; } \
        || { say "error: apt-get install chromium failed"; exit 1; }
    command -v chromium >/dev/null || { say "error: chromium installed but not on PATH"; exit 1; }
fi
say "$("${CHROMIUM:-chromium}" --version 2>/dev/null | head -n 1)"
[ -x .venv/bin/python ] || make install
HEBBRUN_REQUIRE_BROWSER=1 OMP_NUM_THREADS=1 .venv/bin/python -m pytest -q -m browser tests/browser "$@"
