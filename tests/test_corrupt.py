"""Corrupt-file battery (issue 2 §3, §7): every broken C3D is a clean InputError (issue 2 §3's budget: < 2 s, < 1 GB).

How long a bad file takes and how much memory it uses are measured by bench/bench_corrupt.py (ratios to a plain
ezc3d process in the same run), not asserted here; the only time bounds left are those of the two tests of the
reader child's kill (memory limit, wall-clock limit), where a missing kill would otherwise hang.

Hazards measured on ezc3d 1.7.2 that motivate it: a truncated data block is read silently
(ezc3d rewrites its header to the shorter length); 50 random bytes in the parameter section
made ezc3d allocate 12.6 GB and run 10-20 s.

Sources: a synthetic C3D written by :func:`gaitlab.io.c3d.write_c3d` (always available), plus the
real Eb015pr (Intel float), Eb015pi (Intel int16) and PlugInC3D (DEC) when GAITLAB_DATA is set.
Random corruption uses fixed seeds.  Corruption that only touches bytes a reader never uses
(descriptions, padding, unused header words) cannot be detected without a checksum, so for
"random bytes anywhere" cases the test accepts a clean InputError *or* a successful read, and
requires that the clearly detectable ones (truncation, used header words, absurd sizes) are errors.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gaitlab.errors import InputError
from gaitlab.io import c3d as gc3d
from gaitlab.io.c3d import read_c3d, write_c3d
from gaitlab.io.c3d_guard import inspect_c3d
from gaitlab.trial import Event, ForcePlate, Subject, Trial

#: Issue 2 §3 acceptance budget for any bad file.
MAX_SECONDS = 2.0
REAL = [("btkdata", "c3d.org/sample01/Eb015pr.c3d"), ("btkdata", "c3d.org/sample01/Eb015pi.c3d"),
        ("btkdata", "c3d.org/sample09/PlugInC3D.c3d")]


def _synthetic_trial() -> Trial:
    n, rate, k = 200, 100.0, 10
    t = np.arange(n) / rate
    markers = {f"M{i}": np.column_stack([1.2 * t + 0.1 * i, 0.05 * i + 0 * t, 0.2 + 0.05 * i + 0 * t])
               for i in range(12)}
    force = np.zeros((n * k, 3))
    force[300:1300, 2] = 700 * np.sin(np.linspace(0, np.pi, 1000))
    corners = np.array([[0.5, 0.45, 0.0], [0.1, 0.45, 0.0], [0.1, 0.05, 0.0], [0.5, 0.05, 0.0]])
    cop = np.full((n * k, 3), np.nan)
    cop[force[:, 2] >= 20] = [0.3, 0.25, 0.0]
    free = np.where(np.isfinite(cop), 0.0, np.nan)
    return Trial(point_rate=rate, markers=markers, analog_rate=rate * k,
                 analogs={f"EMG{i}": np.sin(np.arange(n * k) * 0.01 * (i + 1)) for i in range(4)},
                 analog_units={f"EMG{i}": "V" for i in range(4)},
                 force_plates=[ForcePlate(force, cop, free, corners, rate * k, "FP1")],
                 events=[Event("Foot Strike", "right", 0.3)], subject=Subject(mass=70.0, height=1.75),
                 provenance={"source": "synthetic"})


@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> list[Path]:
    from tests.conftest import shared_file  # noqa: F401 - same resolution as the `shared` fixture

    d = tmp_path_factory.mktemp("src")
    out = [write_c3d(_synthetic_trial(), d / "synthetic.c3d")]
    from gaitlab import datasets

    for ds, f in REAL:
        if datasets.available(ds, f):
            out.append(datasets.path(ds, f))
    return out


def _expect_error(path: Path) -> InputError:
    """The read's InputError (one line naming the file).  How long a bad file takes is a benchmark
    (bench/bench_corrupt.py, issue 2 §3's 2 s), not asserted here."""
    with pytest.raises(InputError) as exc:
        read_c3d(path)
    msg = str(exc.value)
    assert "\n" not in msg and str(path) in msg and "expected" in msg.lower()
    return exc.value


def _error_or_read(path: Path) -> tuple[str, Trial | None]:
    """('error', None) or ('read', trial) -- anything else (another exception type) fails the test (timing: see
    :func:`_expect_error`)."""
    tr = None
    try:
        tr = read_c3d(path)
    except InputError as exc:
        assert "\n" not in str(exc) and "expected" in str(exc).lower()
        outcome = "error"
    else:
        for m in tr.markers.values():
            assert m.shape == (tr.n_frames, 3)
        outcome = "read"
    return outcome, tr


def _write(tmp: Path, name: str, data: bytes) -> Path:
    p = tmp / name
    p.write_bytes(data)
    return p


def test_truncations_are_errors(sources, tmp_path):
    """Cut inside the header, inside the parameters, at the data start, mid-data, one frame short, one byte
    short of the declared data: always an InputError naming the data block or the header."""
    for src in sources:
        b = src.read_bytes()
        lay = inspect_c3d(src)
        start = (lay.data_block - 1) * 512
        end = start + lay.data_bytes
        frame = lay.data_bytes // lay.frames
        for off in (0, 1, 100, 511, 700, (lay.parameter_block - 1) * 512 + 300, start, start + 1000,
                    (start + end) // 2, end - frame, end - 1):
            err = _expect_error(_write(tmp_path, f"{src.stem}_cut{off}.c3d", b[:off]))
            assert err.field in (None, "header", "parameter header", "data")


def test_random_bytes_in_used_header_words(sources, tmp_path):
    """50 random bytes over the first 24 header bytes (parameter block, point count, analog count, frames,
    scale, data block, rate): the cross-checks against the parameter section refuse every seed."""
    for src in sources:
        b = src.read_bytes()
        for seed in range(6):
            rng = np.random.default_rng(seed)
            bb = bytearray(b)
            pos = int(rng.integers(0, 24))
            bb[pos:pos + 50] = rng.integers(0, 256, 50, dtype=np.uint8).tobytes()
            _expect_error(_write(tmp_path, f"{src.stem}_hdr{seed}.c3d", bytes(bb)))


def test_random_bytes_anywhere(sources, tmp_path):
    """50 random bytes at random places in the header, parameter section and data block (6 seeds each):
    a clean InputError or a successful read, never a traceback.

    Measured outcomes (e = InputError, r = read), seeds 100-105:
    header      synthetic rrrrrr, Eb015pr rrrrrr, Eb015pi rrrrrr, PlugInC3D rrrrrr (bytes 24-512 are unused
                header words / the legacy event block: the read must equal the original's);
    parameters  synthetic eeeeee, Eb015pr erreer, Eb015pi erreer, PlugInC3D errerr (reads = bytes landing in
                descriptions, label text or padding);
    data        synthetic ereeee, Eb015pr eeeeee (float data: implausible values refused),
                Eb015pi rrrrrr, PlugInC3D rrrrrr (16-bit integer data: any value is a valid sample).
    Asserted: header-region reads equal the original trial; float-data corruption is refused in >= 5 of 6
    seeds per file."""
    for src in sources:
        b = src.read_bytes()
        lay = inspect_c3d(src)
        original = read_c3d(src)
        ps = (lay.parameter_block - 1) * 512
        ds = (lay.data_block - 1) * 512
        regions = {"header": (0, 462), "parameters": (ps + 4, ds - 50), "data": (ds, ds + lay.data_bytes - 50)}
        for region, (lo, hi) in regions.items():
            outcomes = []
            for seed in range(6):
                rng = np.random.default_rng(100 + seed)
                bb = bytearray(b)
                pos = int(rng.integers(lo, hi))
                bb[pos:pos + 50] = rng.integers(0, 256, 50, dtype=np.uint8).tobytes()
                p = _write(tmp_path, f"{src.stem}_{region}{seed}.c3d", bytes(bb))
                outcome, got = _error_or_read(p)
                outcomes.append(outcome)
                if region == "header" and got is not None and pos >= 24:
                    assert list(got.markers) == list(original.markers)
                    for k, v in original.markers.items():
                        np.testing.assert_array_equal(got.markers[k], v)
            if region == "data" and lay.is_float:
                assert outcomes.count("error") >= 5, (src.name, outcomes)


def test_random_parameter_records_refused(sources, tmp_path):
    """50 random bytes placed on the first parameter records (group/parameter headers, names, offsets,
    types, dimensions) -- where ezc3d allocated 12.6 GB -- are refused by the structural walk for every seed."""
    for src in sources:
        b = src.read_bytes()
        lay = inspect_c3d(src)
        ps = (lay.parameter_block - 1) * 512
        for seed in range(6):
            rng = np.random.default_rng(200 + seed)
            bb = bytearray(b)
            pos = ps + 4 + int(rng.integers(0, 8))
            bb[pos:pos + 50] = rng.integers(0, 256, 50, dtype=np.uint8).tobytes()
            _expect_error(_write(tmp_path, f"{src.stem}_rec{seed}.c3d", bytes(bb)))


def _find_param(b: bytes, group: str, name: str) -> int:
    """Byte offset of the record of group:name in an Intel C3D (walks the records like the guard)."""
    pos = (b[0] - 1) * 512 + 4
    groups: dict[int, str] = {}
    while True:
        nchar, g = struct.unpack_from("bb", b, pos)
        if nchar == 0:
            raise KeyError(f"{group}:{name}")
        nm = b[pos + 2:pos + 2 + abs(nchar)].decode()
        off = struct.unpack_from("<H", b, pos + 2 + abs(nchar))[0]
        if g < 0:
            groups[-g] = nm
        elif groups.get(g) == group and nm == name:
            return pos
        pos = pos + 2 + abs(nchar) + off


def test_absurd_declared_sizes(sources, tmp_path):
    """Declared sizes far beyond the file: 65535 points (header and POINT:USED agree), 65535 frames, a LABELS
    parameter of 255 x 255 chars, 255 parameter blocks -- each refused from the raw bytes."""
    src = sources[0]  # synthetic, Intel float: offsets are known
    b = src.read_bytes()
    # 65535 points in the header and in POINT:USED
    bb = bytearray(b)
    struct.pack_into("<H", bb, 2, 65535)
    pos = _find_param(b, "POINT", "USED")
    data = pos + 2 + len("USED") + 2 + 2  # type, ndims(0)
    struct.pack_into("<h", bb, data, -1)  # 65535 as int16
    err = _expect_error(_write(tmp_path, "points.c3d", bytes(bb)))
    assert err.field == "data"
    # 65535 frames (header last frame and POINT:FRAMES)
    bb = bytearray(b)
    struct.pack_into("<H", bb, 8, 65535)
    pos = _find_param(b, "POINT", "FRAMES")
    struct.pack_into("<h", bb, pos + 2 + len("FRAMES") + 2 + 2, -1)
    _expect_error(_write(tmp_path, "frames.c3d", bytes(bb)))
    # LABELS dims 255 x 255
    bb = bytearray(b)
    pos = _find_param(b, "POINT", "LABELS")
    dims = pos + 2 + len("LABELS") + 2 + 2
    bb[dims:dims + 2] = b"\xff\xff"
    err = _expect_error(_write(tmp_path, "labels.c3d", bytes(bb)))
    assert err.field == "parameters"
    # 255 parameter blocks
    bb = bytearray(b)
    bb[(b[0] - 1) * 512 + 2] = 255
    _expect_error(_write(tmp_path, "blocks.c3d", bytes(bb)))


def test_not_c3d(tmp_path):
    """Empty file, text, GIF and PNG bytes named .c3d: InputError saying what was expected."""
    assert "empty" in str(_expect_error(_write(tmp_path, "empty.c3d", b"")))
    _expect_error(_write(tmp_path, "text.c3d", b"TimeStamp,x,y\n" * 200))
    err = _expect_error(_write(tmp_path, "gif.c3d", b"GIF89a" + bytes(2000)))
    assert "0x50" in str(err)
    # PNG's second byte happens to be 0x50 ('P'): refused further on (parameter section outside the file)
    _expect_error(_write(tmp_path, "png.c3d", b"\x89PNG\r\n\x1a\n" + bytes(2000)))
    with pytest.raises(InputError):
        read_c3d(tmp_path / "missing.c3d")


# ------------------------------------------------------------------ second line of defence
def _hog(path: str, extract_plates: bool, keep: list | None = None) -> dict:
    a = np.ones(1 << 28)  # 2 GiB of float64
    return {"n": float(a.sum())}


def _sleepy(path: str, extract_plates: bool, keep: list | None = None) -> dict:
    time.sleep(30)
    return {}


def _crash(path: str, extract_plates: bool, keep: list | None = None) -> dict:
    os._exit(7)


def test_child_memory_limit(sources, monkeypatch):
    """A reader that tries to allocate 2 GiB in the child is stopped by RLIMIT_AS (+1 GiB) -> InputError < 2 s."""
    monkeypatch.setattr(gc3d, "_ezc3d_payload", _hog)
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="more than 1024 MB"):
        read_c3d(sources[0])
    assert time.perf_counter() - t0 < MAX_SECONDS


def test_child_timeout(sources, monkeypatch):
    """A reader that hangs without computing is killed at the wall-clock limit (set to 0.5 s here)."""
    monkeypatch.setattr(gc3d, "_ezc3d_payload", _sleepy)
    monkeypatch.setattr(gc3d, "CHILD_TIMEOUT_S", 0.1)
    monkeypatch.setattr(gc3d, "CHILD_SECONDS_PER_MB", 0.0)
    monkeypatch.setattr(gc3d, "CHILD_WALL_FLOOR_S", 0.5)
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="did not finish"):
        read_c3d(sources[0])
    assert time.perf_counter() - t0 < MAX_SECONDS


