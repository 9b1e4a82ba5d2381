#!/usr/bin/env bash
# The C interface on the host (issue 25; crates/clutch-observer-ffi/README.md): builds the
# static library for x86-64 (profile `ffi`), checks that it links no std, compiles the host
# C test (embedded/c/host.c) and the README's C example against it with the system C
# compiler, warnings as errors, and runs both. The test replays embedded/data bit for bit
# (the data scripts/embedded.sh regenerates; generated here if missing) and feeds every
# kind of bad input. The Cortex-M4F side (the same library for thumbv7em-none-eabihf in a
# C firmware under QEMU) is part of scripts/embedded.sh. The header comparison is a Rust
# test (crates/clutch-observer-ffi/tests/header.rs). scripts/test.sh calls this script.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> ffi: %s\n' "$*"; }
cc=${CC:-cc}
crate=crates/clutch-observer-ffi
out=target/c-host
mkdir -p "$out"

step "static library for the host (profile ffi)"
cargo build --quiet --profile ffi -p clutch-observer-ffi
lib=target/ffi/libclutch_observer_ffi.a
ls -l "$lib" | awk '{ print $5 " bytes: " $NF }'
# no_std: nothing of the standard library in the archive (profile ffi aborts on panic,
# so the crate does not link std; see its lib.rs).
if nm -C "$lib" 2>/dev/null | grep -q ' std::'; then
  echo "the static library contains std symbols: it must be no_std in profile ffi" >&2
  exit 1
fi

if ! [[ -f embedded/data/expected-full.bin && -f embedded/data/expected-reduced-f64.bin ]]; then
  step "test data (embedded/data), as scripts/embedded.sh makes them"
  (cd embedded && cargo run --quiet --release -p clutch-embedded-gen --bin gen -- --out data)
fi

cflags=(-std=c11 -O2 -Wall -Wextra -Werror -pedantic -Wconversion -I"$crate/include")

step "host C test: the recorded sequence bit for bit, bad input by its codes"
"$cc" "${cflags[@]}" -Iembedded/c embedded/c/host.c embedded/c/replay.c "$lib" -lm -o "$out/host"
"$out/host" embedded/data

step "the README's C example"
# The first ```c block of the crate README, compiled and run as it stands.
awk '/^```c$/ { inside = 1; next } inside && /^```$/ { exit } inside' "$crate/README.md" >"$out/example.c"
[[ -s $out/example.c ]] || { echo "no C example in $crate/README.md" >&2; exit 1; }
"$cc" "${cflags[@]}" "$out/example.c" "$lib" -o "$out/example"
"$out/example"
