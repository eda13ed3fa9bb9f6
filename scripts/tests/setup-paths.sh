#!/usr/bin/env bash
# The set-up's fresh-machine paths, walked with the real scripts/setup-models.sh and
# scripts/setup.sh (run by scripts/test.sh before cargo test; a few seconds, no network):
# an empty or missing cache, a cache with a venv but no export, a complete cache, a complete
# and a half-copied models folder, failed exports, IEVE_CACHE / XDG_CACHE_HOME set and unset,
# and setup.sh without a Vulkan driver (a dry run of its apt branch).
#
# Nothing is downloaded and nothing of the machine is touched: HOME, the cache and the models
# folder (IEVE_MODELS_DIR) are temporary folders, the torch export is a stand-in (IEVE_EXPORTER)
# that writes the manifest's files, the export's Python (IEVE_EXPORT_PYTHON, or a stand-in venv
# in the cache) has stand-in onnxruntime and openvino packages, `python3 -m venv` makes a
# stand-in venv whose pip "installs" those packages, apt-get is a dry run (IEVE_SETUP_DRY_RUN=1), and a real
# pip, should one run, is offline (PIP_NO_INDEX=1).
#
#   scripts/tests/setup-paths.sh        prints one line per check, then "N passed, N failed"
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
ROOT=$PWD
T=$(mktemp -d "${TMPDIR:-/tmp}/ieve-setup-paths.XXXXXX")
trap 'rm -rf "$T"' EXIT

MANIFEST=$ROOT/assets/models/manifest.json
KEY=$(cat scripts/models/export.py scripts/models/requirements.txt "$MANIFEST" | sha256sum | cut -c1-16)
REQS_KEY=$(sha256sum scripts/models/requirements.txt | cut -c1-16)
mapfile -t FILES < <(python3 -S -c 'import json,sys; print("\n".join(json.load(open(sys.argv[1]))["onnx"]))' "$MANIFEST")

passed=0 failed=0
check() {  # check NAME COMMAND...: one check; on failure shows the last run's output
  local name=$1; shift
  if "$@"; then
    passed=$((passed + 1)); printf 'ok   %s\n' "$name"
  else
    failed=$((failed + 1)); printf 'FAIL %s (exit %s)\n' "$name" "$rc"
    tail -n 20 "$T/out" | sed 's/^/       | /'
  fi
}

# --- stand-ins -----------------------------------------------------------------------------
S=$T/standin
mkdir -p "$S"
# The export: writes every ONNX file of the manifest into OUT_DIR (STANDIN_EXPORT=fail: two of
# them, then exit 3; =partial: all but one, exit 0); logs each call to $S/calls.
cat > "$S/exporter" <<EOF
#!$(command -v python3) -S
import json, os, pathlib, sys
out = pathlib.Path(sys.argv[1])
with open("$S/calls", "a") as f:
    f.write(str(out) + "\n")
names = list(json.load(open("$MANIFEST"))["onnx"])
mode = os.environ.get("STANDIN_EXPORT", "ok")
out.mkdir(parents=True, exist_ok=True)
print("UserWarning: a warning the set-up filters out")
for i, name in enumerate(names):
    if (mode == "fail" and i == 2) or (mode == "partial" and i == len(names) - 1):
        break
    (out / name).write_text("stand-in " + name + "\n")
