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
#     update, and no panic path from the f64 one (call graph of the linked firmware),
#   - the C firmware (embedded/c: the C interface's static library for the same target,
#     linked by arm-none-eabi-gcc) gives the same bits on the same data, its updates cost
#     within 5 % of the Rust firmware's instructions measured in the same run, and no
#     export of the library reaches a panic path except construction's known one (below).
# Installs what it needs (Rust target, llvm-tools, qemu-system-arm, gcc-arm-none-eabi and
# libnewlib-arm-none-eabi from Debian if missing).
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

step "tools: $target, llvm-tools, qemu-system-arm, arm-none-eabi-gcc"
rustup target add "$target" >/dev/null 2>&1
rustup component add llvm-tools >/dev/null 2>&1
tools="$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/^host: //p')/bin"
objdump="$tools/llvm-objdump"
[[ -x $objdump ]] || { echo "llvm-objdump not found in $tools" >&2; exit 1; }
# Debian packages by the command they provide.
missing=()
command -v qemu-system-arm >/dev/null || missing+=(qemu-system-arm)
command -v arm-none-eabi-gcc >/dev/null || missing+=(gcc-arm-none-eabi)
[[ -d /usr/lib/arm-none-eabi/newlib ]] || missing+=(libnewlib-arm-none-eabi)
if [[ ${#missing[@]} -ne 0 ]]; then
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo=sudo
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
qemu-system-arm --version | head -1
arm-none-eabi-gcc --version | head -1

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
    echo "# samples of embedded/data/samples.bin (Scenario::realistic() with injected faults, Config::default():"
    echo "# 5 Euler sub-steps per sample); f32 (hardware FPU) and f64 (software floating point)."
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

step "C firmware (embedded/c): the C interface's static library for $target, linked by arm-none-eabi-gcc"
# The library is built in the root workspace (its `ffi` profile: panic = abort, fat LTO),
# into the root target directory; the lock files of both workspaces pin the same libm and
# nalgebra, and the comparison below would show it if they did not.
root_target="$(cd .. && pwd)/target"
(cd .. && CARGO_TARGET_DIR="$root_target" cargo build --quiet --profile ffi -p clutch-observer-ffi --target "$target")
lib="$root_target/$target/ffi/libclutch_observer_ffi.a"
c_elf="$CARGO_TARGET_DIR/clutch-c-firmware.elf"
c_defines=()
[[ $paper -eq 1 ]] && c_defines=(-DREPLAY_PAPER)
# The flags of an M4F product: hard float, single-precision FPU. Data through the
# assembler's include path (c/data.S).
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -std=c11 -O2 -g \
  -Wall -Wextra -Werror -ffreestanding -ffunction-sections -fdata-sections "${c_defines[@]}" \
  -I../crates/clutch-observer-ffi/include -Ic -Wa,-I,data \
  c/firmware.c c/replay.c c/startup.c c/data.S \
  -nostartfiles -T c/link.ld -Wl,--gc-sections -Wl,-z,noexecstack -Wl,-Map,"$CARGO_TARGET_DIR/clutch-c-firmware.map" \
  "$lib" -lgcc -o "$c_elf"
c_out="$CARGO_TARGET_DIR/c-firmware.out"
rc=0
timeout 300 "${qemu[@]}" -kernel "$c_elf" >"$c_out" || rc=$?
cat "$c_out"
[[ $rc -eq 0 ]] || fail "the C firmware exited with status $rc (mismatch, fault or timeout)"
for run in "${runs[@]}"; do
  grep -q "^BITEXACT c-$run " "$c_out" || fail "no bit-exact result for the C firmware's $run"
done
# The C update against the Rust one of this run: within 5 % (issue 25).
c_tolerance=5
for run in full reduced; do
  for key in mean max; do
    c=$(sed -n "s/^ICOUNT c-$run .*\b$key=\([0-9]*\).*/\1/p" "$c_out")
    r=${measured[${run}_$key]:-}
    if [[ -z $c || -z $r ]]; then
      fail "no instruction count ($key) for the C or the Rust $run run"
    elif ((c * 100 > r * (100 + c_tolerance))); then
      fail "C $run $key = $c instructions, more than $c_tolerance % over the Rust firmware's $r"
    else
      awk -v c="$c" -v r="$r" -v n="$run $key" 'BEGIN { printf "C %s = %d instructions, Rust %d (%+.1f %%)\n", n, c, r, 100 * (c - r) / r }'
    fi
  done
done
# What the library puts into the linked image (input sections from the archive, by the
# linker map), beside the image as a whole (which holds 1.4 MB of recorded data).
awk '
  function hex(s, i, v) { v = 0; s = tolower(substr(s, 3)); for (i = 1; i <= length(s); i++) v = v * 16 + index("0123456789abcdef", substr(s, i, 1)) - 1; return v }
  /^\.[A-Za-z_.]+/ { out = $1 }
  out !~ /^\.(text|rodata|ARM\.exidx|data|bss)$/ { next }
  /libclutch_observer_ffi\.a\(/ && $0 ~ /0x[0-9a-f]+ +0x[0-9a-f]+/ {
    n = split($0, f, " "); for (i = 1; i < n; i++) if (f[i] ~ /^0x/ && f[i + 1] ~ /^0x/) { size = hex(f[i + 1]); break }
    if (out == ".bss") bss += size; else if (out == ".data") data += size; else text += size
  }
  END { printf "library in the C firmware: text %d, data %d, bss %d bytes\n", text, data, bss }
' "$CARGO_TARGET_DIR/clutch-c-firmware.map"
arm-none-eabi-size "$c_elf"
# No export reaches a panic or an indirect branch, and the float update no f64 routine.
# The one known exception: construction solves the load basis with nalgebra's LU
# (clutch_model::load::solve3), whose dimension assertions the optimiser keeps although
# they hold for a 3x3 matrix; any other panic path fails.
c_dis="$CARGO_TARGET_DIR/c-firmware.dis"
"$objdump" -d --no-show-raw-insn "$c_elf" >"$c_dis"
reach "$c_dis" clutch_observer_update | tail -1 || fail "clutch_observer_update reaches f64 soft-float, panic or indirect code (above)"
exports=$(sed -n 's/^[a-z_ ]*\*\{0,1\}\(clutch_[a-z0-9_]*\)(.*/\1/p' ../crates/clutch-observer-ffi/include/clutch_observer.h)
[[ $(wc -w <<<"$exports") -ge 18 ]] || fail "found only $(wc -w <<<"$exports") functions in the header"
known=0
for f in $exports; do
  if ! grep -q "<$f>:" "$c_dis"; then
    fail "$f is not in the C firmware: it must call every function of the header"
    continue
  fi
  found=$(reach --allow-f64 "$c_dis" "$f" | grep -E '^(panic path reachable|indirect branch)' || true)
  problems=$(grep -vE '^panic path reachable: .* -> clutch_model::load::solve3 -> _RNvNtC[A-Za-z0-9_]*core9panicking[0-9a-z_]*$' <<<"$found" || true)
  [[ -z $problems ]] || fail "$f reaches: $problems"
  [[ -z $found ]] || known=$((known + 1))
done
echo "call graph: $(wc -w <<<"$exports") exported functions, no panic path and no indirect branch but construction's" \
  "(in clutch_model::load::solve3, reached from $known of them)"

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
    "%.1f %% of the 1 ms sample; reduced order %d; f64 (soft-float) %d = %.0f us; " \
    "bit-identical over %d samples (full and reduced, f32 and f64)\n",
    mean, max, us, usmax, us / 10, rmean, dmean, dmean / 168, n
}'
