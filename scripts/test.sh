#!/usr/bin/env bash
# The whole test suite, from a fresh machine: installs what it needs (Rust components and
# the thumbv7em target here; scripts/embedded.sh installs QEMU and the Arm C compiler,
# scripts/python.sh creates
# .venv with its tools), then runs formatting, lints, every Rust test, the no_std builds,
# an out-of-tree firmware made with `cargo add` (scripts/firmware_by_cargo_add.sh),
# the no-panic proof, the Rust and C firmware under QEMU, the C interface on the host
# (scripts/ffi.sh), the Python suite and a recording read by
# Foxglove's reader (scripts/foxglove.sh, Node.js). CI (.ci/run) calls
# exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "toolchain: rustfmt, clippy, thumbv7em-none-eabihf"
rustup component add rustfmt clippy >/dev/null
rustup target add thumbv7em-none-eabihf >/dev/null

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (warnings denied)"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo test (optimised test profile)"
cargo test --workspace

step "no_std builds for thumbv7em-none-eabihf"
cargo build -p clutch-model --no-default-features --target thumbv7em-none-eabihf
cargo build -p clutch-observer --target thumbv7em-none-eabihf

step "firmware by cargo add: an out-of-tree no_std crate with clutch-observer as its only dependency"
./scripts/firmware_by_cargo_add.sh

step "no reachable panic in Observer::update (link-time proof, f32 and f64)"
cargo build --profile nopanic -p clutch-observer --features panic-proof --example no_panic
./target/nopanic/examples/no_panic

step "embedded: f32 observer on an emulated Cortex-M4F (QEMU), bit-identical to the host; the C firmware too"
./scripts/embedded.sh

step "ffi: the C interface on the host (static library, host C test, the README's example)"
./scripts/ffi.sh

step "python: the package in its own virtual environment (.venv), stubtest, pytest"
./scripts/python.sh

step "foxglove: a recording through Foxglove's reader and protobuf decoder (Node.js)"
./scripts/foxglove.sh

step "tiers: the observer core depends on neither pyo3 nor mcap"
if cargo tree -p clutch-observer -e normal | grep -E '\b(pyo3|mcap|std)\b'; then
  echo "clutch-observer pulls in a std-only dependency" >&2
  exit 1
fi

printf '\nall checks passed\n'