print("wrote", len(names), "ONNX files to", out)
sys.exit(3 if mode == "fail" else 0)
EOF
chmod +x "$S/exporter"
# The openvino wheel's libs/ (the set-up copies the CPU's share of it).
OV_LIBS="libopenvino.so.2641 libopenvino_c.so.2641 libopenvino_intel_cpu_plugin.so"
OV_LIBS+=" libopenvino_onnx_frontend.so.2641 libtbb.so.12 libtbbbind_2_5.so.3 libtbbmalloc.so.2 libhwloc.so.15"
standin_openvino() {  # standin_openvino SITE: an openvino package in SITE, its libs/ stand-ins
  mkdir -p "$1/openvino/libs"
  : > "$1/openvino/__init__.py"
  for f in $OV_LIBS libopenvino_intel_gpu_plugin.so; do echo "stand-in $f" > "$1/openvino/libs/$f"; done
}
standin_python() {  # standin_python DIR LIBTEXT: DIR/bin/python, with onnxruntime and openvino
  mkdir -p "$1/bin" "$1/site/onnxruntime/capi"
  : > "$1/site/onnxruntime/__init__.py"
  echo "$2" > "$1/site/onnxruntime/capi/libonnxruntime.so.1.32.0"
  standin_openvino "$1/site"
  printf '#!/bin/sh\nPYTHONPATH="%s/site" exec python3 -S "$@"\n' "$1" > "$1/bin/python"
  chmod +x "$1/bin/python"
}
standin_python "$S/env" "runtime of IEVE_EXPORT_PYTHON"
STANDIN=(IEVE_EXPORT_PYTHON="$S/env/bin/python" IEVE_EXPORTER="$S/exporter")
# python3 -m venv DIR: a stand-in venv whose pip "installs" the onnxruntime package
# (STANDIN_PIP=fail: fails as pip does offline); every other python3 call is the real one.
PYTHON3=$(command -v python3)
mkdir -p "$S/bin"
cat > "$S/bin/python3" <<EOF
#!/bin/sh
if [ "\$1" = -m ] && [ "\$2" = venv ]; then
  dir=\$3
  echo "\$dir" >> "$S/venv-calls"
  mkdir -p "\$dir/bin"
  printf '#!/bin/sh\nPYTHONPATH="%s/site" exec "%s" -S "\$@"\n' "\$dir" "$PYTHON3" > "\$dir/bin/python"
  cat > "\$dir/bin/pip" <<'PIP'
#!/bin/sh
echo "pip \$*" >> "$S/pip-calls"
if [ "\${STANDIN_PIP:-ok}" = fail ]; then
  echo "ERROR: No matching distribution found for torch==2.15.0" >&2; exit 1
fi
site=\$(dirname "\$0")/../site/onnxruntime
mkdir -p "\$site/capi" && : > "\$site/__init__.py" && echo "runtime pip installed" > "\$site/capi/libonnxruntime.so.1.32.0"
ov=\$(dirname "\$0")/../site/openvino/libs
mkdir -p "\$ov" && : > "\$ov/../__init__.py"
for f in $OV_LIBS; do echo "stand-in \$f" > "\$ov/\$f"; done
PIP
  chmod +x "\$dir/bin/python" "\$dir/bin/pip"
  exit 0
fi
exec "$PYTHON3" "\$@"
EOF
chmod +x "$S/bin/python3"
standin_venv() {  # standin_venv DIR: an export venv as the set-up leaves it, for this recipe
  standin_python "$1" "runtime of the cache's venv"
  echo "$REQS_KEY" > "$1/.ieve-requirements"
}
calls() { { wc -l < "$S/calls"; } 2>/dev/null || echo 0; }

# --- running the real scripts --------------------------------------------------------------
rc=0
clean_env=(-u IEVE_CACHE -u XDG_CACHE_HOME -u IEVE_MODELS_DIR -u IEVE_EXPORT_PYTHON
  -u IEVE_EXPORTER -u ORT_DYLIB_PATH -u IEVE_VULKAN_ICD_DIRS -u STANDIN_EXPORT
  -u STANDIN_PIP HOME="$T/home" PATH="$S/bin:$PATH" IEVE_SETUP_DRY_RUN=1 PIP_NO_INDEX=1 PIP_FIND_LINKS="$T/no-wheels")
