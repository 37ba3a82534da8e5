"""The bad-input corpus: damaged copies of whatever sample logs exist, and the commands to run.

`plan(samples)` looks at `sample_logs/` as it is (globbed, structure parsed at run time: no
byte offset is hard-coded) and returns the inputs to build and the cases to run. Each
`Case` is one `contactlog` command line with the exit codes the documentation allows for
it (docs/reliability.md), and, for a failure, a pattern its one error line must match.
`build(inputs, root)` writes the damaged inputs under `root/in/`.

Classes (the `cls` of a case): truncated, flipped, zeroed, garbage, empty, folder,
permission, csv, gap, topics, joints, yaml, set, usage, output, compare, signal.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

Builder = Callable[[Path], None]
"""Writes one input at the given path."""
Setup = Callable[[Path, Path], None]
"""Prepares a case's folder (case folder, inputs folder) before it runs."""


@dataclass(frozen=True)
class Case:
    """One command of the corpus and what it may do."""

    id: str
    cls: str
    argv: tuple[str, ...]
    """`{in}` is the inputs folder, `{case}` the case's own folder (its working directory)."""
    codes: frozenset[int]
    message: str | None = None
    """Regular expression the `error:` line must match when the exit code is not 0."""
    runner: str = "worker"
    """worker (in a memory-limited worker), noroot (a worker without root's file-permission
    override), signal (a worker signalled during a phase) or process (a `contactlog`
    process of its own, signalled during a phase)."""
    signal: str | None = None
    """`NAME@phase`: the signal and the progress line after which it is sent."""
    outputs: tuple[str, ...] = ("out",)
    """Paths (relative to the case folder) the case may create or replace on exit 0."""
    check: str | None = None
    """An extra check of the outputs on exit 0 (see test_corpus.CHECKS)."""
    setup: Setup | None = field(default=None, compare=False, repr=False)
    then: tuple[str, ...] = ()
    """A second command run after a killed first one (the next run cleans up)."""
    fresh: bool = False
    """Run in a freshly started worker (rerun's recording stream reserves address space that
    a worker grown by a hundred earlier cases may not have left under the limit)."""

    def args(self, root: Path, argv: tuple[str, ...] | None = None) -> list[str]:
        """The command line with the folders filled in."""
        case = root / "cases" / self.id
        return [
            a.replace("{in}", str(root / "in")).replace("{case}", str(case))
            for a in (self.argv if argv is None else argv)
        ]


@dataclass
class Plan:
    """Inputs to build and cases to run."""

    inputs: dict[str, Builder] = field(default_factory=dict)
    cases: list[Case] = field(default_factory=list)

    def add(self, case: Case) -> None:
        """Add a case (ids are unique)."""
        if any(c.id == case.id for c in self.cases):
            raise ValueError(f"duplicate corpus case {case.id}")
        self.cases.append(case)


# --- byte-level structure, parsed from the files at run time ---------------------------------


def mcap_records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, position, total length) of each top-level MCAP record."""
    out = []
    pos = 8
    while pos + 9 <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if pos + 9 + length > len(data):
            break
        out.append((op, pos, 9 + length))
        pos += 9 + length
    return out


def bag_records(data: bytes) -> list[tuple[int, int, int]]:
    """(op, position, total length) of each ROS 1 bag record."""
    out = []
    pos = 13
    while pos + 8 <= len(data):
        (hlen,) = struct.unpack_from("<I", data, pos)
        header = data[pos + 4 : pos + 4 + hlen]
        (dlen,) = struct.unpack_from("<I", data, pos + 4 + hlen)
        op = -1
        i = 0
        while i + 4 <= len(header):
            (n,) = struct.unpack_from("<I", header, i)
            name, _, value = header[i + 4 : i + 4 + n].partition(b"=")
            if name == b"op":
                op = value[0]
            i += 4 + n
        total = 8 + hlen + dlen
        out.append((op, pos, total))
        pos += total
    return out


def _flip(data: bytes, at: int, n: int = 16) -> bytes:
    b = bytearray(data)
    for i in range(at, min(len(b), at + n)):
        b[i] ^= 0xA5
    return bytes(b)


def _zero_tail(data: bytes, fraction: float) -> bytes:
    k = int(len(data) * (1 - fraction))
    return data[:k] + bytes(len(data) - k)


def _garbage(n: int, seed: int) -> bytes:
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


# --- inputs -----------------------------------------------------------------------------------


def _sidecar(path: Path) -> Path:
    return path.with_name(path.name.rsplit(".", 1)[0] + ".contactlog.yaml")


def _copy_with_sidecar(src: Path, data: bytes) -> Builder:
    """A builder writing `data` beside a copy of `src`'s sidecar configuration (if any)."""

    def build(dst: Path) -> None:
        dst.write_bytes(data)
        side = _sidecar(src)
        if side.is_file():
            shutil.copyfile(side, _sidecar(dst))

    return build


def _bytes(data: bytes) -> Builder:
    def build(dst: Path) -> None:
        dst.write_bytes(data)

    return build


def _text(text: str) -> Builder:
    return _bytes(text.encode("utf-8"))


def _folder(files: dict[str, bytes]) -> Builder:
    def build(dst: Path) -> None:
        dst.mkdir()
        for name, data in files.items():
            (dst / name).write_bytes(data)

    return build


# --- the plan -----------------------------------------------------------------------------


ANALYZE = ("analyze", "--no-figures", "--out", "{case}/out")
NOT_ZERO = frozenset({1})
DATA = frozenset({1})
USAGE = frozenset({2})
OK = frozenset({0})
OK_OR_DATA = frozenset({0, 1})


