#!/usr/bin/env bash
# The embedded proof of issue 6 (embedded/README.md): clutch-observer built for a
# Cortex-M4F (thumbv7em-none-eabihf) and run under QEMU (mps2-an386) on a recorded sample
# sequence. Fails unless
#   - the regenerated test data matches embedded/data/SHA256SUMS (a change of the
#     simulator or of the host f32 results is noticed; `--bless` records the new ones),
#   - every firmware estimate, full and reduced order, f32 and f64, is bit-identical to
#     the host's,
#   - the instructions per update stay within 10 % of embedded/icount.txt (`--bless`
#     records the new counts),
#   - no double-precision soft-float routine and no panic path is reachable from the f32
#     update, and no panic path from the f64 one (call graph of the linked firmware).
# Installs what it needs (Rust target, llvm-tools, qemu-system-arm from Debian if missing).
# scripts/test.sh calls it; it can also run alone: `scripts/embedded.sh [--bless]`.
# `scripts/embedded.sh --paper` runs the same checks for `Config::paper()` instead of the
# default (the bit-exact check against the host included) and prints its counts; it
# compares them with nothing, and leaves embedded/data as it found it.
set -euo pipefail
cd "$(dirname "$0")/../embedded"

bless=0
paper=0
case "${1:-}" in
  "") ;;
  --bless) bless=1 ;;
  --paper) paper=1 ;;
  *) echo "usage: $0 [--bless | --paper]" >&2; exit 2 ;;
esac
# The configuration both the generator and the firmware run (clutch_embedded_record::config).
features=()
if [[ $paper -eq 1 ]]; then
  features=(--features clutch-embedded-record/paper)
  # The paper's data overwrite embedded/data for the run; put the default's back at exit.
  trap 'cargo run --quiet --release -p clutch-embedded-gen --bin gen -- --out data >/dev/null' EXIT
fi

# Same as the runner in embedded/.cargo/config.toml. -icount shift=7: 128 ns of virtual
# time per instruction, so SysTick (25 MHz) counts instructions exactly (counter.rs).
qemu=(qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none
  -semihosting-config enable=on,target=native -icount shift=7,align=off,sleep=off)
target=thumbv7em-none-eabihf
# Its own target directory: no contention with the root workspace's build lock.
export CARGO_TARGET_DIR="$PWD/target"
bin="$CARGO_TARGET_DIR/$target/release"
# The f32 image (the product) and the f64 image (soft-float, for comparison).
images=(clutch-firmware clutch-firmware-f64)
runs=(full reduced full-f64 reduced-f64)
# Tolerance on the instruction count, percent (issue 6).
tolerance=10

step() { printf '\n==> embedded: %s\n' "$*"; }
failures=()
fail() {
  echo "FAIL: $*" >&2
  failures+=("$*")
}

step "tools: $target, llvm-tools, qemu-system-arm"
rustup target add "$target" >/dev/null 2>&1
rustup component add llvm-tools >/dev/null 2>&1
tools="$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/^host: //p')/bin"
objdump="$tools/llvm-objdump"
[[ -x $objdump ]] || { echo "llvm-objdump not found in $tools" >&2; exit 1; }
if ! command -v qemu-system-arm >/dev/null; then
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo=sudo
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends qemu-system-arm >/dev/null
fi
qemu-system-arm --version | head -1

step "test data: Scenario::realistic() through the host f32 observer"
cargo run --quiet --release -p clutch-embedded-gen --bin gen "${features[@]}" -- --out data
if [[ $paper -eq 1 ]]; then
  echo "Config::paper(): the data are the paper's, not compared with data/SHA256SUMS"
elif [[ $bless -eq 1 ]]; then
  (cd data && sha256sum samples.bin expected-*.bin >SHA256SUMS)
  echo "recorded data/SHA256SUMS"
elif ! (cd data && sha256sum --check --quiet SHA256SUMS); then
  fail "the regenerated data differ from embedded/data/SHA256SUMS: the simulator or the host f32 results" \
    "changed. If intended, run scripts/embedded.sh --bless and commit embedded/data (the firmware" \
    "check below uses the new data either way)"
fi

step "firmware: release build for $target"
cargo build --quiet --release -p clutch-firmware --target "$target" "${features[@]}"

step "firmware under QEMU"
out="$CARGO_TARGET_DIR/firmware.out"
: >"$out"
for image in "${images[@]}"; do
  rc=0
  timeout 300 "${qemu[@]}" -kernel "$bin/$image" >>"$out" || rc=$?
  [[ $rc -eq 0 ]] || fail "$image exited with status $rc (mismatch, panic, fault or timeout)"
done
cat "$out"
for run in "${runs[@]}"; do
  grep -q "^BITEXACT $run " "$out" || fail "no bit-exact result for $run"
done

