#!/usr/bin/env bash
# The report's LaTeX compiled by a real pdflatex: installs Debian's texlive packages when
# pdflatex or a package the tables need (booktabs, graphicx, pdflscape) is missing, then runs
# the tests marked latex. Idempotent: with texlive there it installs nothing.
#   bash tests/latex/check_latex.sh            (from the checkout; needs the .venv of make)
# HEBBRUN_LATEX_LOG=<path> keeps the pdflatex log of the report's tables.
set -euo pipefail
cd "$(dirname "$0")/../.."
say() { echo "check-latex: $*" >&2; }

have_latex() {
    command -v pdflatex >/dev/null && command -v kpsewhich >/dev/null || return 1
    for sty in booktabs.sty graphicx.sty pdflscape.sty; do
        [ -n "$(kpsewhich "$sty")" ] || return 1
    done
}
if ! have_latex; then
    command -v apt-get >/dev/null || { say "error: no pdflatex and no apt-get (Debian expected)"; exit 1; }
    [ "$(id -u)" = 0 ] || { say "error: pdflatex missing; installing it needs root"; exit 1; }
    say "installing texlive-latex-base texlive-latex-recommended"
    export DEBIAN_FRONTEND=noninteractive
    apt_install() { apt-get install -y -q --no-install-recommends texlive-latex-base \
        texlive-latex-recommended >/dev/null; }
    apt_install || { apt-get update -q >/dev/null && apt_install; } \
        || { say "error: apt-get install texlive failed"; exit 1; }
    have_latex || { say "error: texlive installed but pdflatex or a package is still missing"; exit 1; }
fi
say "$(pdflatex --version | head -n 1)"
[ -x .venv/bin/python ] || make install
HEBBRUN_REQUIRE_LATEX=1 OMP_NUM_THREADS=1 .venv/bin/python -m pytest -q -m latex tests/latex "$@"