def plan(samples: Path) -> Plan:
    """Every input and case built from the sample logs found in `samples`."""
    p = Plan()
    logs = sorted(samples.iterdir())
    mcaps = [f for f in logs if f.suffix == ".mcap" and f.is_file()]
    bags = [f for f in logs if f.suffix == ".bag" and f.is_file()]
    csvs = [f for f in logs if f.suffix == ".csv" and f.is_file()]
    folders = [d for d in logs if d.is_dir() and (d / "metadata.yaml").is_file()]
    for f in mcaps:
        _mcap_cases(p, f)
    for f in bags:
        _bag_cases(p, f)
    for d in folders:
        _folder_cases(p, d)
    for f in csvs:
        _csv_cases(p, f)
    _garbage_cases(p)
    first = (mcaps or bags or csvs)[0]
    config = _config_of(first, folders)
    _config_cases(p, first, config)
    _output_cases(p, first, csvs[0] if csvs else first)
    _compare_cases(p, csvs[0] if csvs else first)
    _permission_cases(p, first, csvs[0] if csvs else first, folders)
    _signal_cases(p, first)
    return p


def _config_of(log: Path, folders: list[Path]) -> str:
    """The configuration text of a sample log (sidecar, or the MCAP's embedded one)."""
    side = _sidecar(log)
    if side.is_file():
        return side.read_text(encoding="utf-8")
    from contactlog.io.discover import embedded_config_text

    found = embedded_config_text(log)
    if found is not None:
        return found[0]
    for d in folders:
        if (d / "contactlog.yaml").is_file():
            return (d / "contactlog.yaml").read_text(encoding="utf-8")
    raise ValueError(f"{log}: no configuration to build the corpus from")


def _both(p: Plan, cls: str, name: str, codes: frozenset[int], message: str | None) -> None:
    """analyze and inspect on one input."""
    # `analyze FOLDER` on a folder that is not a bag is a batch (docs/fleet.md): a folder
    # without logs is then a usage error (2), where `inspect` says it is not a bag (1).
    batch = codes | {2} if cls == "folder" else codes
    p.add(Case(f"{cls}/{name}/analyze", cls, (*ANALYZE, f"{{in}}/{name}"), batch, message))
    p.add(Case(f"{cls}/{name}/inspect", cls, ("inspect", f"{{in}}/{name}"), codes, message))


