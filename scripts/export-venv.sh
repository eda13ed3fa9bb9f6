#!/usr/bin/env bash
# Idempotent: the Python with torch that exports the models (scripts/setup-models.sh) and trains
# the learned modules (scripts/setup-train.sh). Prints its path on stdout.
#
# - IEVE_EXPORT_PYTHON set: that Python (it must have scripts/models/requirements.txt); nothing
#   is built or downloaded.
# - Else a venv in the cache ($IEVE_CACHE, default ${XDG_CACHE_HOME:-~/.cache}/ieve, folder
#   export-venv/) with the pinned wheels of scripts/models/requirements.txt (torch's Linux
#   wheel is a 2.8 GB download, ~5 GB installed; about 2-4 minutes here), rebuilt only when
#   that file changes.
set -euo pipefail

say() { printf '[export-venv] %s\n' "$*" >&2; }
abs() { case $1 in /*) printf '%s\n' "$1" ;; *) printf '%s\n' "$PWD/$1" ;; esac; }

CACHE=$(abs "${IEVE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/ieve}")
if [ -n "${IEVE_EXPORT_PYTHON:-}" ]; then
  say "using the export environment of $IEVE_EXPORT_PYTHON (IEVE_EXPORT_PYTHON)"
  abs "$IEVE_EXPORT_PYTHON"
  exit 0
fi
cd "$(dirname "${BASH_SOURCE[0]}")/.."
REQS=scripts/models/requirements.txt
venv="$CACHE/export-venv"
reqs_key=$(sha256sum "$REQS" | cut -c1-16)
if [ "$(cat "$venv/.ieve-requirements" 2>/dev/null)" != "$reqs_key" ]; then
  say "creating the export environment in $venv (pinned wheels from PyPI; torch is ~2.8 GB)"
  mkdir -p "$CACHE"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check -r "$REQS" ||
    { say "pip install -r $REQS failed (exit $?)"; exit 1; }
  echo "$reqs_key" > "$venv/.ieve-requirements"
fi
echo "$venv/bin/python"
