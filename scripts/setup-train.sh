#!/usr/bin/env bash
# Idempotent set-up of the training environment of python/train/ (run by scripts/test.sh and
# scripts/train-explore.sh; safe by hand): the export environment with torch
# (scripts/export-venv.sh: built only when missing), python/train/requirements.txt installed
# into it (pinned; again only when that file or the environment changes), and the `ieve` wheel
# that scripts/setup-python.sh builds. Prints the Python on stdout.
#
# Environment (optional): IEVE_CACHE, IEVE_EXPORT_PYTHON (see scripts/export-venv.sh);
# IEVE_REUSE_WHEEL=1 installs the wheel scripts/setup-python.sh has just built instead of
# building it again (scripts/test.sh).
set -euo pipefail

say() { printf '[setup-train] %s\n' "$*" >&2; }
abs() { case $1 in /*) printf '%s\n' "$1" ;; *) printf '%s\n' "$PWD/$1" ;; esac; }

CACHE=$(abs "${IEVE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/ieve}")
[ -z "${IEVE_EXPORT_PYTHON:-}" ] || IEVE_EXPORT_PYTHON=$(abs "$IEVE_EXPORT_PYTHON")
cd "$(dirname "${BASH_SOURCE[0]}")/.."
REQS=python/train/requirements.txt
python=$(IEVE_CACHE="$CACHE" scripts/export-venv.sh)
# Redone when the requirements, the Python or its environment (rebuilt: new key) change.
marker="$CACHE/train-requirements"
key="$(sha256sum "$REQS" | cut -c1-16) $python $(cat "$(dirname "$python")/../.ieve-requirements" 2>/dev/null)"
if [ "$(cat "$marker" 2>/dev/null)" != "$key" ]; then
  say "installing $REQS into the export environment"
  "$python" -m pip install -q --disable-pip-version-check -r "$REQS" ||
    { say "pip install -r $REQS failed (exit $?)"; exit 1; }
  mkdir -p "$CACHE"
  echo "$key" > "$marker"
fi
# The wheel: built (and installed in the test venv) by setup-python.sh.
if [[ "${IEVE_REUSE_WHEEL:-}" != 1 ]] || ! compgen -G "target/wheels/python/ieve-*.whl" >/dev/null; then
  IEVE_CACHE="$CACHE" scripts/setup-python.sh > /dev/null
fi
"$python" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps \
  target/wheels/python/ieve-*.whl
echo "$python"