models() {  # models [VAR=VALUE...]: runs setup-models.sh; rc, output in $T/out
  rc=0
  env "${clean_env[@]}" "$@" "$ROOT/scripts/setup-models.sh" > "$T/out" 2>&1 || rc=$?
}
models_in() {  # models_in DIR [VAR=VALUE...]: the same, started in DIR
  local dir=$1; shift
  rc=0
  (cd "$dir" && env "${clean_env[@]}" "$@" "$ROOT/scripts/setup-models.sh") > "$T/out" 2>&1 || rc=$?
}
setup() {  # setup [VAR=VALUE...]: sources setup.sh as scripts/test.sh does
  rc=0
  env "${clean_env[@]}" "$@" bash -c 'source scripts/setup.sh' > "$T/out" 2>&1 || rc=$?
}

# --- what a run must leave -----------------------------------------------------------------
installed() {  # installed DIR [LIBTEXT]: every manifest file, the runtime, the recipe; no temporaries
  local dir=$1 lib=${2:-} f
  local line=""
  read -r line 2>/dev/null < "$dir/.recipe"
  [ "$line" = "$KEY" ] || { echo "$dir: no .recipe $KEY" >> "$T/out"; return 1; }
  for f in "${FILES[@]}"; do
    line=""; read -r line 2>/dev/null < "$dir/$f"
    [ "$line" = "stand-in $f" ] || { echo "$dir/$f: missing or wrong" >> "$T/out"; return 1; }
  done
  [ -f "$dir/libonnxruntime.so" ] || { echo "$dir: no libonnxruntime.so" >> "$T/out"; return 1; }
  [ -z "$lib" ] || [ "$(cat "$dir/libonnxruntime.so")" = "$lib" ] || return 1
  for f in $OV_LIBS; do
    [ -f "$dir/openvino/$f" ] || { echo "$dir: no openvino/$f" >> "$T/out"; return 1; }
  done
  [ ! -e "$dir/openvino/libopenvino_intel_gpu_plugin.so" ] || { echo "$dir: the GPU plugin copied" >> "$T/out"; return 1; }
  [ -z "$(find "$dir" -name '*.tmp*' -o -name '.incoming*')" ] || { echo "$dir: temporaries left" >> "$T/out"; return 1; }
  [ ! -f "$dir/.sha256" ] || (cd "$dir" && sha256sum --quiet -c .sha256 >> "$T/out" 2>&1)
}
cached() {  # cached CACHE: the export in CACHE/models/<key>, nothing else there
  installed "$1/models/$KEY" && [ "$(ls -A "$1/models")" = "$KEY" ]
}
says() { grep -q -F -- "$1" "$T/out"; }
no_export_left() {  # no_export_left CACHE: a failed export leaves no folder in CACHE/models
  [ -z "$(ls -A "$1/models" 2>/dev/null)" ]
}
fresh() { mktemp -d "$T/case.XXXX"; }

# The machine's own models folder and cache must come out of this untouched.
real_state() {
  ls -la --time-style=full-iso "$ROOT/assets/models" 2>&1
  ls -la --time-style=full-iso "${XDG_CACHE_HOME:-$HOME/.cache}/ieve" "${IEVE_CACHE:-/nonexistent}" 2>&1
}
before=$(real_state)

# --- the cache -----------------------------------------------------------------------------
d=$(fresh)
models IEVE_CACHE="$d/not/yet/made" IEVE_MODELS_DIR="$d/models" "${STANDIN[@]}"
check "IEVE_CACHE that does not exist yet: export cached, models installed" \
  eval '[ $rc = 0 ] && cached "$d/not/yet/made" && installed "$d/models" "runtime of IEVE_EXPORT_PYTHON"'

d=$(fresh); mkdir "$d/cache"
models IEVE_CACHE="$d/cache" IEVE_MODELS_DIR="$d/models" "${STANDIN[@]}"
check "empty cache folder (no models/, no venv): export cached, models installed" \
  eval '[ $rc = 0 ] && cached "$d/cache" && installed "$d/models" && says "models installed in $d/models"'