def _spin(path: str, extract_plates: bool, keep: list | None = None) -> dict:
    while True:  # burns CPU until RLIMIT_CPU stops it
        pass


def test_child_cpu_budget(sources, monkeypatch):
    """A reader that computes past the CPU budget (1 s here) is stopped by RLIMIT_CPU -> InputError."""
    monkeypatch.setattr(gc3d, "_ezc3d_payload", _spin)
    monkeypatch.setattr(gc3d, "CHILD_TIMEOUT_S", 0.5)
    monkeypatch.setattr(gc3d, "CHILD_SECONDS_PER_MB", 0.0)
    with pytest.raises(InputError, match="CPU"):
        read_c3d(sources[0])


def test_child_crash(sources, monkeypatch):
    """A reader process that dies (e.g. a segfault in ezc3d) -> InputError naming the exit code."""
    monkeypatch.setattr(gc3d, "_ezc3d_payload", _crash)
    with pytest.raises(InputError, match="crashed"):
        read_c3d(sources[0])


# ------------------------------------------------------------------ through the CLI
def test_cli_battery_exit3(sources, tmp_path):
    """`gaitlab info --json` on corrupt files: exit 3, one stderr line `gaitlab: error: FILE: ...`, nothing on
    stdout.  The processes' wall time and peak RSS (issue 2 §3 budget: 2 s, 1 GB) are measured by
    bench/bench_corrupt.py on the same files, as ratios to a plain ezc3d process in the same run."""
    b = sources[-1].read_bytes()
    lay = inspect_c3d(sources[-1])
    ps = (lay.parameter_block - 1) * 512
    rng = np.random.default_rng(7)
    bad_params = bytearray(b)
    bad_params[ps + 4:ps + 54] = rng.integers(0, 256, 50, dtype=np.uint8).tobytes()
    cases = {
        "empty.c3d": b"",
        "cut.c3d": b[: len(b) // 2],
        "params.c3d": bytes(bad_params),
        "notc3d.c3d": b"hello world\n" * 100,
        "unknown.xyz": b"\x00\x01\x02",
    }
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    for name, data in cases.items():
        p = _write(tmp_path, name, data)
        r = subprocess.run([sys.executable, "-m", "gaitlab", "info", str(p), "--json"], capture_output=True,
                           text=True, env=env, timeout=120)
        assert r.returncode == 3, (name, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"gaitlab: error: {p}: "), r.stderr
        assert "Traceback" not in r.stderr and r.stdout == ""
