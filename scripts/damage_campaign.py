"""Damage campaign against the `clutch` program: random single-byte changes and truncations
of recordings of several writers, CRC-consistent edits of the summary, and fleet summary
paths that name an input or an output; every exit status counted.

    .venv/bin/python scripts/damage_campaign.py [--flips 300] [--cuts 100] [--duration 20] [--seed 10]

Needs the release program (`cargo build --release`, or $CLUTCH_BIN) and the Python package
in the environment (`scripts/python.sh` builds it), which reads the outputs back bit for bit.

The files damaged (each replayed intact first, for the reference):

- `ours`: a recording of `clutch simulate` (protobuf, every CRC written);
- `ours-zero-crc`: the same with every CRC field set to 0 (chunks, data end, summary), as a
  writer without CRCs would leave them: the reader must still notice what it can, and say
  that the rest could not be checked;
- `official-proto3`: the same messages rewritten by the official Python writer under a proto3
  schema (fields equal to 0 left out, chunk CRCs only, as that writer does by default);
- `official-nostats`: proto3 again, without a statistics record, summary offsets or any CRC
  (`enable_crcs=False`).

For every damaged input it runs `clutch replay` into an output that already exists and
`clutch doctor` on the input, and on the output when one was written, then checks:

- no run panics (exit status 101, or "panicked" on stderr);
- a replay that fails leaves the existing output byte for byte as it was, and what it kept
  goes beside it (`<stem>.damaged.mcap`);
- every message of a replay's output equals the one of the intact input's replay (the output
  holds a prefix of the intact samples: nothing is changed, only cut);
- a replay that succeeds with an output other than the intact one ("a silent change") is a
  failure unless the input stores no CRC at all and replay said so on stderr;
- no output of a damaged input is reported healthy by `doctor`, and none carries a
  metadata record that differs from the intact replay's.

CRC-consistent summary edits (`--summary-edits`): a byte of the summary section of `ours`
changed and the footer's CRC recomputed. `doctor` must report it unless the official indexed
reader still reads every message as before (then the edit is harmless to every reader).

Fleet summary paths: `replay --out-dir` with `--summary`/`--json` naming an input, an output
or each other under other spellings and links: each must exit non-zero with nothing changed.

Prints the counts; exits 1 if any check failed. The numbers are reproducible for a seed.
"""

from __future__ import annotations

import argparse
import collections
import os
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from google.protobuf import descriptor_pb2, message_factory
from mcap.reader import make_reader
from mcap.writer import Writer

import clutch


def program() -> Path:
    env = os.environ.get("CLUTCH_BIN")
    if env:
        return Path(env)
    root = Path(__file__).resolve().parents[1]
    return Path(os.environ.get("CARGO_TARGET_DIR", root / "target")) / "release" / "clutch"


def run(args: list[str], cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(program()), *args], capture_output=True, text=True, timeout=600, cwd=cwd)


def is_prefix(got: clutch.Recording, want: clutch.Recording) -> bool:
    """Whether every column of `got` is the start of the same column of `want`, bit for bit."""
    n = len(got.measurements)

    def same(a: object, b: object) -> bool:
        x, y = np.asarray(a), np.asarray(b)
        if x.dtype.kind == "f":
            return x.tobytes() == y[: len(x)].tobytes()
        return bool(np.array_equal(x, y[: len(x)]))

    # The estimates are written with each measurement; the truth is copied from the input,
    # where another writer's chunk may end between a sample's measurement and its truth.
    pairs = [(got.measurements, want.measurements, (n,))]
    if want.truth is not None:
        if got.truth is None:
            return n <= 1
        pairs.append((got.truth, want.truth, (n - 1, n)))
    if sorted(got.estimates) != sorted(want.estimates):
        return False
    pairs += [(got.estimates[k], want.estimates[k], (n,)) for k in want.estimates]
    for g, w, lengths in pairs:
        for field, column in g.as_dict().items():
            if len(column) not in lengths or not same(column, w.as_dict()[field]):
                return False
    return True


