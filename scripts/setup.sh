#!/usr/bin/env bash
# Idempotent set-up shared by scripts/main.sh and scripts/test.sh. Sourced, not run.
# Installs (only when missing):
#   - Vulkan loader + Mesa lavapipe (software Vulkan) via apt, unless a GPU Vulkan driver is
#     already installed (then the renderer uses the GPU).
#   - the matcher's ONNX models and ONNX Runtime (scripts/setup-models.sh).
# Needs: cargo (the Rust toolchain of the machine).
#
# Environment (all optional; scripts/tests/setup-paths.sh uses them):
#   IEVE_VULKAN_ICD_DIRS  where Vulkan drivers' ICD files are looked for, colon-separated
#                         (default /usr/share/vulkan/icd.d:/etc/vulkan/icd.d)
#   IEVE_SETUP_DRY_RUN    1: print the apt-get commands instead of running them
#   and those of scripts/setup-models.sh (IEVE_MODELS_DIR, IEVE_CACHE, ...).
set -euo pipefail

say() { printf '[setup] %s\n' "$*" >&2; }

if ! command -v cargo >/dev/null 2>&1; then
  say "cargo not found: install the Rust toolchain (https://rustup.rs) and rerun"
  exit 1
fi

icd() {  # icd GLOB: whether an ICD file matching GLOB is in one of the ICD folders
  local d f
  local IFS=:
  for d in ${IEVE_VULKAN_ICD_DIRS:-/usr/share/vulkan/icd.d:/etc/vulkan/icd.d}; do
    for f in "$d"/$1; do [ -f "$f" ] && return 0; done
  done
  return 1
}
# (grep reads all: with -q it may exit first, and pipefail would count ldconfig's SIGPIPE.)
have_loader() { ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' >/dev/null; }

if icd 'nvidia*.json' && have_loader; then
  say "GPU Vulkan driver found: rendering on the GPU"
elif icd 'lvp_icd*.json' && have_loader; then
  say "Mesa lavapipe (software Vulkan) already installed"
else
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  if [ "${IEVE_SETUP_DRY_RUN:-0}" = 1 ]; then
    say "dry run: $SUDO apt-get install -y mesa-vulkan-drivers libvulkan1"
  else
    if [ -n "$SUDO" ] && ! command -v sudo >/dev/null 2>&1; then
      say "need root to apt-get install mesa-vulkan-drivers libvulkan1"; exit 1
    fi
    say "installing Mesa lavapipe (software Vulkan): apt-get install mesa-vulkan-drivers libvulkan1"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
  fi
fi

# Mesa warns when this is unset.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

# The matcher's ONNX models and the ONNX Runtime library (assets/models/).
"$(dirname "${BASH_SOURCE[0]}")/setup-models.sh"
