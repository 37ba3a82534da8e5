"""The bad-input corpus: every case ends as documented, in bounded memory and time, and leaves
the user's files as they were (docs/reliability.md).

The cases run in two long-lived worker processes (one per core) under an address-space limit
of 1.5 GB, with a 60 s alarm each; permission cases run in a third worker without root's
file-permission override; signal cases each get their own `contactlog` process, signalled
when it reports the phase. All cases are started at the first test and run in parallel; each
test then checks its own case.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SAMPLES = REPO / "sample_logs"
LIMIT_BYTES = int(1.5 * 2**30)
CASE_TIMEOUT_S = 60

_spec = importlib.util.spec_from_file_location("contactlog_corpus", HERE / "corpus.py")
assert _spec is not None and _spec.loader is not None
corpus = importlib.util.module_from_spec(_spec)
sys.modules["contactlog_corpus"] = corpus
_spec.loader.exec_module(corpus)

PLAN = corpus.plan(SAMPLES)
LEFTOVER = re.compile(r"(^\..*\.(tmp|old|probe)$)|(\.contactlog-\d+-)")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO), *(p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p)]
    )
    env["MPLBACKEND"] = "Agg"
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env["PYTHONFAULTHANDLER"] = "1"
    return env


_SIGNALLED = (  # default SIGINT/SIGHUP even when pytest runs under nohup or in the background
    "import faulthandler, resource, signal; "
    "signal.signal(signal.SIGINT, signal.default_int_handler); "
    "signal.signal(signal.SIGHUP, signal.SIG_DFL); "
    "resource.setrlimit(resource.RLIMIT_AS, ({0}, {0})); "
    "faulthandler.register(signal.SIGUSR1, all_threads=True); "
    "from contactlog.cli import main; main()"
)


class Worker:
    """A `worker.py` process serving cases; restarted when a case kills it."""

    def __init__(self, root: Path, noroot: bool = False) -> None:
        self.root = root
        self.noroot = noroot
        self.proc: subprocess.Popen[str] | None = None
        self.log = root / f"worker-{'noroot' if noroot else 'main'}-{id(self)}.log"
        self.lines: queue.Queue[str | None] = queue.Queue()

    def _start(self) -> None:
        errlog = self.log.open("a")
        self.proc = subprocess.Popen(
            [
                sys.executable,
                str(HERE / "worker.py"),
                str(LIMIT_BYTES),
                *(["--noroot"] if self.noroot else []),
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=errlog,
            text=True,
            env=_env(),
            cwd=self.root,
        )
        errlog.close()
        self.lines = queue.Queue()
        out = self.proc.stdout
        assert out is not None

        def pump(stream: IO[str], sink: queue.Queue[str | None]) -> None:
            for line in stream:
                sink.put(line)
            sink.put(None)

        threading.Thread(target=pump, args=(out, self.lines), daemon=True).start()
        ready = self.lines.get(timeout=300)
        if ready is None or "ready" not in ready:
            raise RuntimeError(f"corpus worker did not start: {self.log.read_text()[-2000:]}")

    def run(
        self, case_id: str, argv: list[str], cwd: Path, signal_spec: str | None = None
    ) -> dict[str, Any]:
        """One case; a dead or hung worker is reported as the case's result.

        With `signal_spec` (`NAME@phase`) the worker gets signal NAME as soon as the case's
        stderr shows `... phase`: the same unwinding as in a `contactlog` process of its own.
        """
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        assert self.proc is not None and self.proc.stdin is not None
        job: dict[str, Any] = {
            "id": case_id,
            "argv": argv,
            "cwd": str(cwd),
            "timeout": CASE_TIMEOUT_S,
        }
        ended = threading.Event()
        sent: list[float] = []
        if signal_spec is not None:
            errfile = self.root / "logs" / (case_id.replace("/", "_") + ".err")
            errfile.parent.mkdir(exist_ok=True)
            errfile.write_bytes(b"")
            job["stderr_path"] = str(errfile)
            name, phase = signal_spec.split("@")
            pid = self.proc.pid

            def watch() -> None:
                while not ended.wait(0.005):
                    if f"... {phase}".encode() in errfile.read_bytes():
                        os.kill(pid, _SIGNALS[name])
                        sent.append(time.perf_counter())
                        return

            threading.Thread(target=watch, daemon=True).start()
        began = time.perf_counter()
        try:
            self.proc.stdin.write(json.dumps(job) + "\n")
            self.proc.stdin.flush()
            line = self.lines.get(timeout=CASE_TIMEOUT_S + 30)
        except (BrokenPipeError, queue.Empty):
            line = None
        ended.set()
        if signal_spec is not None and not sent:
            return {
                "code": f"phase of {signal_spec} never reported",
                "stdout": "",
                "stderr": "",
                "wall_s": time.perf_counter() - began,
            }
        if line is None and signal_spec is not None and signal_spec.startswith("KILL"):
            self.proc.wait()
            return {
                "code": self.proc.returncode,
                "stdout": "",
                "stderr": "",
                "wall_s": time.perf_counter() - began,
            }
        if line is None:
            self.proc.kill()
            self.proc.wait()
            tail = self.log.read_text(errors="replace")[-3000:]
            return {
                "code": f"worker died (exit {self.proc.returncode})",
                "stdout": "",
                "stderr": tail,
                "wall_s": time.perf_counter() - began,
            }
        result: dict[str, Any] = json.loads(line)
        return result

    def close(self) -> None:
        """Stop the worker (the next `run` starts a new one)."""
        if self.proc is not None and self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


_SIGNALS = {
    "TERM": signal.SIGTERM,
    "INT": signal.SIGINT,
    "HUP": signal.SIGHUP,
    "KILL": signal.SIGKILL,
}


def run_signalled(argv: list[str], cwd: Path, spec: str) -> dict[str, Any]:
    """`contactlog ARGV` in its own process, sent signal NAME when it prints `... PHASE`."""
    name, phase = spec.split("@")
    began = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-c", _SIGNALLED.format(LIMIT_BYTES), *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        cwd=cwd,
    )
    assert proc.stderr is not None and proc.stdout is not None

    def hung() -> None:  # dump every thread's stack to stderr, then kill
        proc.send_signal(signal.SIGUSR1)
        time.sleep(3)
        proc.kill()

    timer = threading.Timer(3 * CASE_TIMEOUT_S, hung)  # a new process: imports, a busy CI
    timer.start()
    err: list[str] = []
    sent_at: float | None = None
    for line in proc.stderr:
        err.append(line)
        if sent_at is None and line.startswith(f"... {phase}"):
            proc.send_signal(_SIGNALS[name])
            sent_at = time.perf_counter()
    out = proc.stdout.read()
    proc.wait()
    timer.cancel()
    ended = time.perf_counter()
    code = proc.returncode if sent_at is not None else f"phase {phase!r} never reported"
    return {
        "code": code,
        "stdout": out,
        "stderr": "".join(err),
        "wall_s": ended - began,
        "after_signal_s": ended - (sent_at or began),
    }


# --- snapshots ---------------------------------------------------------------------------


def _digest(path: Path) -> str:
    if path.is_symlink():
        return "link:" + os.readlink(path)
    if path.is_dir():
        return "dir"
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except PermissionError:
        return f"unreadable:{path.stat().st_size}:{path.stat().st_mtime_ns}"


def snapshot(root: Path) -> dict[str, str]:
    """Relative path -> content digest of everything under `root`."""
    if not root.exists():
        return {}
    return {str(p.relative_to(root)): _digest(p) for p in corpus.iter_files(root)}


def _inputs_of(argv: list[str], inputs: Path) -> list[Path]:
    out = []
    for a in argv:
        path = Path(a)
        if path.is_relative_to(inputs) and os.path.lexists(path) and path != inputs:
            out.append(path)
            if path.suffix != ".yaml":
                side = path.with_name(path.name.rsplit(".", 1)[0] + ".contactlog.yaml")
                if side.exists():
                    out.append(side)
    return out


def _input_digests(paths: list[Path]) -> dict[str, str]:
    found: dict[str, str] = {}
    for p in paths:
        found[str(p)] = _digest(p)
        if p.is_dir() and os.access(p, os.R_OK | os.X_OK):
            found.update({str(q): _digest(q) for q in corpus.iter_files(p)})
    return found


@dataclass
class Outcome:
    """What one case did."""

    result: dict[str, Any]
    before: dict[str, str]
    after: dict[str, str]
    inputs_before: dict[str, str]
    inputs_after: dict[str, str]
    leftovers: list[str] = field(default_factory=list)


class Corpus:
    """Builds the corpus once and runs every case in the background."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.outcomes: dict[str, Outcome] = {}
        self.done: dict[str, threading.Event] = {c.id: threading.Event() for c in PLAN.cases}
        self.workers: list[Worker] = []
        self.started = time.perf_counter()
        self.wall_s = 0.0

    def start(self) -> None:
        """Build the inputs and start two slots and the permission slot."""
        corpus.build(PLAN, self.root)
        main: queue.Queue[Any] = queue.Queue()
        noroot: queue.Queue[Any] = queue.Queue()
        # Slow kinds first, so they overlap the many quick cases.
        order = sorted(PLAN.cases, key=lambda c: c.runner != "process")
        for case in order:
            (noroot if case.runner == "noroot" else main).put(case)
        slots = [
            (main, Worker(self.root)),
            (main, Worker(self.root)),
            (noroot, Worker(self.root, noroot=True)),
        ]
        self.remaining = len(PLAN.cases)
        self.lock = threading.Lock()
        for jobs, worker in slots:
            self.workers.append(worker)
            threading.Thread(target=self._slot, args=(jobs, worker), daemon=True).start()

    def _slot(self, jobs: queue.Queue[Any], worker: Worker) -> None:
        while True:
            try:
                case = jobs.get_nowait()
            except queue.Empty:
                worker.close()
                return
            try:
                self.outcomes[case.id] = self._run(case, worker)
            except Exception as err:  # the test reports it
                self.outcomes[case.id] = Outcome(
                    {"code": f"harness error: {err!r}", "stdout": "", "stderr": "", "wall_s": 0.0},
                    {},
                    {},
                    {},
                    {},
                )
            with self.lock:
                self.remaining -= 1
                if self.remaining == 0:
                    self.wall_s = time.perf_counter() - self.started
            self.done[case.id].set()

    def _run(self, case: Any, worker: Worker) -> Outcome:
        folder = self.root / "cases" / case.id
        argv = case.args(self.root)
        inputs = _inputs_of(argv, self.root / "in")
        before, inputs_before = snapshot(folder), _input_digests(inputs)
        if case.runner in ("signal", "process"):
            if case.runner == "process":
                result = run_signalled(argv, folder, case.signal)
            else:
                result = worker.run(case.id, argv, folder, case.signal)
            if case.then:
                first = result
                result = worker.run(case.id, case.args(self.root, case.then), folder)
                result["first"] = {k: first[k] for k in ("code", "stderr")}
        else:
            if case.fresh:
                worker.close()
            result = worker.run(case.id, argv, folder)
        after = snapshot(folder)
        leftovers = [str(p) for p in corpus.iter_files(self.root / "in") if LEFTOVER.search(p.name)]
        leftovers += [k for k in after if LEFTOVER.search(Path(k).name)]
        return Outcome(result, before, after, inputs_before, _input_digests(inputs), leftovers)

    def outcome(self, case_id: str) -> Outcome:
        """Wait for one case."""
        assert self.done[case_id].wait(timeout=1800), f"{case_id}: never ran"
        return self.outcomes[case_id]


