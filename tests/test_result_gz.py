"""Results saved gzip-compressed (``NAME.csv.gz`` + ``NAME.json``, issue 24): read back as the
CSV is, with the same checks, deterministic bytes, and a cap on what a gzip may decompress to
(a small file can hold gigabytes)."""

from __future__ import annotations

import gzip
import hashlib
import json
import shutil
import subprocess
import tracemalloc
import zlib

import numpy as np
import pytest

import quadadrc
from quadadrc.files import gunzip
from quadadrc.sim import result as result_mod
from quadadrc.sim.result import SimResult
from quadadrc.validation import InputError


@pytest.fixture(scope="module")
def run():
    """A short real run: the metadata and columns a simulation writes."""
    return quadadrc.simulate(1, "ladrc", t_final=0.2)


def _zeros(n=4000):
    t = np.linspace(0.0, 1.0, n)
    return SimResult(columns={"t": t, "z": np.zeros(n), "phi": np.zeros(n)},
                     metadata={"status": "ok"})


def _forge(json_path, body: bytes) -> None:
    """The JSON made to agree with ``body`` (the checksum an editor would recompute), so
    that what is refused is the gzip itself."""
    meta = json.loads(json_path.read_text())
    meta["csv"]["sha256"] = hashlib.sha256(body).hexdigest()
    json_path.write_text(json.dumps(meta))


def _one_line(exc) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_csv_gz_loads_as_the_csv_does(tmp_path, run):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    plain, plain_json = run.save(tmp_path / "a" / "r.csv")
    packed, packed_json = run.save(tmp_path / "b" / "r.csv.gz")
    assert packed_json.name == "r.json"                  # NAME.json, not NAME.csv.json
    assert gzip.decompress(packed.read_bytes()) == plain.read_bytes()
    assert packed.stat().st_size < plain.stat().st_size / 2
    a, b = SimResult.load(plain), SimResult.load(packed)
    assert list(a.columns) == list(b.columns) == list(run.columns)
    for n in run.columns:                                 # exact: the same floats
        np.testing.assert_array_equal(b[n], a[n])
        np.testing.assert_array_equal(b[n], run[n])
    assert a.metadata == b.metadata
    info = json.loads(packed_json.read_text())["csv"]
    assert info["file"] == "r.csv.gz" and info["compression"] == "gzip"
    assert info["sha256"] == hashlib.sha256(packed.read_bytes()).hexdigest()
    assert info["csv_sha256"] == hashlib.sha256(plain.read_bytes()).hexdigest()
    # a plain CSV's JSON records what it always did
    assert set(json.loads(plain_json.read_text())["csv"]) == {"file", "rows", "sha256"}


def test_csv_gz_bytes_are_deterministic(tmp_path, run):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = run.save(tmp_path / "a" / "r.csv.gz")
    second = run.save(tmp_path / "b" / "r.csv.gz")       # another time, another folder
    assert first[0].read_bytes() == second[0].read_bytes()
    assert first[1].read_bytes() == second[1].read_bytes()
    head = first[0].read_bytes()[:10]
    assert head[:3] == b"\x1f\x8b\x08" and head[3] == 0      # no file name in the header
    assert head[4:8] == b"\0\0\0\0"                            # time stamp 0


def test_gzip_and_gunzip_by_hand_keep_the_pair_loadable(tmp_path, run):
    if shutil.which("gzip") is None:
        pytest.skip("no gzip command")
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    p, _ = run.save(tmp_path / "a" / "r.csv")
    subprocess.run(["gzip", "-n", str(p)], check=True)          # r.csv -> r.csv.gz
    assert SimResult.load(tmp_path / "a" / "r.csv.gz").metadata == run.metadata
    q, _ = run.save(tmp_path / "b" / "r.csv.gz")
    subprocess.run(["gunzip", str(q)], check=True)              # r.csv.gz -> r.csv
    assert SimResult.load(tmp_path / "b" / "r.csv").metadata == run.metadata


