#!/usr/bin/env bash
# A recording read the way Foxglove reads it: @mcap/core's indexed reader and protobufjs
# decoding each message from the FileDescriptorSet in its schema (scripts/foxglove/read.mjs,
# pinned in its package-lock.json). Installs Node.js from Debian if it is missing.
# scripts/test.sh calls it.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "foxglove: Node.js and the pinned reader packages"
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  if [ "$(id -u)" -eq 0 ]; then apt-get update -qq && apt-get install -y -qq nodejs npm >/dev/null
  else sudo apt-get update -qq && sudo apt-get install -y -qq nodejs npm >/dev/null; fi
fi
(cd scripts/foxglove && npm ci --silent --no-audit --no-fund)

step "foxglove: a simulated recording with six observers, read by the Foxglove stack"
exe=target/debug/clutch
[ -x "$exe" ] || cargo build --quiet --bin clutch
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$exe" reproduce --duration 3 --out-dir "$work" --quiet >/dev/null
node scripts/foxglove/read.mjs "$work/realistic.mcap" | cut -c1-160