def records(data: bytes) -> list[tuple[int, int, int]]:
    """The top-level records of an MCAP file: (offset, opcode, length of the content)."""
    out, at = [], 8
    while at + 9 <= len(data) - 8:
        op, n = data[at], struct.unpack_from("<Q", data, at + 1)[0]
        out.append((at, op, n))
        at += 9 + n
    return out


CHUNK, DATA_END, FOOTER = 0x06, 0x0F, 0x02


def zero_crcs(data: bytes) -> bytes:
    """Every CRC field of the file set to 0: chunks, the data end, the footer."""
    b = bytearray(data)
    for at, op, _ in records(data):
        if op == CHUNK:
            b[at + 9 + 24 : at + 9 + 28] = bytes(4)
        elif op == DATA_END:
            b[at + 9 : at + 13] = bytes(4)
        elif op == FOOTER:
            b[at + 9 + 16 : at + 9 + 20] = bytes(4)
    return bytes(b)


def footer(data: bytes) -> tuple[int, int]:
    """(offset of the footer record, summary start) of an MCAP file."""
    at = len(data) - 8 - 29
    assert data[at] == FOOTER
    return at, struct.unpack_from("<Q", data, at + 9)[0]


def edit_summary(data: bytes, rng: random.Random) -> tuple[bytes, int] | None:
    """A byte of the summary section changed and the footer's summary CRC recomputed."""
    at_footer, start = footer(data)
    if start == 0:
        return None
    b = bytearray(data)
    at = rng.randrange(start, at_footer)
    b[at] ^= rng.randrange(1, 256)
    crc = zlib.crc32(bytes(b[start : at_footer + 9 + 16]))
    struct.pack_into("<I", b, at_footer + 9 + 16, crc)
    return bytes(b), at


def proto3_copy(source: Path, target: Path, **writer: Any) -> None:
    """The messages and metadata of `source` rewritten by the official writer, every
    protobuf schema turned into proto3 (fields equal to 0 are then left out)."""
    with open(source, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        classes: dict[int, tuple[Any, Any, bytes]] = {}
        for sid, schema in summary.schemas.items():
            fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
            old = message_factory.GetMessages(list(fds.file))[schema.name]
            for file in fds.file:
                file.name = "p3/" + file.name
                file.syntax = "proto3"
                for message in file.message_type:
                    for field in message.field:
                        field.ClearField("default_value")
                        field.label = descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL
            new = message_factory.GetMessages(list(fds.file))[schema.name]
            classes[sid] = (old, new, fds.SerializeToString())
        with open(target, "wb") as out:
            w = Writer(out, **writer)
            w.start(profile="", library="official python writer")
            schemas = {sid: w.register_schema(summary.schemas[sid].name, "protobuf", c[2]) for sid, c in classes.items()}
            channels = {
                cid: w.register_channel(ch.topic, "protobuf", schemas[ch.schema_id]) for cid, ch in summary.channels.items()
            }
            for m in reader.iter_metadata():
                w.add_metadata(m.name, dict(m.metadata))
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                old, new, _ = classes[schema.id]
                p3 = new()
                p3.ParseFromString(old.FromString(message.data).SerializeToString())
                w.add_message(
                    channels[channel.id],
                    message.log_time,
                    p3.SerializeToString(),
                    message.publish_time,
                    message.sequence,
                )
            w.finish()


def read_all(path: Path) -> list[tuple[str, int, bytes]] | None:
    """Every message by the official indexed reader, or None if it fails."""
    try:
        with open(path, "rb") as f:
            return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()]
    except Exception:
        return None