step "instructions per update against embedded/icount.txt (+$tolerance % allowed)"
field() { # field RUN KEY: KEY=value of the ICOUNT line of RUN
  sed -n "s/^ICOUNT $1 .*\b$2=\([0-9]*\).*/\1/p" "$out"
}
recorded() { # recorded NAME: the value recorded in icount.txt
  awk -v k="$1" '$1 == k { print $2 }' icount.txt 2>/dev/null
}
declare -A measured
keys=()
for run in "${runs[@]}"; do
  for key in mean max; do
    k="${run//-/_}_$key"
    keys+=("$k")
    measured[$k]=$(field "$run" "$key")
    [[ -n ${measured[$k]} ]] || fail "no instruction count ($key) for $run"
  done
done
if [[ $paper -eq 1 ]]; then
  for k in "${keys[@]}"; do echo "Config::paper(): $k = ${measured[$k]:-?} instructions"; done
  keys=()
elif [[ $bless -eq 1 && ${#failures[@]} -eq 0 ]]; then
  {
    echo "# Instructions per Observer::update on a Cortex-M4F: QEMU 'mps2-an386' with -icount, counted"
    echo "# with SysTick (embedded/firmware/src/counter.rs), mean and max over the $(field full updates)"
    echo "# samples of embedded/data/samples.bin (Scenario::realistic() with injected faults, 10 Euler"
    echo "# sub-steps per sample, Config::default()); f32 (hardware FPU) and f64 (software floating point)."
    echo "# scripts/embedded.sh fails if a measured value exceeds its recorded one by more than"
    echo "# $tolerance %; 'scripts/embedded.sh --bless' rewrites this file."
    for k in "${keys[@]}"; do echo "$k ${measured[$k]}"; done
  } >icount.txt
  echo "recorded icount.txt"
fi
for k in "${keys[@]}"; do
  m=${measured[$k]:-}
  r=$(recorded "$k")
  if [[ -z $r ]]; then
    fail "embedded/icount.txt records no $k (run scripts/embedded.sh --bless)"
  elif [[ -n $m ]]; then
    if ((m * 100 > r * (100 + tolerance))); then
      fail "$k = $m instructions, more than $tolerance % over the recorded $r"
    else
      echo "$k = $m instructions (recorded $r)"
      if ((m * 100 < r * (100 - tolerance))); then
        echo "  $k fell by more than $tolerance %: record it with scripts/embedded.sh --bless"
      fi
    fi
  fi
done

step "call graph: no f64 soft-float routine and no panic reachable from the f32 update"
dis="$CARGO_TARGET_DIR/firmware.dis"
reach() { cargo run --quiet --release -p clutch-embedded-gen --bin reach -- "$@"; }
"$objdump" -d --no-show-raw-insn "$bin/clutch-firmware" >"$dis"
reach "$dis" observer_update_f32 || fail "observer_update_f32 reaches f64 soft-float, panic or indirect code (above)"
# The host never fuses a multiply and an add; neither may the firmware (vmla/vmls are
# not fused on the M4F: the product is rounded first).
if grep -qE $'\tv(fma|fms|fnma|fnms)' "$dis"; then
  fail "the f32 image contains fused multiply-add instructions (vfma/vfms): results can differ from the host"
fi
# Control: construction validates in f64 (and clutch-model solves the load basis in f64),
# so the same tool must find f64 routines there; if it does not, it is not seeing calls.
if reach "$dis" observer_new_f32 >"$CARGO_TARGET_DIR/reach-new.txt"; then
  fail "the call-graph tool found nothing wrong below observer_new_f32, which uses f64: it cannot be trusted"
else
  echo "control: construction (observer_new_f32) reaches" \
    "$(grep -c '^f64 soft-float routine reachable' "$CARGO_TARGET_DIR/reach-new.txt") f64 soft-float routines, as expected"
fi
"$objdump" -d --no-show-raw-insn "$bin/clutch-firmware-f64" >"$CARGO_TARGET_DIR/firmware-f64.dis"
if reach --allow-f64 "$CARGO_TARGET_DIR/firmware-f64.dis" observer_update_f64 >"$CARGO_TARGET_DIR/reach-f64.txt"; then
  tail -1 "$CARGO_TARGET_DIR/reach-f64.txt"
else
  grep -v '^reachable from' "$CARGO_TARGET_DIR/reach-f64.txt"
  fail "observer_update_f64 reaches panic or indirect code (above)"
fi

if [[ ${#failures[@]} -ne 0 ]]; then
  printf '\nembedded: %d check(s) failed:\n' "${#failures[@]}" >&2
  printf '  - %s\n' "${failures[@]}" >&2
  exit 1
fi
n=$(($(field full updates) + 1))
awk -v mean="${measured[full_mean]}" -v max="${measured[full_max]}" -v n="$n" \
  -v rmean="${measured[reduced_mean]}" -v dmean="${measured[full_f64_mean]}" 'BEGIN {
  us = mean / 168; usmax = max / 168
  printf "\nM4F: %d instructions per update (mean), max %d; %.1f us at 168 MHz (max %.1f us, 1 instruction per cycle): " \
    "%.1f %% of the 1 ms sample, %.2f us per 0.1 ms sub-step; reduced order %d; f64 (soft-float) %d = %.0f us; " \
    "bit-identical over %d samples (full and reduced, f32 and f64)\n",
    mean, max, us, usmax, us / 10, us / 10, rmean, dmean, dmean / 168, n
}'