COMPLETE_CACHE=$d/cache

d=$(fresh)
models HOME="$d/home" IEVE_MODELS_DIR="$d/models" "${STANDIN[@]}"
check "IEVE_CACHE and XDG_CACHE_HOME unset: the cache is ~/.cache/ieve (made)" \
  eval '[ $rc = 0 ] && cached "$d/home/.cache/ieve" && installed "$d/models"'

d=$(fresh)
models HOME="$d/home" XDG_CACHE_HOME="$d/xdg" IEVE_MODELS_DIR="$d/models" "${STANDIN[@]}"
check "XDG_CACHE_HOME set: the cache is \$XDG_CACHE_HOME/ieve, ~/.cache untouched" \
  eval '[ $rc = 0 ] && cached "$d/xdg/ieve" && [ ! -e "$d/home/.cache" ] && installed "$d/models"'

d=$(fresh)
models HOME="$d/home" XDG_CACHE_HOME="$d/xdg" IEVE_CACHE="$d/ieve-cache" IEVE_MODELS_DIR="$d/models" "${STANDIN[@]}"
check "IEVE_CACHE and XDG_CACHE_HOME set: IEVE_CACHE wins" \
  eval '[ $rc = 0 ] && cached "$d/ieve-cache" && [ ! -e "$d/xdg" ] && [ ! -e "$d/home/.cache" ]'

d=$(fresh)
models_in "$d" IEVE_CACHE=cache IEVE_MODELS_DIR=models "${STANDIN[@]}"
check "relative IEVE_CACHE and IEVE_MODELS_DIR: relative to where it was started" \
  eval '[ $rc = 0 ] && cached "$d/cache" && installed "$d/models"'

# --- the export venv -----------------------------------------------------------------------
d=$(fresh); standin_venv "$d/cache/export-venv"
models IEVE_CACHE="$d/cache" IEVE_MODELS_DIR="$d/models" IEVE_EXPORTER="$S/exporter"
check "cache with a venv but no export: the venv is reused, not rebuilt" \
  eval '[ $rc = 0 ] && ! says "creating the export environment" && installed "$d/models" "runtime of the cache'\''s venv"'

d=$(fresh)
models IEVE_CACHE="$d/cache" IEVE_MODELS_DIR="$d/models" IEVE_EXPORTER="$S/exporter"
check "empty cache, no IEVE_EXPORT_PYTHON: venv made, pip -r requirements.txt, marked, used" \
  eval '[ $rc = 0 ] && says "creating the export environment in $d/cache/export-venv" &&
    grep -q "^pip install .*-r scripts/models/requirements.txt" "$S/pip-calls" &&
    [ "$(cat "$d/cache/export-venv/.ieve-requirements")" = "$REQS_KEY" ] &&
    cached "$d/cache" && installed "$d/models" "runtime pip installed"'

d=$(fresh)
models IEVE_CACHE="$d/cache" IEVE_MODELS_DIR="$d/models" IEVE_EXPORTER="$S/exporter" STANDIN_PIP=fail
check "pip install that fails (offline): reported, the venv not marked, nothing exported" \
  eval '[ $rc != 0 ] && says "pip install -r scripts/models/requirements.txt failed" &&
    [ ! -e "$d/cache/export-venv/.ieve-requirements" ] && no_export_left "$d/cache" &&
    [ ! -e "$d/models/.recipe" ]'

d=$(fresh); standin_venv "$d/cache/export-venv"; echo stale > "$d/cache/export-venv/.ieve-requirements"
n=$(wc -l < "$S/venv-calls")
models IEVE_CACHE="$d/cache" IEVE_MODELS_DIR="$d/models" IEVE_EXPORTER="$S/exporter"
check "venv of other requirements: rebuilt and marked anew" \
  eval '[ $rc = 0 ] && says "creating the export environment" && [ "$(wc -l < "$S/venv-calls")" = $((n + 1)) ] &&
    [ "$(cat "$d/cache/export-venv/.ieve-requirements")" = "$REQS_KEY" ] && installed "$d/models"'

