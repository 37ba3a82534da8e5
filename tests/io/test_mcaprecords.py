"""MCAP record fields: a length prefix overrunning its record is named before a reader trusts it."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from contactlog.config import parse_config
from contactlog.errors import DataError
from contactlog.io import read_recording
from contactlog.io.mcapfast import check_records
from contactlog.io.mcaprecords import check_fields
from contactlog.testing import (
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)


def _string(text: bytes) -> bytes:
    return struct.pack("<I", len(text)) + text


def test_a_whole_metadata_index_passes() -> None:
    body = struct.pack("<QQ", 100, 20) + _string(b"contactlog")
    assert check_fields(0x0D, body) is None


def test_a_string_longer_than_its_record_is_named() -> None:
    body = struct.pack("<QQ", 100, 20) + struct.pack("<I", 0x8800000A) + b"contactlog"
    assert check_fields(0x0D, body) == "its string claims 2281701386 bytes, 10 are left"


def test_a_map_value_past_the_map_is_named() -> None:
    inner = _string(b"key") + struct.pack("<I", 50) + b"v"
    body = _string(b"name") + struct.pack("<I", len(inner)) + inner
    assert check_fields(0x0C, body) == "its map value claims 50 bytes, 1 are left"


def test_fixed_fields_cut_short_are_named() -> None:
    assert check_fields(0x0E, b"\x01\x00") == "it is shorter than its fixed fields"


def test_a_ragged_message_index_is_named() -> None:
    assert check_fields(0x07, struct.pack("<HI", 1, 15) + bytes(15)) == "its array is ragged"


def test_unknown_opcodes_are_skipped() -> None:
    assert check_fields(0x80, b"\xff" * 3) is None


def _records(data: bytes) -> list[tuple[int, int]]:
    """(position, opcode) of every record after the magic bytes."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        out.append((pos, op))
        pos += 9 + length
    return out


def test_a_flipped_name_length_in_the_summary_is_a_data_error(tmp_path: Path) -> None:
    """The fuzzing's find: rerun's reader asked for 2.3 GB for such a name, then aborted."""
    sig = synthetic_signals(0.1, 400.0)
    ts = make_typestore()
    path = write_log(
        tmp_path / "log.mcap",
        "mcap",
        list(synthetic_messages(sig, ts)),
        ts,
        config=synthetic_config(),
    )
    data = bytearray(path.read_bytes())
    pos = next(p for p, op in _records(bytes(data)) if op == 0x0D)
    struct.pack_into("<I", data, pos + 9 + 16, 0x8800000A)
    data[-28:-8] = bytes(20)  # the footer then says "no summary": rerun's route reads it
    path.write_bytes(bytes(data))
    before = path.read_bytes()
    with pytest.raises(DataError, match=r"opcode 0x0d\) at byte \d+ is damaged: its string"):
        check_records(path)
    with pytest.raises(DataError, match="opcode 0x0d"):
        read_recording(path, parse_config(synthetic_config(), "t"))
    assert path.read_bytes() == before
