"""Damage campaign against the `clutch` program: random single-byte changes and truncations
of a recording, each replayed and checked with `clutch doctor`; every exit status counted.

    .venv/bin/python scripts/damage_campaign.py [--flips 300] [--cuts 100] [--duration 20] [--seed 10]

Needs the release program (`cargo build --release`, or $CLUTCH_BIN) and the Python package
in the environment (`scripts/python.sh` builds it), which reads the outputs back bit for bit.
For every damaged input it runs `clutch replay` into an output that already exists and
`clutch doctor` on the input, and on the output when one was written, then checks:

- no run panics (exit status 101, or "panicked" on stderr);
- a replay that fails leaves the existing output byte for byte as it was;
- every message of a replay's output equals the one of the intact input's replay (the output
  holds a prefix of the intact samples: nothing is changed, only cut);
- no output of a damaged input is reported healthy by `doctor`, and none carries a
  metadata record that differs from the intact replay's.

Prints the counts; exits 1 if any check failed. The numbers are reproducible for a seed.
"""

from __future__ import annotations

import argparse
import collections
import os
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import clutch


def program() -> Path:
    env = os.environ.get("CLUTCH_BIN")
    if env:
        return Path(env)
    root = Path(__file__).resolve().parents[1]
    return Path(os.environ.get("CARGO_TARGET_DIR", root / "target")) / "release" / "clutch"


def run(args: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(program()), *args], capture_output=True, text=True, timeout=600)


def is_prefix(got: clutch.Recording, want: clutch.Recording) -> bool:
    """Whether every column of `got` is the start of the same column of `want`, bit for bit."""
    n = len(got.measurements)

    def same(a: object, b: object) -> bool:
        x, y = np.asarray(a), np.asarray(b)
        if x.dtype.kind == "f":
            return x.tobytes() == y[: len(x)].tobytes()
        return bool(np.array_equal(x, y[: len(x)]))

    pairs = [(got.measurements, want.measurements)]
    if want.truth is not None:
        if got.truth is None:
            return n == 0
        pairs.append((got.truth, want.truth))
    if sorted(got.estimates) != sorted(want.estimates):
        return False
    pairs += [(got.estimates[k], want.estimates[k]) for k in want.estimates]
    for g, w in pairs:
        for field, column in g.as_dict().items():
            if len(column) != n or not same(column, w.as_dict()[field]):
                return False
    return True


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--flips", type=int, default=300)
    p.add_argument("--cuts", type=int, default=100)
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--seed", type=int, default=10)
    a = p.parse_args()
    rng = random.Random(a.seed)
    work = Path(tempfile.mkdtemp(prefix="clutch-damage-"))
    source, intact = work / "source.mcap", work / "intact.mcap"
    r = run(["simulate", "--duration", str(a.duration), "--out", str(source), "-q"])
    assert r.returncode == 0, r.stderr
    r = run(["replay", str(source), "--out", str(intact), "-q"])
    assert r.returncode == 0, r.stderr
    data = source.read_bytes()
    want = clutch.read_recording(intact)
    sentinel = b"an existing output that a failed replay must leave alone"
    counts: collections.Counter[str] = collections.Counter()
    failures: list[str] = []

    cases = [("flip", rng.randrange(len(data)), rng.randrange(1, 256)) for _ in range(a.flips)]
    cases += [("cut", rng.randrange(len(data)), 0) for _ in range(a.cuts)]
    damaged, out = work / "damaged.mcap", work / "out.mcap"
    for kind, at, xor in cases:
        bytes_ = bytearray(data)
        if kind == "flip":
            bytes_[at] ^= xor
        else:
            del bytes_[at:]
        damaged.write_bytes(bytes(bytes_))
        out.write_bytes(sentinel)
        what = f"{kind} at byte {at}" + (f" (xor {xor:#04x})" if kind == "flip" else "")
        rep = run(["replay", str(damaged), "--out", str(out), "-q"])
        doc = run(["doctor", str(damaged)])
        counts[f"{kind}: replay exit {rep.returncode}"] += 1
        counts[f"{kind}: doctor(input) exit {doc.returncode}"] += 1
        for name, r in (("replay", rep), ("doctor", doc)):
            if r.returncode == 101 or "panicked" in r.stderr:
                failures.append(f"{what}: {name} panicked: {r.stderr}")
        if out.read_bytes() == sentinel:
            counts[f"{kind}: replay wrote no output (existing one kept)"] += 1
            if rep.returncode == 0:
                failures.append(f"{what}: replay succeeded without writing")
            continue
        if rep.returncode == 0:
            # The damage went unnoticed: the output must then equal the intact replay's.
            counts[f"{kind}: replay succeeded, damage unnoticed"] += 1
        else:
            counts[f"{kind}: replay wrote the output and exit 1 (input damaged)"] += 1
        got = clutch.read_recording(out)
        if is_prefix(got, want):
            counts[f"{kind}: output messages identical to the intact replay's (prefix)"] += 1
        else:
            failures.append(f"{what}: a message of the output differs from the intact replay's")
        for name, record in got.metadata.items():
            if name not in ("clutch", "replay") and record != want.metadata.get(name):
                failures.append(f"{what}: metadata record {name} differs from the intact one")
        if got.metadata["clutch"]["epoch_ns"] != want.metadata["clutch"]["epoch_ns"]:
            failures.append(f"{what}: the output's epoch differs")
        d = run(["doctor", str(out)])
        counts[f"{kind}: doctor(output) exit {d.returncode}"] += 1
        if d.returncode == 0 and rep.returncode != 0:
            failures.append(f"{what}: doctor calls the output of a damaged input healthy")
        if d.returncode == 101 or "panicked" in d.stderr:
            failures.append(f"{what}: doctor panicked on the output")

    print(f"{a.flips} single-byte changes and {a.cuts} truncations of a {a.duration:g} s recording "
          f"({len(data)} bytes, {len(want.measurements)} samples), seed {a.seed}:")
    for key in sorted(counts):
        print(f"  {counts[key]:5d}  {key}")
    print(f"  {len(failures):5d}  failed checks")
    for f in failures[:20]:
        print(f"    {f}")
    shutil.rmtree(work)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
