"""Field layouts of MCAP records: every length-prefixed field checked against its record.

rerun's reader sizes its buffers from these prefixes before it reads them (a flipped byte
in a metadata index's name once asked it for 2.3 GB), so `check_fields` walks each record
that it will parse, by the layouts of the MCAP specification, and says which field of which
record is damaged.
"""

from __future__ import annotations

import struct

__all__ = ["LAYOUTS", "check_fields"]

LAYOUTS: dict[int, str] = {
    0x01: "SS",  # header: profile, library
    0x02: "88" + "4",  # footer: summary start, summary offset start, summary CRC
    0x03: "2SSB",  # schema: id, name, encoding, data
    0x04: "22SSM",  # channel: id, schema id, topic, message encoding, metadata
    0x05: "24" + "88" + "R",  # message: channel, sequence, log and publish time, data
    0x07: "2A",  # message index: channel, (log time, offset) pairs
    0x08: "8888" + "I8S88",  # chunk index
    0x09: "88SSD4",  # attachment: times, name, media type, data (u64 length), CRC
    0x0A: "88888SS",  # attachment index
    0x0B: "82444488I",  # statistics: counts, times, channel message counts
    0x0C: "SM",  # metadata: name, map
    0x0D: "88S",  # metadata index: offset, length, name
    0x0E: "188",  # summary offset: group opcode, start, length
    0x0F: "4",  # data end: data section CRC
}
"""Opcode -> fields: 1/2/4/8 fixed integers, S string and B bytes (u32 length), D bytes (u64
length), M map<string, string>, A array of 16-byte pairs, I map<u16, u64> (u32 byte length),
R the rest of the record. Chunks (0x06) are checked by decompressing them."""

_FIXED = {"1": 1, "2": 2, "4": 4, "8": 8}


def _prefixed(body: bytes, off: int, width: int, what: str) -> tuple[int, int]:
    """(start, end) of the field whose `width`-byte length prefix is at `off`."""
    if off + width > len(body):
        raise ValueError(f"its {what} length is cut off")
    (n,) = struct.unpack_from("<I" if width == 4 else "<Q", body, off)
    start = off + width
    if start + n > len(body):
        raise ValueError(f"its {what} claims {n} bytes, {len(body) - start} are left")
    return start, start + n


def _check_map(body: bytes, start: int, end: int) -> None:
    """Each key and value of a map<string, string> stays inside the map."""
    off = start
    while off < end:
        for what in ("map key", "map value"):
            _, off = _prefixed(body[:end], off, 4, what)


def check_fields(op: int, body: bytes) -> str | None:
    """None when record `op` (its `body`, after opcode and length) is whole, else what is wrong."""
    layout = LAYOUTS.get(op)
    if layout is None:  # unknown opcodes are skipped by readers, as the specification says
        return None
    off = 0
    try:
        for kind in layout:
            if kind in _FIXED:
                off += _FIXED[kind]
                if off > len(body):
                    raise ValueError("it is shorter than its fixed fields")
            elif kind in "SB":
                _, off = _prefixed(body, off, 4, "string" if kind == "S" else "data")
            elif kind == "D":
                _, off = _prefixed(body, off, 8, "data")
            elif kind == "M":
                start, off = _prefixed(body, off, 4, "map")
                _check_map(body, start, off)
            elif kind in "AI":
                start, off = _prefixed(body, off, 4, "array" if kind == "A" else "index map")
                if (off - start) % (16 if kind == "A" else 10):
                    raise ValueError(f"its {'array' if kind == 'A' else 'index map'} is ragged")
            elif kind == "R":
                off = len(body)
    except ValueError as err:
        return str(err)
    return None
