#!/usr/bin/env bash
# The test command: first the style checks, which stop it at once saying what to do (`cargo
# fmt --all --check`; clippy over every target with `-D warnings`: the lints of Cargo.toml's
# `[workspace.lints]` and clippy.toml), then set-up (see scripts/setup.sh), a check of the
# set-up's fresh-machine paths (scripts/tests/setup-paths.sh, seconds), then the whole
# workspace's tests, release build (the renderer and the generators are CPU-heavy; debug builds
# test far slower), then the Python package's (built into a venv by scripts/setup-python.sh;
# pytest, python/tests/, ~30 s), then the trainers' (python/train/tests/, in the training
# environment of scripts/setup-train.sh: the export environment's torch; ~15 s).
set -euo pipefail
cd "$(dirname "$0")/.."
fail() { printf '[test] %s\n' "$*" >&2; exit 1; }
command -v cargo >/dev/null 2>&1 ||
  fail "cargo not found: install the Rust toolchain (https://rustup.rs) and rerun"
for tool in fmt clippy; do
  if ! cargo "$tool" --version >/dev/null 2>&1; then
    # A toolchain installed with rustup's minimal profile lacks them: add them where rustup is.
    if command -v rustup >/dev/null 2>&1; then
      rustup component add rustfmt clippy >&2 || true
    fi
    cargo "$tool" --version >/dev/null 2>&1 ||
      fail "cargo $tool not found: rustup component add rustfmt clippy"
  fi
done
cargo fmt --all --check ||
  fail "not formatted as rustfmt formats it (the diff above): run \`cargo fmt --all\`"
cargo clippy --release --locked --workspace --all-targets -- -D warnings ||
  fail "clippy's warnings above (Cargo.toml's [workspace.lints], clippy.toml): fix them, or" \
    "put #[expect(clippy::LINT, reason = \"why the code is right\")] on the item"
source scripts/setup.sh
scripts/tests/setup-paths.sh
cargo test --workspace --release --locked "$@"
python=$(scripts/setup-python.sh)
"$python" -m pytest -q -p no:cacheprovider python/tests
train=$(IEVE_REUSE_WHEEL=1 scripts/setup-train.sh)
"$train" -m pytest -q -p no:cacheprovider -W ignore::DeprecationWarning python/train/tests
# CI (root, CI=true): the Slurm job array of scripts/slurm/bench.sbatch on a one-node cluster,
# merged and compared with a single-machine run (about 4 minutes; by hand: see that script).
if [[ "${CI:-}" == true && "$(id -u)" -eq 0 ]]; then
  scripts/slurm/test-cluster.sh
fi
