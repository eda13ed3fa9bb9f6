#!/usr/bin/env bash
# Idempotent set-up shared by scripts/main.sh and scripts/test.sh. Sourced, not run.
# Installs (only when missing):
#   - Vulkan loader + Mesa lavapipe (software Vulkan) via apt, unless a GPU Vulkan driver is
#     already installed (then the renderer uses the GPU).
#   - the matcher's ONNX models and ONNX Runtime (scripts/setup-models.sh).
# Needs: cargo (the Rust toolchain of the machine).
set -euo pipefail

say() { printf '[setup] %s\n' "$*" >&2; }

if ! command -v cargo >/dev/null 2>&1; then
  say "cargo not found: install the Rust toolchain (https://rustup.rs) and rerun"
  exit 1
fi

have_icd() { ls /usr/share/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json >/dev/null 2>&1; }
have_loader() { ldconfig -p 2>/dev/null | grep -q 'libvulkan\.so\.1'; }
gpu_icd() { ls /usr/share/vulkan/icd.d/nvidia*.json /etc/vulkan/icd.d/nvidia*.json >/dev/null 2>&1; }

if gpu_icd && have_loader; then
  say "GPU Vulkan driver found: rendering on the GPU"
elif have_loader && ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  say "Mesa lavapipe (software Vulkan) already installed"
else
  if [ "$(id -u)" -ne 0 ] && ! command -v sudo >/dev/null 2>&1; then
    say "need root to apt-get install mesa-vulkan-drivers libvulkan1"; exit 1
  fi
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  say "installing Mesa lavapipe (software Vulkan): apt-get install mesa-vulkan-drivers libvulkan1"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
fi

# Mesa warns when this is unset.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

# The matcher's ONNX models and the ONNX Runtime library (assets/models/).
"$(dirname "${BASH_SOURCE[0]}")/setup-models.sh"