def damaged_beside(out: Path) -> list[Path]:
    return sorted(out.parent.glob(out.stem + ".damaged*" + out.suffix))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--flips", type=int, default=300, help="single-byte changes of `ours`")
    p.add_argument("--cuts", type=int, default=100, help="truncations of `ours`")
    p.add_argument("--other", type=int, default=100, help="changes and truncations of each other file")
    p.add_argument("--summary-edits", type=int, default=100)
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--seed", type=int, default=10)
    a = p.parse_args()
    rng = random.Random(a.seed)
    work = Path(tempfile.mkdtemp(prefix="clutch-damage-"))
    counts: collections.Counter[str] = collections.Counter()
    failures: list[str] = []
    source = work / "source.mcap"
    r = run(["simulate", "--duration", str(a.duration), "--out", str(source), "-q"])
    assert r.returncode == 0, r.stderr
    sources: dict[str, Path] = {"ours": source}
    (work / "ours-zero-crc.mcap").write_bytes(zero_crcs(source.read_bytes()))
    sources["ours-zero-crc"] = work / "ours-zero-crc.mcap"
    proto3_copy(source, work / "official-proto3.mcap")
    sources["official-proto3"] = work / "official-proto3.mcap"
    proto3_copy(source, work / "official-nostats.mcap", use_statistics=False, use_summary_offsets=False, enable_crcs=False)
    sources["official-nostats"] = work / "official-nostats.mcap"

    sentinel = b"an existing output that a failed replay must leave alone"
    damaged, out = work / "damaged.mcap", work / "out.mcap"

    def count(key: str) -> None:
        counts[key] += 1

    def check_replay(label: str, what: str, want: clutch.Recording, no_crc: bool) -> None:
        for old in damaged_beside(out):
            old.unlink()
        out.write_bytes(sentinel)
        rep = run(["replay", str(damaged), "--out", str(out), "-q"])
        doc = run(["doctor", str(damaged)])
        count(f"{label}: replay exit {rep.returncode}")
        count(f"{label}: doctor(input) exit {doc.returncode}")
        for name, r in (("replay", rep), ("doctor", doc)):
            if r.returncode == 101 or "panicked" in r.stderr:
                failures.append(f"{what}: {name} panicked: {r.stderr}")
        beside = damaged_beside(out)
        if rep.returncode != 0:
            if out.read_bytes() != sentinel:
                failures.append(f"{what}: a failed replay replaced --out")
            if not beside:
                count(f"{label}: replay failed, nothing written")
                return
            count(f"{label}: replay failed, the readable prefix beside --out")
            written = beside[0]
        else:
            if out.read_bytes() == sentinel:
                failures.append(f"{what}: replay succeeded without writing")
                return
            written = out
        got = clutch.read_recording(written)
        if is_prefix(got, want) and (rep.returncode != 0 or len(got.measurements) == len(want.measurements)):
            count(f"{label}: output identical to the intact replay's (a prefix where damaged)")
        elif no_crc and "stores no CRC" in rep.stderr:
            # Without a CRC a change can decode into other valid messages, and replay says
            # that it could not check them (exit 0, or 1 where the damage shows later).
            count(f"{label}: exit {rep.returncode}, changed messages unnoticeable without CRCs, said on stderr")
        else:
            failures.append(f"{what}: the output differs from the intact replay's (exit {rep.returncode})")
            count(f"{label}: SILENT CHANGE" if rep.returncode == 0 else f"{label}: output not a prefix of the intact one")
        for name, record in got.metadata.items():
            if name not in ("clutch", "replay") and record != want.metadata.get(name):
                failures.append(f"{what}: metadata record {name} differs from the intact one")
        d = run(["doctor", str(written)])
        count(f"{label}: doctor(output) exit {d.returncode}")
        if d.returncode == 0 and rep.returncode != 0:
            failures.append(f"{what}: doctor calls the output of a damaged input healthy")
        if d.returncode == 101 or "panicked" in d.stderr:
            failures.append(f"{what}: doctor panicked on the output")

    for label, path in sources.items():
        data = path.read_bytes()
        intact = work / f"{label}.intact.mcap"
        r = run(["replay", str(path), "--out", str(intact), "-q"])
        no_crc = "stores no CRC" in r.stderr
        if label == "ours-zero-crc":
            # Our writer always writes its CRCs: zeros in its file are damage.
            count(f"{label}: intact file, replay exit {r.returncode}, doctor exit {run(['doctor', str(path)]).returncode}")
            if r.returncode == 0 or run(["doctor", str(path)]).returncode == 0:
                failures.append(f"{label}: our file with its CRCs zeroed is not reported")
            r = run(["replay", str(source), "--out", str(intact), "-q"])
        else:
            count(f"{label}: intact file, replay exit {r.returncode}{' (no CRC, said)' if no_crc else ''}")
            if r.returncode != 0:
                failures.append(f"{label}: the intact file does not replay: {r.stderr}")
                continue
            d = run(["doctor", str(path)])
            if d.returncode != 0:
                failures.append(f"{label}: doctor rejects the intact file: {d.stdout}")
        want = clutch.read_recording(intact)
        n_flips, n_cuts = (a.flips, a.cuts) if label == "ours" else (a.other * 3 // 4, a.other - a.other * 3 // 4)
        cases = [("flip", rng.randrange(len(data)), rng.randrange(1, 256)) for _ in range(n_flips)]
        cases += [("cut", rng.randrange(len(data)), 0) for _ in range(n_cuts)]
        for kind, at, xor in cases:
            b = bytearray(data)
            if kind == "flip":
                b[at] ^= xor
            else:
                del b[at:]
            damaged.write_bytes(bytes(b))
            what = f"{label}: {kind} at byte {at}" + (f" (xor {xor:#04x})" if kind == "flip" else "")
            check_replay(f"{label} {kind}", what, want, no_crc or label == "ours-zero-crc")

    # CRC-consistent edits of the summary section of our file.
    data = source.read_bytes()
    messages = read_all(source)
    for _ in range(a.summary_edits):
        edited = edit_summary(data, rng)
        if edited is None:
            break
        b, at = edited
        damaged.write_bytes(b)
        doc = run(["doctor", str(damaged)])
        count(f"summary edit: doctor exit {doc.returncode}")
        if doc.returncode == 101 or "panicked" in doc.stderr:
            failures.append(f"summary edit at {at}: doctor panicked")
        if doc.returncode == 0:
            if read_all(damaged) == messages:
                count("summary edit: doctor OK, the official indexed reader reads every message as before")
            else:
                failures.append(f"summary edit at byte {at}: doctor OK but the official indexed reader differs")
                count("summary edit: SILENT CHANGE")

    # Fleet summary paths that name an input, an output or each other.
    fleet = work / "fleet"
    (fleet / "in").mkdir(parents=True)
    shutil.copy(source, fleet / "in" / "a.mcap")
    (fleet / "o").mkdir()
    (fleet / "o" / "a.mcap").write_bytes(sentinel)
    os.symlink("a.mcap", fleet / "in" / "link.mcap")
    clashes = [
        ["--summary", "in/a.mcap"],
        ["--json", "./in/../in/a.mcap"],
        ["--summary", "in/link.mcap"],
        ["--json", "o/a.mcap"],
        ["--summary", "o/./a.mcap"],
        ["--summary", "s.md", "--json", "./s.md"],
        ["--summary", str(fleet / "s.md"), "--json", "s.md"],
    ]
    before = {p: p.read_bytes() for p in fleet.rglob("*") if p.is_file() and not p.is_symlink()}
    for extra in clashes:
        r = run(["replay", "in/a.mcap", "--out-dir", "o", "-q", *extra], cwd=fleet)
        count(f"fleet summary clash: exit {r.returncode}")
        after = {p: p.read_bytes() for p in fleet.rglob("*") if p.is_file() and not p.is_symlink()}
        if r.returncode == 0 or after != before or r.returncode == 101:
            failures.append(f"fleet summary {extra}: exit {r.returncode}, files changed: {after != before}")
    r = run(["replay", "in/a.mcap", "--summary", "s.md", "-q"], cwd=fleet)
    count(f"fleet summary without --out-dir: exit {r.returncode}")
    if r.returncode != 2:
        failures.append(f"--summary without --out-dir: exit {r.returncode}")

    print(f"{a.flips} single-byte changes and {a.cuts} truncations of a {a.duration:g} s recording "
          f"({len(data)} bytes), {a.other} of each other file, {a.summary_edits} summary edits, "
          f"{len(clashes) + 1} fleet paths, seed {a.seed}:")
    for key in sorted(counts):
        print(f"  {counts[key]:5d}  {key}")
    print(f"  {len(failures):5d}  failed checks")
    for f in failures[:20]:
        print(f"    {f}")
    shutil.rmtree(work)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