def test_a_gzip_that_expands_past_the_cap_is_refused(tmp_path, monkeypatch):
    p, _ = _zeros().save(tmp_path / "r.csv.gz")
    size, text = p.stat().st_size, len(gzip.decompress(p.read_bytes()))
    cap = 5 * size
    assert cap < text                                           # it compresses more than 5x
    monkeypatch.setattr(result_mod, "MAX_CSV_GZ_BYTES", cap)
    with pytest.raises(InputError) as exc:
        SimResult.load(p)
    msg = _one_line(exc)
    assert str(p) in msg and f"more than {cap} bytes" in msg


def test_a_gzip_bomb_is_stopped_at_the_cap(tmp_path, monkeypatch):
    """64 MB of zeros in a 64 kB gzip, its checksum forged: refused at the cap, and the
    decompression holds no more than the cap and a step of it (files.gunzip)."""
    p, j = _zeros(10).save(tmp_path / "r.csv.gz")
    z = zlib.compressobj(9, zlib.DEFLATED, 31)
    block = bytes(1 << 20)
    bomb = b"".join(z.compress(block) for _ in range(64)) + z.flush()
    del block
    assert len(bomb) < 100_000
    p.write_bytes(bomb)
    _forge(j, bomb)
    cap = 4 << 20
    monkeypatch.setattr(result_mod, "MAX_CSV_GZ_BYTES", cap)
    with pytest.raises(InputError) as exc:
        SimResult.load(p)
    assert str(p) in _one_line(exc) and f"more than {cap} bytes" in str(exc.value)
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match=f"more than {cap} bytes"):
            gunzip(bomb, str(p), cap)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < cap + (4 << 20)


@pytest.mark.parametrize("damage", ["truncated", "corrupt", "not_gzip", "trailing"])
def test_a_damaged_gzip_is_refused_naming_the_file(tmp_path, damage):
    p, j = _zeros(200).save(tmp_path / "r.csv.gz")
    body = p.read_bytes()
    if damage == "truncated":
        # cut as a kill -9 or a partial copy cuts it: the checksum tells first ...
        p.write_bytes(body[: len(body) // 2])
        with pytest.raises(InputError, match="SHA-256 differs") as exc:
            SimResult.load(p)
        assert str(p) in _one_line(exc)
        # ... and with the checksum recomputed, the gzip stream does
        cut = body[: len(body) // 2]
        match = "cut short"
    elif damage == "corrupt":
        crc = bytes(b ^ 0xFF for b in body[-8:-4])       # the CRC-32 of the text
        cut = body[:-8] + crc + body[-4:]
        match = "not a readable gzip file"
    elif damage == "not_gzip":
        cut = gzip.decompress(body)                     # the plain CSV under a .gz name
        match = "not gzip-compressed"
    else:
        cut = body + b"junk"
        match = "after its gzip stream"
    p.write_bytes(cut)
    _forge(j, cut)
    with pytest.raises(InputError, match=match) as exc:
        SimResult.load(p)
    assert str(p) in _one_line(exc)


def test_a_selection_of_columns_is_saved_and_says_so(tmp_path, run):
    p, j = run.save(tmp_path / "r.csv.gz", columns=["t", "z", "z_ref", "L1"])
    back = SimResult.load(p)
    assert list(back.columns) == ["t", "z", "z_ref", "L1"]
    np.testing.assert_array_equal(back["z"], run["z"])
    omitted = json.loads(j.read_text())["csv"]["omitted"]
    assert set(omitted) == set(run.columns) - {"t", "z", "z_ref", "L1"}
    for bad, why in ((["t", "nope"], "no column 'nope'"), ("t", "not a list"),
                     ([], "columns is empty")):
        with pytest.raises(InputError, match=why):
            run.save(tmp_path / "s.csv.gz", columns=bad)
