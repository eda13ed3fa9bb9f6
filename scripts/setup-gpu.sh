#!/usr/bin/env bash
# Opt-in set-up of the matcher's GPU path (`runtime: onnxruntime-cuda`): ONNX Runtime's CUDA
# build and the CUDA 13 / cuDNN 9 libraries its CUDA provider needs, from the pinned wheels of
# scripts/models/requirements-gpu.txt, unpacked into <models>/onnxruntime-gpu/ (the ONNX Runtime
# libraries) and <models>/onnxruntime-gpu/cuda/ (CUDA's). Needs an NVIDIA driver at run time
# only; nothing is downloaded at run time. The README's commands never run it: CI is CPU-only.
#
# Idempotent: skips when the folder holds what this recipe unpacks and its checksums hold; the
# wheels are kept in the cache ($IEVE_CACHE/gpu-wheels), so a second machine with the same cache
# needs no download. Once set up, every ONNX Runtime session of the process runs on this build
# (its CPU provider is the CPU build's).
#
# Environment (all optional): IEVE_MODELS_DIR (default assets/models/), IEVE_CACHE.
set -euo pipefail

say() { printf '[setup-gpu] %s\n' "$*" >&2; }
abs() { case $1 in /*) printf '%s\n' "$1" ;; *) printf '%s\n' "$PWD/$1" ;; esac; }

CACHE=$(abs "${IEVE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/ieve}")
MODELS=${IEVE_MODELS_DIR:+$(abs "$IEVE_MODELS_DIR")}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
MODELS=${MODELS:-assets/models}
REQS=scripts/models/requirements-gpu.txt
DEST="$MODELS/onnxruntime-gpu"
key=$(cat "$REQS" scripts/setup-gpu.sh | sha256sum | cut -c1-16)

if [ "$(cat "$DEST/.recipe" 2>/dev/null)" = "$key" ] &&
  (cd "$DEST" && sha256sum --quiet --strict -c .sha256 >/dev/null 2>&1); then
  say "$DEST is up to date (recipe $key)"
  exit 0
fi

python3 -c 'import venv, ensurepip' 2>/dev/null ||
  { say "python3 with venv is needed (./scripts/setup-models.sh installs it)"; exit 1; }
# pip, in a venv of its own (a system python3 may have none); it only downloads.
PIP="$CACHE/gpu-pip"
[ -x "$PIP/bin/pip" ] || python3 -m venv "$PIP"
WHEELS="$CACHE/gpu-wheels"
mkdir -p "$WHEELS"
say "downloading the pinned wheels of $REQS into $WHEELS (~1.9 GB the first time)"
"$PIP/bin/pip" download --quiet --no-deps --only-binary=:all: -r "$REQS" -d "$WHEELS"

mkdir -p "$MODELS"
tmp=$(mktemp -d "$MODELS/.onnxruntime-gpu.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/cuda"
# ONNX Runtime's build and its providers, which it finds beside itself.
ort=$(ls "$WHEELS"/onnxruntime_gpu-1.32.0-*.whl | head -1)
(cd "$tmp" && python3 - "$ort" <<'PY'
import sys, zipfile, pathlib
z = zipfile.ZipFile(sys.argv[1])
want = {"libonnxruntime_providers_shared.so", "libonnxruntime_providers_cuda.so"}
for n in z.namelist():
    f = pathlib.PurePosixPath(n).name
    if f.startswith("libonnxruntime.so."):
        out = "libonnxruntime.so"
    elif f in want:
        out = f
    else:
        continue
    pathlib.Path(out).write_bytes(z.read(n))
PY
)
# CUDA's libraries, flat (each finds its neighbours through $ORIGIN, or was loaded before it).
for w in "$WHEELS"/nvidia_*.whl; do
  (cd "$tmp/cuda" && python3 - "$w" <<'PY'
import sys, zipfile, pathlib, re
z = zipfile.ZipFile(sys.argv[1])
for n in z.namelist():
    f = pathlib.PurePosixPath(n).name
    if re.search(r"\.so(\.\d+)*$", f):
        pathlib.Path(f).write_bytes(z.read(n))
PY
  )
done
for lib in libonnxruntime.so libonnxruntime_providers_cuda.so cuda/libcudart.so.13 cuda/libcudnn.so.9 cuda/libcublas.so.13; do
  [ -f "$tmp/$lib" ] || { say "the wheels gave no $lib ($REQS)"; exit 1; }
done
(cd "$tmp" && find . -type f -name '*.so*' -printf '%P\n' | sort | xargs sha256sum > .sha256)
echo "$key" > "$tmp/.recipe"
rm -rf "$DEST"
mv "$tmp" "$DEST"
trap - EXIT
say "installed ONNX Runtime's CUDA build in $DEST ($(du -sh "$DEST" | cut -f1))"