# --- a complete cache, a complete or half-copied models folder -----------------------------
n=$(calls); d=$(fresh)
models IEVE_CACHE="$COMPLETE_CACHE" IEVE_MODELS_DIR="$d/models"
check "complete cache, no models folder: copied, no export run" \
  eval '[ $rc = 0 ] && installed "$d/models" && [ "$(calls)" = "$n" ] && ! says "exporting"'
COMPLETE_MODELS=$d/models

n=$(calls); d=$(fresh)
models IEVE_CACHE="$d/cache" IEVE_MODELS_DIR="$COMPLETE_MODELS"
check "complete models folder: nothing done (no cache made, no export)" \
  eval '[ $rc = 0 ] && says "models present" && [ ! -e "$d/cache" ] && [ "$(calls)" = "$n" ]'

half() {  # half NAME: a copy of the complete models folder, to cut up
  cp -a "$COMPLETE_MODELS" "$d/$1"
}
d=$(fresh); half m
rm "$d/m/.recipe" "$d/m/.sha256" "$d/m/${FILES[5]}" "$d/m/libonnxruntime.so"
head -c 3 "$COMPLETE_MODELS/${FILES[6]}" > "$d/m/${FILES[6]}.tmp"
mkdir "$d/m/.incoming.12345"; head -c 3 "$COMPLETE_MODELS/${FILES[7]}" > "$d/m/.incoming.12345/${FILES[7]}"
models IEVE_CACHE="$d/empty-cache" IEVE_MODELS_DIR="$d/m" "${STANDIN[@]}"
check "half-copied models (no recipe, files missing, temporaries left), empty cache: exported, completed" \
  eval '[ $rc = 0 ] && installed "$d/m" && cached "$d/empty-cache"'

d=$(fresh); half m
head -c 5 "$COMPLETE_MODELS/${FILES[3]}" > "$d/m/${FILES[3]}"
models IEVE_CACHE="$COMPLETE_CACHE" IEVE_MODELS_DIR="$d/m"
check "models with a truncated file under a current recipe: the checksums catch it" \
  eval '[ $rc = 0 ] && says "models installed" && installed "$d/m"'

d=$(fresh); half m
: > "$d/m/${FILES[0]}"; rm "$d/m/.sha256"
models IEVE_CACHE="$COMPLETE_CACHE" IEVE_MODELS_DIR="$d/m"
check "models with an empty file, no checksum list (older set-up): recopied" \
  eval '[ $rc = 0 ] && says "models installed" && installed "$d/m"'

d=$(fresh); half m
echo 0123456789abcdef > "$d/m/.recipe"
models IEVE_CACHE="$COMPLETE_CACHE" IEVE_MODELS_DIR="$d/m"
check "models under a stale .recipe: recopied" \
  eval '[ $rc = 0 ] && says "models installed" && installed "$d/m"'