def _mcap_cases(p: Plan, src: Path) -> None:
    data = src.read_bytes()
    recs = mcap_records(data)
    chunks = [(pos, n) for op, pos, n in recs if op == 0x06]
    indexes = [(pos, n) for op, pos, n in recs if op == 0x07]
    metas = [(pos, n) for op, pos, n in recs if op == 0x0C]
    data_end = [pos for op, pos, _ in recs if op == 0x0F]
    summary_start = data_end[0] + 9 + 4 if data_end else len(data) - 100
    stem = src.stem
    size = len(data)
    add = p.inputs.__setitem__
    for frac in (0.05, 0.3, 0.6, 0.97):
        name = f"{stem}.cut{int(frac * 100)}.mcap"
        add(name, _bytes(data[: int(size * frac)]))
        _both(p, "truncated", name, OK_OR_DATA, None)
    add(f"{stem}.cut-header.mcap", _bytes(data[:20]))
    _both(p, "truncated", f"{stem}.cut-header.mcap", DATA, None)
    if data_end:  # everything up to the summary: a recorder killed before writing it
        add(f"{stem}.no-summary.mcap", _bytes(data[: data_end[0]]))
        _both(p, "truncated", f"{stem}.no-summary.mcap", OK, None)
    flips: dict[str, tuple[int, frozenset[int], str | None]] = {}
    if chunks:
        c0, n0 = chunks[0]
        cl, nl = chunks[-1]
        # 16 bytes inside a chunk's compressed data, its index intact (issue 14 cause 1)
        flips["chunk-first"] = (c0 + n0 // 2, DATA, r"chunk 0 .*corrupt")
        flips["chunk-last"] = (cl + nl // 2, DATA, r"chunk \d+ .*corrupt")
        # the uncompressed-size field of a chunk record (opcode, length, 2 times)
        flips["chunk-size-field"] = (c0 + 1 + 8 + 16, DATA, r"chunk 0")
        flips["chunk-length-field"] = (c0 + 1, DATA, r"chunk 0|corrupt")
    if indexes:
        pos, n = indexes[len(indexes) // 2]
        flips["message-index"] = (pos + 15, DATA, None)
        flips["message-index-length"] = (pos + 11, DATA, None)
    flips["summary"] = (summary_start + 40, OK_OR_DATA, None)
    flips["footer"] = (size - 30, OK_OR_DATA, None)
    flips["header-record"] = (10, OK_OR_DATA, None)
    if metas:
        pos, n = metas[0]
        flips["metadata-config"] = (pos + n // 2, frozenset({0, 1, 2}), None)
    for label, (at, codes, message) in flips.items():
        name = f"{stem}.flip-{label}.mcap"
        add(name, _bytes(_flip(data, at, 2 if label.endswith("field") else 16)))
        _both(p, "flipped", name, codes, message)
    for frac in (0.01, 0.1, 0.5):
        name = f"{stem}.zero{int(frac * 100)}.mcap"
        add(name, _bytes(_zero_tail(data, frac)))
        _both(p, "zeroed", name, OK_OR_DATA, None)


def _bag_cases(p: Plan, src: Path) -> None:
    data = src.read_bytes()
    recs = bag_records(data)
    stem = src.stem
    add = p.inputs.__setitem__
    for frac in (0.05, 0.5, 0.95):
        name = f"{stem}.cut{int(frac * 100)}.bag"
        add(name, _copy_with_sidecar(src, data[: int(len(data) * frac)]))
        _both(p, "truncated", name, OK_OR_DATA, None)
    by_op: dict[int, list[tuple[int, int]]] = {}
    for op, pos, n in recs:
        by_op.setdefault(op, []).append((pos, n))
    targets: dict[str, tuple[int, frozenset[int], str | None]] = {}
    if by_op.get(0x05):
        pos, n = by_op[0x05][0]
        targets["chunk-first"] = (pos + n // 2, DATA, r"chunk 0 .*corrupt|corrupt")
        pos, n = by_op[0x05][-1]
        targets["chunk-last"] = (pos + n // 2, DATA, r"corrupt")
        targets["chunk-header"] = (pos + 6, OK_OR_DATA, None)
    if by_op.get(0x04):
        pos, n = by_op[0x04][0]
        targets["index-data"] = (pos + n - 8, OK_OR_DATA, None)
    if by_op.get(0x07):
        pos, n = by_op[0x07][-1]
        targets["connection"] = (pos + n // 2, OK_OR_DATA, None)
    if by_op.get(0x06):
        pos, n = by_op[0x06][0]
        targets["chunk-info"] = (pos + n - 8, OK_OR_DATA, None)
    if by_op.get(0x03):
        pos, _ = by_op[0x03][0]
        targets["bag-header"] = (pos + 8, OK_OR_DATA, None)
    for label, (at, codes, message) in targets.items():
        name = f"{stem}.flip-{label}.bag"
        add(name, _copy_with_sidecar(src, _flip(data, at)))
        _both(p, "flipped", name, codes, message)
    for frac in (0.05, 0.5):
        name = f"{stem}.zero{int(frac * 100)}.bag"
        add(name, _copy_with_sidecar(src, _zero_tail(data, frac)))
        _both(p, "zeroed", name, OK_OR_DATA, None)


def _folder_cases(p: Plan, src: Path) -> None:
    files = {f.name: f.read_bytes() for f in src.iterdir() if f.is_file()}
    store = max((n for n in files if n not in ("metadata.yaml", "contactlog.yaml")), key=len)
    raw = files[store]
    add = p.inputs.__setitem__
    variants = {
        "flip": ({**files, store: _flip(raw, len(raw) // 2)}, DATA),
        "cut": ({**files, store: raw[: len(raw) // 2]}, DATA),
        "zero": ({**files, store: _zero_tail(raw, 0.3)}, DATA),
        "metadata-garbage": ({**files, "metadata.yaml": _garbage(300, 1)}, DATA),
        "no-metadata": ({k: v for k, v in files.items() if k != "metadata.yaml"}, DATA),
        "no-storage": ({k: v for k, v in files.items() if k != store}, DATA),
    }
    for label, (content, codes) in variants.items():
        name = f"{src.name}.{label}"
        add(name, _folder(content))
        cls = {"flip": "flipped", "cut": "truncated", "zero": "zeroed"}.get(label, "folder")
        _both(p, cls, name, codes, None)


def _csv_frame(src: Path) -> pd.DataFrame:
    return pd.read_csv(src)


def _csv_builder(src: Path, edit: Callable[[pd.DataFrame], pd.DataFrame | str]) -> Builder:
    def build(dst: Path) -> None:
        out = edit(_csv_frame(src))
        if isinstance(out, str):
            dst.write_text(out, encoding="utf-8")
        else:
            out.to_csv(dst, index=False)
        shutil.copyfile(_sidecar(src), _sidecar(dst))

    return build


def _csv_cases(p: Plan, src: Path) -> None:
    stem = src.stem
    add = p.inputs.__setitem__
    text = src.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    col = next(c for c in _csv_frame(src).columns if str(c).startswith("joint/"))

    def nan_few(df: pd.DataFrame) -> pd.DataFrame:
        df.loc[df.index[100:105], col] = np.nan
        return df

    def nan_many(df: pd.DataFrame) -> pd.DataFrame:
        df.loc[df.index[: len(df) // 5], col] = np.nan
        return df

    def inf_few(df: pd.DataFrame) -> pd.DataFrame:
        df.loc[df.index[200:203], col] = np.inf
        return df

    def text_cell(df: pd.DataFrame) -> pd.DataFrame:
        df[col] = df[col].astype(object)
        df.loc[df.index[41], col] = "n/a?"
        return df

    def backwards(df: pd.DataFrame) -> pd.DataFrame:
        half = len(df) // 2
        df.loc[df.index[half:], "time"] -= 2.0
        return df

    def swapped(df: pd.DataFrame) -> pd.DataFrame:
        i = len(df) // 3
        rows = df.iloc[[i + 1, i]].to_numpy()
        df.iloc[[i, i + 1]] = rows
        return df

    def duplicated(df: pd.DataFrame) -> pd.DataFrame:
        return pd.concat([df.iloc[:300], df.iloc[299:]], ignore_index=True)

    def gap(seconds: float, at: float) -> Callable[[pd.DataFrame], pd.DataFrame]:
        def edit(df: pd.DataFrame) -> pd.DataFrame:
            t = df["time"] - df["time"].iloc[0]
            return df[(t < at) | (t >= at + seconds)]

        return edit

    def gaps3(df: pd.DataFrame) -> pd.DataFrame:
        t = df["time"] - df["time"].iloc[0]
        keep = np.ones(len(df), dtype=bool)
        for at in (2.0, 5.0, 8.0):
            keep &= ~((t >= at) & (t < at + 0.3)).to_numpy()
        return df[keep]

    def no_time(df: pd.DataFrame) -> pd.DataFrame:
        return df.drop(columns=["time"])

    def joint_renamed(df: pd.DataFrame) -> pd.DataFrame:
        return df.rename(columns={c: c.replace(col.split("/")[1], "nojoint") for c in df.columns})

    edits: dict[
        str, tuple[Callable[[pd.DataFrame], pd.DataFrame | str], frozenset[int], str | None, str]
    ] = {
        "nan-few": (nan_few, OK, None, "csv"),
        "nan-many": (nan_many, DATA, r"NaN or inf", "csv"),
        "inf-few": (inf_few, OK, None, "csv"),
        "text-cell": (text_cell, DATA, rf"column {col}, row 42 \(line 43\)", "csv"),
        "backwards": (backwards, DATA, r"backwards", "csv"),
        "swapped-rows": (swapped, OK, None, "csv"),
        "duplicate-time": (duplicated, OK, None, "csv"),
        "rows3": (lambda df: df.iloc[:3], DATA, r"too short", "csv"),
        "rows1": (lambda df: df.iloc[:1], DATA, r"samples|too short", "csv"),
        "header-only": (lambda df: df.iloc[:0], DATA, r"no rows|too short|no messages", "csv"),
        "no-time-column": (no_time, DATA, r"time", "csv"),
        "joint-renamed": (joint_renamed, frozenset({1, 2}), r"nojoint|joint", "joints"),
        "gap2s": (gap(2.0, 4.0), OK, None, "gap"),
        "gap0.5s": (gap(0.5, 1.0), OK, None, "gap"),
        "gaps3": (gaps3, OK, None, "gap"),
        "ragged-extra": (
            lambda df: (
                "".join(lines[:50]) + lines[50].rstrip("\n") + ",1,2\n" + "".join(lines[51:])
            ),
            DATA,
            r"cannot parse",
            "csv",
        ),
        "ragged-short": (
            lambda df: (
                "".join(lines[:50])
                + ",".join(lines[50].split(",")[:3])
                + "\n"
                + "".join(lines[51:])
            ),
            OK_OR_DATA,
            None,
            "csv",
        ),
        "cut-midline": (lambda df: text[: len(text) // 2 + 7], OK, None, "truncated"),
        "bom": (lambda df: "\ufeff" + text, OK_OR_DATA, None, "csv"),
        "latin1-cell": (lambda df: text, DATA, r"not UTF-8|not a CSV", "csv"),
    }
    for label, (edit, codes, message, cls) in edits.items():
        name = f"{stem}.{label}.csv"
        if label == "latin1-cell":
            raw = text.encode("utf-8")
            k = raw.index(b"\n", len(raw) // 2) + 3
            add(name, _copy_with_sidecar(src, raw[:k] + b"\xe9" + raw[k + 1 :]))
        else:
            add(name, _csv_builder(src, edit))
        check = "gaps" if cls == "gap" else None
        p.add(
            Case(
                f"{cls}/{name}/analyze",
                cls,
                (*ANALYZE, f"{{in}}/{name}"),
                codes,
                message,
                outputs=("out",),
                check=check,
            )
        )
    for label in ("text-cell", "latin1-cell", "no-time-column", "cut-midline"):
        name = f"{stem}.{label}.csv"
        codes = OK if label == "cut-midline" else DATA
        p.add(
            Case(
                f"csv/{name}/inspect",
                "csv",
                ("inspect", f"{{in}}/{name}"),
                codes,
                r"row 42|UTF-8|time|CSV" if codes == DATA else None,
            )
        )
    for frac in (0.2, 0.7):
        name = f"{stem}.flip{int(frac * 100)}.csv"
        raw = src.read_bytes()
        add(name, _copy_with_sidecar(src, _flip(raw, int(len(raw) * frac), 4)))
        p.add(
            Case(
                f"flipped/{name}/analyze",
                "flipped",
                (*ANALYZE, f"{{in}}/{name}"),
                OK_OR_DATA,
                None,
                outputs=("out",),
            )
        )


def _garbage_cases(p: Plan) -> None:
    add = p.inputs.__setitem__
    cfg = "robot: {preset: anymal_b}\n"
    add("garbage.config.yaml", _text(cfg))
    for ext in (".mcap", ".bag", ".csv", ".db3", ".tsv", ""):
        for kind, data in (("garbage", _garbage(5000, len(ext))), ("empty", b"")):
            name = f"{kind}{ext or '-noext'}"
            add(name, _bytes(data))
            codes = DATA
            message = r"not an MCAP|not a ROS 1|not a CSV|empty|unknown log format|binary"
            p.add(
                Case(f"{kind}/{name}/analyze", kind, (*ANALYZE, f"{{in}}/{name}"), codes, message)
            )
            p.add(
                Case(
                    f"{kind}/{name}/analyze-config",
                    kind,
                    (*ANALYZE, "-c", "{in}/garbage.config.yaml", f"{{in}}/{name}"),
                    codes,
                    message,
                )
            )
            p.add(
                Case(f"{kind}/{name}/inspect", kind, ("inspect", f"{{in}}/{name}"), codes, message)
            )
    magic = {
        "magic-garbage.mcap": b"\x89MCAP0\r\n" + _garbage(4000, 11),
        "magic-garbage.bag": b"#ROSBAG V2.0\n" + _garbage(4000, 12),
    }
    for name, data in magic.items():
        add(name, _bytes(data))
        _both(p, "garbage", name, DATA, r"corrupt|cannot|not an MCAP|not a ROS")
    add(
        "magic-garbage-db3",
        _folder(
            {
                "metadata.yaml": b"rosbag2_bagfile_information: {}\n",
                "x.db3": b"SQLite format 3\x00" + _garbage(4000, 13),
            }
        ),
    )
    _both(p, "garbage", "magic-garbage-db3", DATA, None)
    for ext in (".mcap", ".bag", ".csv"):
        name = f"folder{ext}"
        add(name, _folder({"notes.txt": b"not a log\n"}))
        _both(p, "folder", name, DATA, r"not a ROS 2 bag|folder")


def _config_cases(p: Plan, log: Path, config: str) -> None:
    add = p.inputs.__setitem__
    base = yaml.safe_load(config)
    log_arg = f"{{in}}/{log.name}"
    add(log.name, _copy_with_sidecar(log, log.read_bytes()))

    def cfg(
        name: str,
        mutate: Callable[[dict], object] | None = None,
        text: str | None = None,
        raw: bytes | None = None,
    ) -> str:
        if raw is None:
            if text is None:
                data = json.loads(json.dumps(base))
                out = mutate(data) if mutate is not None else data
                text = yaml.safe_dump(out if out is not None else data, sort_keys=False)
            raw = text.encode("utf-8")
        add(f"{name}.yaml", _bytes(raw))
        return f"{{in}}/{name}.yaml"

    def topic(key: str, value: object) -> Callable[[dict], object]:
        def mutate(d: dict) -> object:
            d.setdefault("topics", {})[key] = value
            return d

        return mutate

    foot = next(iter((base.get("topics") or {}).get("foot_forces") or {"LF_FOOT": "/x"}))
    cases: list[tuple[str, str, str, frozenset[int], str | None]] = [
        ("topics", "missing-topic", cfg("missing-topic", topic("imu", "/nope")), DATA, r"/nope"),
        (
            "topics",
            "missing-joint-topic",
            cfg("missing-joints", topic("joint_states", "/nojs")),
            DATA,
            r"/nojs",
        ),
        (
            "topics",
            "missing-foot-topic",
            cfg("missing-foot", topic("foot_forces", {foot: "/no_force"})),
            DATA,
            r"/no_force",
        ),
        (
            "topics",
            "wrong-type",
            cfg("wrong-type", topic("imu", base["topics"].get("joint_states") or "/joint_states")),
            DATA,
            r"type",
        ),
        (
            "joints",
            "joint-not-in-urdf",
            cfg(
                "joint-map",
                lambda d: {**d, "joints": {"LF_HAA": "NO_SUCH_JOINT", "hip": "NO_SUCH_JOINT"}},
            ),
            frozenset({1, 2}),
            r"NO_SUCH_JOINT|joint",
        ),
        (
            "joints",
            "wrong-robot",
            cfg("wrong-robot", lambda d: {**d, "robot": {"preset": "go1"}}),
            frozenset({1, 2}),
            r"joint|URDF|foot",
        ),
        (
            "yaml",
            "syntax",
            cfg("syntax", text="robot: {preset: anymal_b\ntopics: [\n"),
            USAGE,
            r"line \d+",
        ),
        ("yaml", "tabs", cfg("tabs", text="robot:\n\tpreset: anymal_b\n"), USAGE, r"YAML"),
        ("yaml", "top-level-list", cfg("list", text="- robot\n- topics\n"), USAGE, r"mapping"),
        (
            "yaml",
            "unknown-key",
            cfg("unknown-key", lambda d: {**d, "robots": {}}),
            USAGE,
            r"robots",
        ),
        (
            "yaml",
            "unknown-nested-key",
            cfg("unknown-nested", topic("imus", "/imu")),
            USAGE,
            r"imus",
        ),
        (
            "yaml",
            "wrong-value-type",
            cfg("wrong-value", lambda d: {**d, "reconstruction": {"cutoff_hz": "fast"}}),
            USAGE,
            r"cutoff_hz",
        ),
        (
            "yaml",
            "out-of-range",
            cfg("out-of-range", lambda d: {**d, "alignment": {"gap_factor": 0.5}}),
            USAGE,
            r"gap_factor",
        ),
        ("yaml", "empty", cfg("empty", text=""), USAGE, r"robot"),
        (
            "yaml",
            "undecodable",
            cfg("undecodable", raw=b"robot:\n  preset: anymal_b\n#\xff\xfe\n"),
            USAGE,
            r"line 3",
        ),
        (
            "yaml",
            "unknown-preset",
            cfg("unknown-preset", lambda d: {**d, "robot": {"preset": "x9"}}),
            USAGE,
            r"x9",
        ),
        (
            "yaml",
            "missing-urdf",
            cfg("missing-urdf", lambda d: {**d, "robot": {"urdf": "nope.urdf", "feet": ["f"]}}),
            USAGE,
            r"nope.urdf",
        ),
        (
            "yaml",
            "unknown-estimator-key",
            cfg("unknown-est", lambda d: {**d, "estimators": {"gm": {"nope": 1}}}),
            USAGE,
            r"nope",
        ),
        ("yaml", "binary", cfg("binary", raw=_garbage(400, 21)), USAGE, r"UTF-8|YAML|line"),
    ]
    for cls, label, path, codes, message in cases:
        p.add(Case(f"{cls}/{label}", cls, (*ANALYZE, "-c", path, log_arg), codes, message))
    p.add(
        Case(
            "yaml/config-is-a-folder", "folder", (*ANALYZE, "-c", "{in}", log_arg), USAGE, r"folder"
        )
    )
    p.add(
        Case(
            "usage/missing-config",
            "usage",
            (*ANALYZE, "-c", "{in}/none.yaml", log_arg),
            USAGE,
            r"none.yaml",
        )
    )
    sets = {
        "no-equals": "clock",
        "empty-key": "=5",
        "unknown-key": "nope.x=1",
        "wrong-type": "reconstruction.cutoff_hz=abc",
        "estimator-key": "estimators.gm.nope=1",
        "out-of-range": "alignment.gap_factor=0",
        "not-a-section": "clock.x=1",
    }
    for label, item in sets.items():
        p.add(
            Case(
                f"set/{label}",
                "set",
                (*ANALYZE, "--set", item, log_arg),
                USAGE,
                r"--set|nope|gap_factor|cutoff_hz",
            )
        )
    usage = {
        "unknown-estimator": (*ANALYZE, "-e", "nope", log_arg),
        "start-beyond-end": (*ANALYZE, "--start", "1000", log_arg),
        "empty-range": (*ANALYZE, "--start", "5", "--end", "1", log_arg),
        "missing-log": (*ANALYZE, "{in}/no-such.mcap"),
        "missing-inspect": ("inspect", "{in}/no-such.mcap"),
        "missing-tune": ("tune", "{in}/no-such.mcap"),
        "missing-compare": ("compare", "{in}/no-such.json"),
        "unknown-option": (*ANALYZE, "--nope", log_arg),
        "compare-format": ("compare", "--format", "pdf", log_arg),
        "compare-metric": ("compare", "--metric", "speed", log_arg),
        "compare-variant": ("compare", "--variant", "nolabel", log_arg),
        "tune-estimator": ("tune", "-e", "nope", log_arg),
        "tune-grid": ("tune", "--grid", "gain", log_arg),
        "tune-grid-yaml": ("tune", "--grid", "gain=[1,", log_arg),
    }
    for label, argv in usage.items():
        p.add(Case(f"usage/{label}", "usage", argv, USAGE, None))


def _output_cases(p: Plan, log: Path, quick: Path) -> None:
    q = f"{{in}}/{quick.name}"
    p.inputs.setdefault(quick.name, _copy_with_sidecar(quick, quick.read_bytes()))

    def earlier(case: Path, _in: Path) -> None:
        (case / "out" / "figures").mkdir(parents=True)
        for n in ("report.json", "report.md", "events.csv", "estimates.parquet"):
            (case / "out" / n).write_text("earlier run\n")
        (case / "out" / "figures" / "contact_foot.png").write_bytes(b"png")

    def user_file_in_figures(case: Path, in_: Path) -> None:
        earlier(case, in_)
        (case / "out" / "figures" / "my_plot.png").write_bytes(b"the user's own figure")

    def user_file_top(case: Path, _in: Path) -> None:
        (case / "out").mkdir()
        (case / "out" / "thesis.tex").write_text("years of work")

    def symlink_inside(case: Path, in_: Path) -> None:
        earlier(case, in_)
        (case / "out" / "figures" / "link.png").symlink_to(in_ / quick.name)

    def out_is_file(case: Path, _in: Path) -> None:
        (case / "out").write_text("a file")

    def leftovers(case: Path, in_: Path) -> None:
        earlier(case, in_)
        dead = _dead_pid()
        (case / f".out.contactlog-{dead}-abcd.tmp").mkdir()
        (case / f".out.contactlog-{dead}-abcd.tmp" / "report.json").write_text("half")
        (case / f".out.contactlog-{dead}-ef01.old").mkdir()

    def rerun_dir(case: Path, _in: Path) -> None:
        (case / "rec.rrd").mkdir()

    def tune_dir(case: Path, _in: Path) -> None:
        (case / "best.yaml").mkdir()

    def compare_csv_dir(case: Path, _in: Path) -> None:
        (case / "table.csv").mkdir()

    def config_exists(case: Path, _in: Path) -> None:
        (case / "cfg.yaml").write_text("mine\n")

    out = ("analyze", "--out", "{case}/out", q)
    cases = [
        ("replaces-earlier", (*out, "--no-figures"), OK, None, earlier, ("out",)),
        ("user-file-in-figures", out, USAGE, r"figures/my_plot.png", user_file_in_figures, ()),
        ("user-file-top", out, USAGE, r"thesis.tex", user_file_top, ()),
        ("symlink-inside", out, USAGE, r"link.png", symlink_inside, ()),
        ("out-is-a-file", out, USAGE, r"not a directory", out_is_file, ()),
        ("out-is-cwd", ("analyze", "--out", ".", q), USAGE, r"current directory", None, ()),
        ("out-is-parent", ("analyze", "--out", "..", q), USAGE, r"current directory", None, ()),
        ("leftovers-removed", (*out, "--no-figures"), OK, None, leftovers, ("out",)),
        ("default-out", ("analyze", "--no-figures", q), OK, None, None, ("contactlog-out",)),
        ("rerun-suffix", (*out, "--rerun", "{case}/rec.mp4"), USAGE, r"\.rrd", None, ()),
        ("rerun-is-a-folder", (*out, "--rerun", "{case}/rec.rrd"), USAGE, r"folder", rerun_dir, ()),
        (
            "rerun-no-folder",
            (*out, "--rerun", "{case}/none/rec.rrd"),
            USAGE,
            r"does not exist",
            None,
            (),
        ),
        ("rerun-inside-out", (*out, "--rerun", "{case}/out/rec.rrd"), USAGE, r"outside", None, ()),
        (
            "rerun-written",
            (*out, "--no-figures", "--rerun", "{case}/rec.rrd"),
            OK,
            None,
            None,
            ("out", "rec.rrd"),
        ),
        (
            "tune-out-is-a-folder",
            ("tune", "--grid", "threshold_on=40", "--out", "{case}/best.yaml", q),
            USAGE,
            r"folder",
            tune_dir,
            (),
        ),
        (
            "compare-csv-is-a-folder",
            ("compare", "-e", "gm", "--out", "{case}/table", q),
            USAGE,
            r"table.csv",
            compare_csv_dir,
            (),
        ),
        (
            "compare-out-no-folder",
            ("compare", "-e", "gm", "--out", "{case}/none/table", q),
            USAGE,
            r"does not exist",
            None,
            (),
        ),
        (
            "write-config-exists",
            ("inspect", q, "--write-config", "{case}/cfg.yaml"),
            USAGE,
            r"--force",
            config_exists,
            (),
        ),
        (
            "write-config-folder",
            ("inspect", q, "--write-config", "{case}"),
            USAGE,
            r"folder",
            None,
            (),
        ),
    ]
    for label, argv, codes, message, setup, outputs in cases:
        fresh = label == "rerun-written"
        p.add(
            Case(
                f"output/{label}",
                "output",
                argv,
                codes,
                message,
                setup=setup,
                outputs=outputs,
                check="no-leftovers" if label == "leftovers-removed" else None,
                fresh=fresh,
            )
        )


def _dead_pid() -> int:
    """A process id that no live process has."""
    pid = 2**22 - 7
    while True:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return pid
        except PermissionError:
            pass
        pid -= 1


def _compare_cases(p: Plan, quick: Path) -> None:
    add = p.inputs.__setitem__
    q = f"{{in}}/{quick.name}"
    p.inputs.setdefault(quick.name, _copy_with_sidecar(quick, quick.read_bytes()))

    def good_report(dst: Path) -> None:
        from contactlog.pipeline import analyze_log
        from contactlog.report.json import write_report
        from contactlog.report.outputs import build_analysis_report

        analysis = analyze_log(quick, estimators=("gm",))
        write_report(dst, build_analysis_report(analysis))

    add("good.report.json", good_report)
    add("truncated.report.json", lambda d: d.write_bytes(b'{"format": "contactlog-report", "f'))
    add("foreign.report.json", _text('{"name": "not ours", "values": [1, 2]}\n'))
    add("list.report.json", _text("[1, 2, 3]\n"))
    add("binary.report.json", _bytes(_garbage(300, 31)))
    add("empty.report.json", _bytes(b""))

    def other_version(dst: Path) -> None:
        data = json.loads((dst.parent / "good.report.json").read_text())
        data["format_version"] = 99
        dst.write_text(json.dumps(data))

    def invalid_field(dst: Path) -> None:
        data = json.loads((dst.parent / "good.report.json").read_text())
        data["log"]["steps"] = "many"
        dst.write_text(json.dumps(data))

    add("version.report.json", other_version)
    add("invalid.report.json", invalid_field)
    add("dir.report.json", _folder({"x": b"1"}))
    for label in ("truncated", "foreign", "list", "binary", "empty", "version", "invalid", "dir"):
        p.add(
            Case(
                f"compare/{label}",
                "compare",
                ("compare", "{in}/good.report.json", f"{{in}}/{label}.report.json"),
                DATA,
                r"report|JSON|ROS 2|folder",
            )
        )
    p.add(
        Case(
            "compare/good-with-out",
            "compare",
            ("compare", "{in}/good.report.json", "--out", "{case}/table"),
            OK,
            None,
            outputs=("table.md", "table.csv", "table.tex"),
        )
    )
    p.add(
        Case(
            "compare/log-and-report",
            "compare",
            ("compare", "-e", "prob", "{in}/good.report.json", q),
            OK,
            None,
        )
    )


def _permission_cases(p: Plan, log: Path, quick: Path, folders: list[Path]) -> None:
    add = p.inputs.__setitem__
    q = f"{{in}}/{quick.name}"

    def locked(src: Path, data: bytes | None = None) -> Builder:
        def build(dst: Path) -> None:
            _copy_with_sidecar(src, src.read_bytes() if data is None else data)(dst)
            dst.chmod(0)

        return build

    def locked_sidecar(dst: Path) -> None:
        _copy_with_sidecar(quick, quick.read_bytes())(dst)
        _sidecar(dst).chmod(0)

    add(f"locked{log.suffix}", locked(log))
    add(
        f"locked{quick.suffix}" if quick.suffix != log.suffix else "locked2" + quick.suffix,
        locked(quick),
    )
    add(
        "locked-sidecar.csv" if quick.suffix == ".csv" else "locked-sidecar" + quick.suffix,
        locked_sidecar,
    )
    add("locked.yaml", lambda d: (d.write_text("robot: {preset: anymal_b}\n"), d.chmod(0)))
    add("locked.report.json", lambda d: (d.write_text("{}"), d.chmod(0)))
    if folders:
        src = folders[0]

        def locked_folder(dst: Path) -> None:
            shutil.copytree(src, dst)
            dst.chmod(0)

        def locked_store(dst: Path) -> None:
            shutil.copytree(src, dst)
            for f in dst.iterdir():
                if f.name not in ("metadata.yaml", "contactlog.yaml"):
                    f.chmod(0)

        add("locked-folder", locked_folder)
        add("locked-store", locked_store)

    def ro(case: Path, _in: Path) -> None:
        (case / "ro").mkdir()
        (case / "ro").chmod(0o555)

    def ro_out(case: Path, _in: Path) -> None:
        (case / "out" / "figures").mkdir(parents=True)
        (case / "out" / "report.json").write_text("earlier")
        (case / "out" / "figures").chmod(0o555)

    side = "locked-sidecar" + quick.suffix
    cases: list[tuple[str, tuple[str, ...], frozenset[int], str | None, Setup | None]] = [
        ("log-unreadable", (*ANALYZE, f"{{in}}/locked{log.suffix}"), USAGE, r"not readable", None),
        (
            "log-unreadable-inspect",
            ("inspect", f"{{in}}/locked{log.suffix}"),
            USAGE,
            r"not readable",
            None,
        ),
        ("sidecar-unreadable", (*ANALYZE, f"{{in}}/{side}"), USAGE, r"denied|cannot", None),
        (
            "config-unreadable",
            (*ANALYZE, "-c", "{in}/locked.yaml", q),
            USAGE,
            r"not readable",
            None,
        ),
        ("report-unreadable", ("compare", "{in}/locked.report.json"), USAGE, r"not readable", None),
        (
            "out-parent-read-only",
            ("analyze", "--out", "{case}/ro/out", q),
            USAGE,
            r"cannot write|denied",
            ro,
        ),
        (
            "out-read-only-inside",
            ("analyze", "--out", "{case}/out", q),
            USAGE,
            r"read-only|cannot|denied",
            ro_out,
        ),
        (
            "rerun-read-only",
            ("analyze", "--out", "{case}/out", "--rerun", "{case}/ro/r.rrd", q),
            USAGE,
            r"cannot write|denied",
            ro,
        ),
        (
            "tune-out-read-only",
            ("tune", "--grid", "threshold_on=40", "--out", "{case}/ro/best.yaml", q),
            USAGE,
            r"cannot write|denied",
            ro,
        ),
        (
            "compare-out-read-only",
            ("compare", "-e", "gm", "--out", "{case}/ro/t", q),
            USAGE,
            r"cannot write|denied",
            ro,
        ),
        (
            "write-config-read-only",
            ("inspect", q, "--write-config", "{case}/ro/c.yaml"),
            USAGE,
            r"cannot write|denied",
            ro,
        ),
    ]
    if quick != log:
        cases.append(
            (
                "csv-unreadable",
                (*ANALYZE, f"{{in}}/locked{quick.suffix}"),
                USAGE,
                r"not readable",
                None,
            )
        )
    if folders:
        cases.append(
            (
                "folder-unreadable",
                (*ANALYZE, "{in}/locked-folder"),
                USAGE,
                r"not readable",
                None,
            )
        )
        cases.append(
            ("store-unreadable", (*ANALYZE, "{in}/locked-store"), DATA, r"denied|cannot", None)
        )
    for label, argv, codes, message, setup in cases:
        p.add(
            Case(
                f"permission/{label}",
                "permission",
                argv,
                codes,
                message,
                runner="noroot",
                setup=setup,
            )
        )


def _signal_cases(p: Plan, log: Path) -> None:
    arg = f"{{in}}/{log.name}"
    p.inputs.setdefault(log.name, _copy_with_sidecar(log, log.read_bytes()))

    def earlier(case: Path, _in: Path) -> None:
        (case / "out").mkdir()
        (case / "out" / "report.json").write_text("earlier run\n")

    phases = {
        "TERM@reading": "reading",
        "TERM@reconstructing": "reconstructing",
        "TERM@rigid-body": "rigid-body",
        "TERM@estimator": "estimator",
        "TERM@evaluating": "evaluating",
        "TERM@writing": "writing",
        "INT@reading": "reading",
        "INT@writing": "writing",
        "HUP@writing": "writing",
    }
    for spec in phases:
        p.add(
            Case(
                f"signal/{spec.replace('@', '-')}",
                "signal",
                ("analyze", "--out", "{case}/out", "--rerun", "{case}/rec.rrd", arg),
                frozenset({130 if spec.startswith("INT") else 143}),
                None,
                runner="signal",
                signal=spec,
                setup=earlier,
            )
        )
    # One in a contactlog process of its own, end to end (the others are signalled inside a
    # warm worker: the same handlers and unwinding, without a process start each).
    p.add(
        Case(
            "signal/TERM-writing-own-process",
            "signal",
            ("analyze", "--out", "{case}/out", "--rerun", "{case}/rec.rrd", arg),
            frozenset({143}),
            None,
            runner="process",
            signal="TERM@writing",
            setup=earlier,
        )
    )
    p.add(
        Case(
            "signal/KILL-writing-then-rerun",
            "signal",
            ("analyze", "--out", "{case}/out", arg),
            OK,
            None,
            runner="signal",
            signal="KILL@writing",
            setup=earlier,
            outputs=("out",),
            check="no-leftovers",
            then=("analyze", "--no-figures", "--out", "{case}/out", arg),
        )
    )


def build(p: Plan, root: Path) -> None:
    """Write every input under `root/in/` and make each case's folder."""
    inputs = root / "in"
    inputs.mkdir(parents=True, exist_ok=True)
    order = sorted(p.inputs, key=lambda n: (n != "good.report.json", n))
    for name in order:
        target = inputs / name
        if not os.path.lexists(target):
            p.inputs[name](target)
    for case in p.cases:
        folder = root / "cases" / case.id
        folder.mkdir(parents=True, exist_ok=True)
        if case.setup is not None:
            case.setup(folder, inputs)


def iter_files(root: Path) -> Iterator[Path]:
    """Every file and folder under `root` (symbolic links not followed)."""
    for base, dirs, files in os.walk(root):
        for name in dirs + files:
            yield Path(base) / name


if __name__ == "__main__":  # python tests/corpus/corpus.py: the counts of docs/reliability.md
    import collections

    found = plan(Path(__file__).resolve().parents[2] / "sample_logs")
    counts = collections.Counter(c.cls for c in found.cases)
    print(f"{len(found.cases)} cases")
    for cls, n in sorted(counts.items()):
        print(f"{cls:12s} {n}")
