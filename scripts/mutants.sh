#!/usr/bin/env bash
# Mutation testing (cargo-mutants) of the observer core and the model's physics: every
# mutant of the listed files must be caught by the tests, or be listed as equivalent with
# its reason in docs/testing.md. Not part of ./scripts/test.sh: a full campaign takes about 1.5 h
# on 2 cores (each mutant rebuilds and tests); run it before the note of any change to
# these files.
#
# Two stages, as each mutant's cost is its build: first each crate's own tests (a rebuild
# of that crate alone), then, for the mutants that survive them, the integration tests that
# exercise the files (a rebuild of the workspace). Results: target/mutants/<stage>/mutants.out
# (caught.txt, missed.txt, unviable.txt, outcomes.json).
#
#   scripts/mutants.sh observer [FILE...]   # default: the observer core's files, its least squares too
#   scripts/mutants.sh model [FILE...]      # default: valve.rs, load.rs, friction.rs, truth.rs
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
version="27.1.0"
if ! cargo mutants --version 2>/dev/null | grep -q "$version"; then
  cargo install --locked "cargo-mutants@$version"
fi

group="${1:-observer}"
shift || true
case "$group" in
  observer)
    package=clutch-observer
    default=(observer/shared.rs observer/scheme.rs projection.rs gating.rs dead_zone.rs leakage.rs regression.rs ring.rs)
    # The saved state's serialised form (gating.rs) is compiled only with serde.
    features=(--features serde)
    # The integration tests that drive the observer core.
    integration=(--test observer --test lyapunov --test boundedness --test adaptation --test bad_input)
    ;;
  model)
    package=clutch-model
    features=()
    default=(valve.rs load.rs friction.rs truth.rs)
    # The physics checks (crates/clutch-model/tests/model.rs) are the crate's own and run
    # in stage one; these are the workspace's closed loops over the plant.
    integration=(--test summation --test tracking)
    ;;
  *)
    echo "usage: scripts/mutants.sh observer|model [FILE...] (files relative to the crate's src/)" >&2
    exit 2
    ;;
esac
files=("$@")
[[ ${#files[@]} -gt 0 ]] || files=("${default[@]}")
args=()
for f in "${files[@]}"; do
  args+=(--file "crates/$package/src/$f")
done

mkdir -p "target/mutants/$group-crate"
out="target/mutants/$group-crate"
start=$(date +%s)
echo "== stage 1: $package's own tests over ${files[*]}"
# cargo-mutants exits non-zero when mutants are missed; that is the result, not a failure.
cargo mutants --package "$package" "${args[@]}" "${features[@]}" --test-workspace=false --output "$out" --jobs 1 || true
# Stage 2: each survivor's diff applied to a copy of the tree, the crate's tests and the
# integration tests run on it (cargo-mutants 27.1 runs only the mutated package's tests
# whatever --test-package says, so this stage applies its diffs itself).
stage2="target/mutants/$group-integration"
rm -rf "$stage2" && mkdir -p "$stage2"
: > "$stage2/caught.txt"; : > "$stage2/missed.txt"
survivors=$(python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
for o in d["outcomes"]:
    m = o["scenario"]
    if isinstance(m, dict) and o["summary"] == "MissedMutant":
        print(m["Mutant"]["name"] + "\t" + o["diff_path"] + "\t" + m["Mutant"]["file"])
' "$out/mutants.out/outcomes.json")
if [[ -n "$survivors" ]]; then
  echo "== stage 2: $(printf '%s\n' "$survivors" | wc -l) survivors against the integration tests"
  copy="$(mktemp -d)"
  trap 'rm -rf "$copy"' EXIT
  git ls-files -z | (cd "$repo" && xargs -0 cp --parents -t "$copy")
  export CARGO_TARGET_DIR="$repo/target/mutants/stage2-target"
  while IFS=$'\t' read -r name diff file; do
    # The diffs name the file in their first line only (`+++` holds the mutation).
    patch -s "$copy/$file" < "$repo/$out/mutants.out/$diff"
    if (cd "$copy" && cargo test -q --package "$package" --package clutch --lib "${integration[@]}" > /dev/null 2>&1); then
      echo "MISSED   $name"; echo "$name" >> "$stage2/missed.txt"
    else
      echo "caught   $name"; echo "$name" >> "$stage2/caught.txt"
    fi
    patch -s -R "$copy/$file" < "$repo/$out/mutants.out/$diff"
  done <<< "$survivors"
fi
echo "== took $(( $(date +%s) - start )) s"
d="$out/mutants.out"
echo "stage 1 (the crate's tests): caught $(wc -l < "$d/caught.txt"), missed $(wc -l < "$d/missed.txt"), unviable $(wc -l < "$d/unviable.txt")"
echo "stage 2 (with the integration tests): caught $(wc -l < "$stage2/caught.txt"), missed $(wc -l < "$stage2/missed.txt")"
[[ -s "$stage2/missed.txt" ]] && { echo "surviving mutants:"; cat "$stage2/missed.txt"; }
exit 0