# A copy that dies half-way (cp copies 5 files, half of the 6th, and fails).
d=$(fresh); half m; mkdir "$d/bin"
cat > "$d/bin/cp" <<EOF
#!/usr/bin/env bash
n=\$(( \$(cat "$d/cp-calls" 2>/dev/null || echo 0) + 1 )); echo \$n > "$d/cp-calls"
if [ \$n = 1 ] && [ \$# -gt 6 ]; then
  dest=\${*: -1}; i=0
  for src in "\${@:1:\$#-1}"; do
    i=\$((i + 1))
    if [ \$i = 6 ]; then head -c 7 "\$src" > "\$dest/\$(basename "\$src")"; exit 1; fi
    /bin/cp "\$src" "\$dest/"
  done
fi
exec /bin/cp "\$@"
EOF
chmod +x "$d/bin/cp"
echo 0123456789abcdef > "$d/m/.recipe"
models IEVE_CACHE="$COMPLETE_CACHE" IEVE_MODELS_DIR="$d/m" PATH="$d/bin:$S/bin:$PATH"
crash_rc=$rc
models IEVE_CACHE="$d/empty-cache" IEVE_MODELS_DIR="$d/m" "${STANDIN[@]}" STANDIN_EXPORT=fail
check "a copy cut short: fails, leaves no recipe, so the next run does not take it as complete" \
  eval '[ $crash_rc != 0 ] && [ ! -e "$d/m/.recipe" ] && says "exporting" && ! says "models present"'
models IEVE_CACHE="$COMPLETE_CACHE" IEVE_MODELS_DIR="$d/m"
check "a copy cut short, rerun: completed" \
  eval '[ $rc = 0 ] && installed "$d/m"'

# --- failed exports ------------------------------------------------------------------------
d=$(fresh)
models IEVE_CACHE="$d/cache" IEVE_MODELS_DIR="$d/models" "${STANDIN[@]}" STANDIN_EXPORT=fail
check "export that fails: reported with its exit code, nothing cached or installed" \
  eval '[ $rc != 0 ] && says "export failed (exit 3)" && says "wrote 34" && ! says "UserWarning" &&
    no_export_left "$d/cache" && [ ! -e "$d/models/.recipe" ]'

d=$(fresh)
models IEVE_CACHE="$d/cache" IEVE_MODELS_DIR="$d/models" "${STANDIN[@]}" STANDIN_EXPORT=partial
check "export that writes only some files: refused, nothing cached or installed" \
  eval '[ $rc != 0 ] && says "incomplete" && no_export_left "$d/cache" && [ ! -e "$d/models/.recipe" ]'

# --- scripts/setup.sh ----------------------------------------------------------------------
lavapipe_line="apt-get install -y mesa-vulkan-drivers libvulkan1"
have_loader() { ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' >/dev/null; }
d=$(fresh); mkdir "$d/icd"
setup HOME="$d/home" IEVE_VULKAN_ICD_DIRS="$d/icd:$d/none" IEVE_MODELS_DIR="$d/models" "${STANDIN[@]}"
check "setup.sh, no Vulkan driver, fresh HOME: apt branch (dry run), then the models" \
  eval '[ $rc = 0 ] && says "dry run: " && says "$lavapipe_line" && cached "$d/home/.cache/ieve" &&
    installed "$d/models"'

d=$(fresh); mkdir "$d/icd"; echo '{}' > "$d/icd/lvp_icd.x86_64.json"
setup IEVE_VULKAN_ICD_DIRS="$d/none:$d/icd" IEVE_MODELS_DIR="$COMPLETE_MODELS"
if have_loader; then
  check "setup.sh, lavapipe and the loader present: no apt" \
    eval '[ $rc = 0 ] && says "lavapipe (software Vulkan) already installed" && ! says "apt-get" && says "models present"'
else
  check "setup.sh, lavapipe but no loader: apt branch (dry run)" \
    eval '[ $rc = 0 ] && says "$lavapipe_line" && says "models present"'
fi

d=$(fresh); mkdir "$d/icd"; echo '{}' > "$d/icd/nvidia_icd.json"
setup IEVE_VULKAN_ICD_DIRS="$d/icd" IEVE_MODELS_DIR="$COMPLETE_MODELS"
if have_loader; then
  check "setup.sh, a GPU driver and the loader present: GPU, no apt" \
    eval '[ $rc = 0 ] && says "GPU Vulkan driver found" && ! says "apt-get"'
else
  check "setup.sh, a GPU driver but no loader: apt branch (dry run)" \
    eval '[ $rc = 0 ] && says "$lavapipe_line"'
fi

rc=0; : > "$T/out"
check "the machine's assets/models/ and cache are untouched" eval '[ "$(real_state)" = "$before" ]'

echo "setup paths: $passed passed, $failed failed"
[ "$failed" = 0 ]
