#!/usr/bin/env bash
# What a firmware engineer does with clutch-observer and nothing else: a fresh
# `#![no_std] #![no_main]` crate outside the workspace, one `cargo add --path`, one
# `cargo build --target thumbv7em-none-eabihf`. It fails if the observer's public API
# needs a second dependency (clutch-model's `Duties`, `Params`, `Real`) or if the one
# dependency line pulls in std. The crate lives in a temp folder; its build goes to
# target/firmware-by-cargo-add, so nothing stale from the workspace build is reused.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
target="thumbv7em-none-eabihf"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
export CARGO_TARGET_DIR="$repo/target/firmware-by-cargo-add"

cd "$work"
cargo new --quiet --vcs none --bin ecu-firmware
cd ecu-firmware
# The workspace's lock file pins the versions the workspace is tested with (and that
# are already downloaded); cargo drops the entries this crate does not use.
cp "$repo/Cargo.lock" Cargo.lock
cargo add --quiet --path "$repo/crates/clutch-observer"

# The Cortex-M4F column of the README's memory table, checked on the target at compile
# time below.
bytes() { sed -n "s/^| \`$1\` | \([0-9]*\) | .*|$/\1/p" "$repo/crates/clutch-observer/README.md"; }
observer_f32="$(bytes 'Observer<f32>')"
state_f32="$(bytes 'ObserverState<f32>')"
observer_f64="$(bytes 'Observer<f64>')"
[[ -n "$observer_f32" && -n "$state_f32" && -n "$observer_f64" ]] || {
  echo "crates/clutch-observer/README.md lost its memory table" >&2
  exit 1
}

cat > src/main.rs <<'RS'
//! A firmware that names only `clutch_observer`: the observer in f32, one update per
//! 1 ms sample from the position sensor and the two valve duties.
#![no_std]
#![no_main]

use clutch_observer::{Config, Duties, Observer, ObserverState, Params, Real, Sample};

// The memory the crate README states for the Cortex-M4F, on the target.
const _: () = assert!(core::mem::size_of::<Observer<f32>>() == OBSERVER_F32);
const _: () = assert!(core::mem::size_of::<ObserverState<f32>>() == STATE_F32);
const _: () = assert!(core::mem::size_of::<Observer<f64>>() == OBSERVER_F64);

/// The ECU's panic handler (the observer itself has none reachable from `update`).
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// A stand-in for the ADC and the PWM registers.
fn read_sample<T: Real>(k: u16) -> Sample<T> {
    Sample { position: T::from_f64(1e-5 * f64::from(k)), duties: Duties { supp: T::from_f64(0.6), ex: T::ZERO } }
}

#[unsafe(no_mangle)]
pub extern "C" fn _start() -> ! {
    let params: Params<f32> = Params::default();
    let config = Config { params, ..Config::<f32>::default() };
    let Ok(mut observer) = Observer::<f32>::new(config, Sample { position: 0.0, duties: Duties::CLOSED }) else {
        loop {}
    };
    let mut k = 1u16;
    loop {
        let est = observer.update(&read_sample(k));
        // Keep the estimate alive, as a CAN frame would.
        core::hint::black_box(est.p_hat_a);
        k = k.wrapping_add(1);
    }
}
RS
printf 'const OBSERVER_F32: usize = %s;\nconst STATE_F32: usize = %s;\nconst OBSERVER_F64: usize = %s;\n' \
  "$observer_f32" "$state_f32" "$observer_f64" >>src/main.rs

echo "Cargo.toml after cargo add:"
sed -n '/\[dependencies\]/,$p' Cargo.toml
# The build below would fail on std too; this says which crate asked for it.
if cargo tree --target "$target" -e normal,features | grep -F 'feature "std"'; then
  echo "the one dependency line enables a std feature (above)" >&2
  exit 1
fi
cargo build --release --target "$target"

# The crate README's example, as written, with only this dependency (on the host: it
# returns a Result from main). A doctest would not show it: doctests see clutch-model too.
mkdir -p examples
{
  echo 'fn main() -> Result<(), clutch_observer::ConfigError> {'
  awk '/^## Example/ {on = 1} on && /^```rust/ {code = 1; next} code && /^```/ {exit} code' \
    "$repo/crates/clutch-observer/README.md" | sed 's/^# Ok::<(), clutch_observer::ConfigError>(())$/Ok(())/'
  echo '}'
} >examples/readme.rs
grep -q 'Observer::new' examples/readme.rs || { echo "no example found in the crate README" >&2; exit 1; }
cargo run --quiet --release --example readme
echo "the crate README's example ran"
ls -l "$CARGO_TARGET_DIR/$target/release/ecu-firmware"
echo "firmware built with clutch-observer as its only dependency"