@pytest.fixture(scope="session")
def running(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Corpus]:
    """The whole corpus, started in the background at the first test that needs it."""
    root = tmp_path_factory.mktemp("corpus")
    runner = Corpus(root)
    runner.start()
    yield runner
    for w in runner.workers:
        w.close()
    sys.stderr.write(f"\ncorpus: {len(PLAN.cases)} cases in {runner.wall_s:.1f} s\n")
    slow = sorted(runner.outcomes.items(), key=lambda kv: -float(kv[1].result["wall_s"]))
    for case_id, got in slow[:12]:
        sys.stderr.write(f"  {got.result['wall_s']:6.1f} s  {case_id}\n")


def _under(path: str, outputs: tuple[str, ...]) -> bool:
    return any(path == o or path.startswith(o + "/") for o in outputs)


def _check_gaps(folder: Path) -> None:
    report = json.loads((folder / "out" / "report.json").read_text())
    assert report["evaluation"]["gaps"] >= 1, report["evaluation"]
    assert report["evaluation"]["gap_excluded_samples"] > 0
    assert any("gap" in n for n in report["notes"])
    import pandas as pd

    events = pd.read_csv(folder / "out" / "events.csv")
    delays = events["delay_ms"].dropna().abs()
    assert delays.max() < 300.0, f"a delay of {delays.max()} ms: matched across a gap?"


