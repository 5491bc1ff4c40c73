#!/usr/bin/env bash
# Create .venv and install the suite with its test extras; make Mitsuba's llvm variant work.
# Idempotent: a second run only re-checks. Called by `make install` (and so by demo/test).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if ! "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
    echo "setup: Python >= 3.11 is required (found: $("$PY" --version 2>&1)); set PYTHON=/path/to/python3.11" >&2
    exit 1
fi
stamp=.venv/.installed
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    .venv/bin/python -m pip install --quiet --upgrade pip
    .venv/bin/python -m pip install --quiet -e '.[test]'
    touch "$stamp"
fi
# Dr.Jit's LLVM backend needs libLLVM >= 16 (Debian 12 ships 14/15, which abort in the JIT).
have_llvm() {
    ldconfig -p 2>/dev/null | grep -Eo 'libLLVM(-[0-9]+)?\.so[.0-9]*' | grep -Eo '[0-9]+' | head -n 50 \
        | awk '$1 >= 16 {found=1} END {exit !found}'
}
if ! have_llvm; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && grep -qi debian /etc/os-release 2>/dev/null; then
        echo "setup: installing Debian's libllvm19 for Mitsuba's llvm_ad_rgb variant"
        (apt-get install -y -qq libllvm19 >/dev/null 2>&1 || { apt-get update -qq >/dev/null && apt-get install -y -qq libllvm19 >/dev/null; }) \
            || echo "setup: could not install libllvm19; Mitsuba will run on its slower scalar_rgb variant"
    else
        echo "setup: no libLLVM >= 16 found and cannot install it here (needs root on Debian); Mitsuba will run on its slower scalar_rgb variant"
    fi
fi
# The leaderboard test renders the HTML page in a real headless browser (Debian's chromium).
if ! command -v chromium >/dev/null 2>&1 && ! command -v chromium-browser >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && grep -qi debian /etc/os-release 2>/dev/null; then
        echo "setup: installing Debian's chromium for the leaderboard page test"
        (apt-get install -y -qq chromium >/dev/null 2>&1 || { apt-get update -qq >/dev/null && apt-get install -y -qq chromium >/dev/null; }) \
            || echo "setup: could not install chromium; the leaderboard browser test will be skipped"
    fi
fi
