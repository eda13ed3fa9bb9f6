#!/usr/bin/env bash
# Idempotent set-up of the Python package for the tests (run by scripts/test.sh; safe by hand):
#   1. a venv in the cache ($IEVE_CACHE, default ${XDG_CACHE_HOME:-~/.cache}/ieve, folder
#      python-venv/) with the pinned wheels of python/requirements-test.txt (maturin, numpy,
#      gymnasium, pytest; ~60 MB from PyPI), rebuilt only when that file changes;
#   2. the `ieve` wheel built by the venv's maturin from python/ (a workspace crate: it reuses
#      the release build of target/, so ~30 s after `cargo build --release`) and installed in
#      the venv.
# Prints the venv's python on stdout. A user installs the package with `pip install ./python`.
#
# Environment (optional): IEVE_CACHE (see above).
set -euo pipefail

say() { printf '[setup-python] %s\n' "$*" >&2; }
abs() { case $1 in /*) printf '%s\n' "$1" ;; *) printf '%s\n' "$PWD/$1" ;; esac; }

CACHE=$(abs "${IEVE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/ieve}")
cd "$(dirname "${BASH_SOURCE[0]}")/.."
REQS=python/requirements-test.txt
venv="$CACHE/python-venv"
key="$(sha256sum "$REQS" | cut -c1-16) $(python3 -c 'import sys; print(sys.version.split()[0])')"

if [ "$(cat "$venv/.ieve-requirements" 2>/dev/null)" != "$key" ]; then
  say "creating the test environment in $venv (pinned wheels from PyPI)"
  rm -rf "$venv"
  mkdir -p "$CACHE"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check -r "$REQS" ||
    { say "pip install -r $REQS failed (exit $?)"; exit 1; }
  echo "$key" > "$venv/.ieve-requirements"
fi

wheels=target/wheels/python
rm -rf "$wheels"
say "building the ieve wheel (maturin, release)"
"$venv/bin/maturin" build --quiet --release --locked -i "$venv/bin/python" \
  -m python/Cargo.toml --out "$wheels" >&2
"$venv/bin/pip" install -q --disable-pip-version-check --force-reinstall --no-deps \
  "$wheels"/ieve-*.whl
echo "$venv/bin/python"