CHECKS = {"gaps": _check_gaps, "no-leftovers": lambda folder: None}


@pytest.mark.parametrize("case", PLAN.cases, ids=[c.id for c in PLAN.cases])
def test_case(case: Any, running: Corpus) -> None:
    """One corpus case against every rule of docs/reliability.md."""
    got = running.outcome(case.id)
    res = got.result
    code, out, err = res["code"], res["stdout"], res["stderr"]
    context = f"\n--- stdout\n{out[-1500:]}\n--- stderr\n{err[-3000:]}"
    assert isinstance(code, int), f"{case.id}: {code}{context}"
    assert code in case.codes, f"{case.id}: exit {code}, documented {sorted(case.codes)}{context}"
    assert "Traceback" not in out + err and "internal error" not in out + err, context
    assert "panicked" not in err and "RUST_BACKTRACE" not in err, context
    took = res.get("after_signal_s", res["wall_s"])
    assert took < CASE_TIMEOUT_S, f"{case.id}: {took:.1f} s"
    errors = [line for line in err.splitlines() if line.lower().startswith("error:")]
    if code in (1, 2):
        assert len(errors) == 1, f"{case.id}: expected one error line{context}"
        if case.message is not None:
            assert re.search(case.message, errors[0]), f"{case.message!r} not in {errors[0]!r}"
    elif code == 0:
        assert not errors, context
    assert got.inputs_before == got.inputs_after, f"{case.id}: an input changed"
    assert not got.leftovers, f"{case.id}: temporary files left: {got.leftovers}"
    outputs = case.outputs if code == 0 else ()
    ours = [p for p in got.before if any(LEFTOVER.search(part) for part in Path(p).parts)]
    outputs = (*outputs, *ours)  # a dead run's leftovers may go: they are not the user's
    removed = [p for p in got.before if p not in got.after and not _under(p, outputs)]
    changed = [
        p
        for p in got.before
        if p in got.after and got.before[p] != got.after[p] and not _under(p, outputs)
    ]
    added = [p for p in got.after if p not in got.before and not _under(p, outputs)]
    assert not removed, f"{case.id}: the user's files were removed: {removed}"
    assert not changed, f"{case.id}: the user's files were changed: {changed}"
    assert not added, f"{case.id}: unexpected output {added}{context}"
    if code == 0 and case.check is not None:
        CHECKS[case.check](running.root / "cases" / case.id)
    if case.then:
        assert res["first"]["code"] == -signal.SIGKILL, res["first"]


def test_the_corpus_is_large_and_covers_every_class() -> None:
    classes = {c.cls for c in PLAN.cases}
    assert len(PLAN.cases) >= 150
    assert classes >= {
        "truncated",
        "flipped",
        "zeroed",
        "garbage",
        "empty",
        "folder",
        "permission",
        "csv",
        "gap",
        "topics",
        "joints",
        "yaml",
        "set",
        "usage",
        "output",
        "compare",
        "signal",
    }
