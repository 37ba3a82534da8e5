"""`contactlog view FILE.rrd`: open a recording in the Rerun viewer, or say how to open it."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from contactlog.cli._common import echo, guarded, log
from contactlog.errors import DataError, UsageError

if TYPE_CHECKING:
    from rerun.experimental import ViewerClient

__all__ = [
    "ViewerLaunch",
    "check_rrd",
    "find_viewer",
    "has_display",
    "instructions",
    "launch",
    "screenshot",
    "view",
]

_RRD_MAGIC = b"RRF"
_STARTUP_S = 2.0
"""How long `view` watches a freshly spawned viewer for an immediate failure."""
_SETTLE_S = 6.0
"""Seconds a headless viewer gets to load and draw before the screenshot."""


@dataclass(frozen=True)
class ViewerLaunch:
    """What `launch` did: whether a viewer was started, and why not otherwise."""

    started: bool
    reason: str
    pid: int | None = None


def check_rrd(path: Path) -> None:
    """UsageError if `path` is missing, DataError if it is not a Rerun recording."""
    if not path.exists():
        raise UsageError(f"{path}: no such file; give the .rrd written by `analyze --rerun`")
    if not path.is_file():
        raise UsageError(f"{path}: is a folder; give a .rrd file")
    try:
        with path.open("rb") as fh:
            head = fh.read(4)
    except OSError as err:
        raise DataError(f"{path}: cannot read ({err.strerror}); check its permissions") from None
    if not head.startswith(_RRD_MAGIC):
        raise DataError(
            f"{path}: not a Rerun recording (no RRF header); write one with "
            "`contactlog analyze LOG --rerun FILE.rrd`"
        )


def find_viewer() -> Path | None:
    """The `rerun` executable: beside this Python (the rerun-sdk install), else on PATH."""
    names = ("rerun.exe", "rerun") if os.name == "nt" else ("rerun",)
    here = Path(sys.executable).parent
    for name in names:
        candidate = here / name
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    found = shutil.which("rerun")
    return Path(found) if found else None


def has_display() -> bool:
    """True where a native window can open: macOS, Windows, or a set DISPLAY / WAYLAND_DISPLAY."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def instructions(path: Path, reason: str) -> str:
    """How to open `path` by hand, with the reason the viewer was not started here."""
    return "\n".join(
        [
            f"not opening a viewer: {reason}",
            "open the recording with one of:",
            f"  rerun {path}",
            "      native viewer (the `rerun` executable comes with pip install rerun-sdk==0.41.*)",
            f"  rerun --web-viewer {path}",
            "      web viewer: open the link it prints (over ssh, forward ports 9090 and 9876)",
        ]
    )


def launch(path: Path, *, viewer: Path | None, startup_s: float = _STARTUP_S) -> ViewerLaunch:
    """Start `viewer` on `path`, detached; never waits longer than `startup_s`."""
    if viewer is None:
        return ViewerLaunch(False, "the `rerun` viewer executable was not found")
    if not has_display():
        return ViewerLaunch(False, "no display (DISPLAY and WAYLAND_DISPLAY are unset)")
    try:
        proc = subprocess.Popen(
            [str(viewer), str(path)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError as err:
        return ViewerLaunch(False, f"cannot start {viewer} ({err.strerror})")
    deadline = time.monotonic() + startup_s
    while time.monotonic() < deadline:
        code = proc.poll()
        if code is not None:
            if code == 0:
                return ViewerLaunch(True, "the viewer ran and exited", proc.pid)
            return ViewerLaunch(False, f"{viewer.name} exited with code {code} at start-up")
        time.sleep(0.05)
    return ViewerLaunch(True, "viewer started", proc.pid)


def screenshot(path: Path, out: Path, *, viewer: Path, at_s: float | None) -> None:
    """Render `path` in a headless viewer and save a PNG of the whole window to `out`."""
    from rerun.experimental import ViewerClient

    if out.suffix.lower() != ".png":
        raise UsageError(f"{out}: the screenshot must be a .png file")
    if not out.parent.is_dir():
        raise UsageError(f"{out}: folder {out.parent} does not exist; create it first")
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp.png")
    client = None
    try:
        client = ViewerClient.spawn(
            headless=True, port=_free_port(), hide_welcome_screen=True, executable_path=str(viewer)
        )
        client.open(str(path.resolve()))
        time.sleep(3.0)
        if at_s is not None:
            _seek(client, at_s)
        else:
            client.set_time(play_state="paused")
        time.sleep(_SETTLE_S)  # meshes load and the start-up notifications fade
        client.save_screenshot(str(tmp))
        os.replace(tmp, out)
    except (ConnectionError, RuntimeError, OSError, TimeoutError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DataError(
            f"{path}: headless screenshot failed ({first}); it needs a graphics stack "
            "(a GPU or Mesa lavapipe: apt-get install mesa-vulkan-drivers)"
        ) from None
    finally:
        tmp.unlink(missing_ok=True)
        if client is not None:
            with contextlib.suppress(Exception):  # a viewer that already died
                client.quit(timeout=5.0)


def _seek(client: ViewerClient, at_s: float) -> None:
    """Pause the viewer `at_s` seconds after the start of the recording's log clock."""
    import numpy as np

    from contactlog.report.rerun import TIMELINE

    state = client.get_state()
    line = next(
        (tl for rec in state.recordings for tl in rec.timelines if tl.name == TIMELINE), None
    )
    if line is None or line.start is None:
        raise DataError(
            f"the recording has no {TIMELINE!r} timeline; was it written by contactlog?"
        )
    ns = int(line.start) + round(at_s * 1e9)
    if line.time_type == "timestamp":
        client.set_time(TIMELINE, timestamp=np.datetime64(ns, "ns"), play_state="paused")
    else:
        client.set_time(TIMELINE, duration=np.timedelta64(ns, "ns"), play_state="paused")


def _free_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@guarded
def view(
    file: Annotated[Path, typer.Argument(help="A .rrd recording, e.g. from `analyze --rerun`.")],
    no_spawn: Annotated[
        bool, typer.Option("--no-spawn", help="Only print how to open the file.")
    ] = False,
    screenshot_png: Annotated[
        Path | None,
        typer.Option(
            "--screenshot",
            help="Render headless and save a PNG instead of opening "
            "a window (needs a GPU or Mesa lavapipe).",
        ),
    ] = None,
    at: Annotated[
        float | None,
        typer.Option("--at", help="With --screenshot: seconds after the recording's start."),
    ] = None,
) -> None:
    """Open a Rerun recording in the viewer; on a headless machine, print how to open it."""
    check_rrd(file)
    viewer = find_viewer()
    if screenshot_png is not None:
        if viewer is None:
            raise UsageError("--screenshot needs the `rerun` executable (pip install rerun-sdk)")
        screenshot(file, screenshot_png, viewer=viewer, at_s=at)
        echo(f"wrote {screenshot_png}")
        return
    if no_spawn:
        echo(instructions(file, "--no-spawn given"))
        return
    result = launch(file, viewer=viewer)
    if result.started:
        log.info("viewer pid %s", result.pid)
        echo(f"opened {file} in the Rerun viewer ({viewer})")
    else:
        echo(instructions(file, result.reason))
