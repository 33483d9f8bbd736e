"""Where a sweep's points run and what it keeps: local processes or a Dask cluster, the journal, its lock, the
progress bar."""

from __future__ import annotations

import concurrent.futures as cf
import fcntl
import json
import multiprocessing
import os
import socket
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from ocp.multistart import exit_with_parent

SCHEDULER_TIMEOUT = 10.0
"""Seconds to wait for a Dask scheduler to accept a connection and greet (``--scheduler-timeout``)."""

PARENT_POLL_SECONDS = 0.5
"""How often a local worker checks that the sweep that started it is still alive (it exits when it is not)."""

HANDSHAKE_LIMIT = 1 << 20
"""Largest first message (bytes) a Dask scheduler's greeting may announce; a larger one is another service."""


class SweepError(RuntimeError):
    """A sweep that cannot run or continue (a lock held, a journal it must not touch, a scheduler that is not
    one): the message is one line naming the folder, file or address; the command line exits 1."""


def _record(line: str, path: Path, number: int) -> dict[str, Any]:
    """One journal line as a record: a JSON object with a string ``_key`` (else :class:`SweepError`)."""
    try:
        rec = json.loads(line)
    except json.JSONDecodeError:
        raise SweepError(f"{path} line {number}: not JSON; this is not a sweep journal (use another --out)") from None
    if not isinstance(rec, dict) or not isinstance(rec.get("_key"), str):
        raise SweepError(f"{path} line {number}: not a sweep record (a JSON object with a _key); use another --out")
    return rec


def read_done(path: Path) -> dict[str, dict[str, Any]]:
    """The points a journal holds, by key. A last line without its newline is a write cut by a kill: not a
    record, so that point is solved again (:func:`drop_cut_line` removes it before anything is appended)."""
    done: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return done
    text = path.read_text(encoding="utf-8", errors="replace")
    lines = text.split("\n")
    complete = lines[:-1]  # the part after the last newline is empty, or a cut write
    for number, line in enumerate(complete, start=1):
        if line.strip():
            rec = _record(line, path, number)
            done[rec["_key"]] = rec
    return done


def drop_cut_line(path: Path) -> None:
    """Truncate a journal after its last newline, so the next record starts on a line of its own."""
    if not path.exists():
        return
    with open(path, "rb+") as fh:
        data = fh.read()
        if data and not data.endswith(b"\n"):
            fh.truncate(data.rfind(b"\n") + 1)
            fh.flush()
            os.fsync(fh.fileno())


def append(path: Path, record: dict[str, Any]) -> None:
    """Append ``record`` as one JSON line, flushed and fsynced: a finished point survives a kill right after."""
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(record) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


class FolderLock:
    """An exclusive ``fcntl.flock`` on ``OUT/sweep.lock``, held while a sweep writes ``OUT`` (a second sweep into
    the same folder is refused instead of destroying the first one's journal). The file stays; the lock goes
    with the process, even on SIGKILL."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / "sweep.lock"
        self._handle: IO[str] | None = None

    def __enter__(self) -> FolderLock:
        handle = open(self.path, "a+", encoding="utf-8")
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise SweepError(
                f"{self.path.parent}: another sweep is writing this folder ({holder}); use another --out"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}\n")
        handle.flush()
        self._handle = handle
        return self

    def __exit__(self, *exc: object) -> None:
        if self._handle is not None:
            self._handle.close()  # closing releases the lock
            self._handle = None


class Progress:
    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.total, self.done, self.enabled, self.t0 = total, done, enabled, time.perf_counter()

    def step(self, label: str) -> None:
        self.done += 1
        if self.enabled:
            width = 30
            filled = int(width * self.done / max(self.total, 1))
            elapsed = time.perf_counter() - self.t0
            bar = "#" * filled + "-" * (width - filled)
            print(f"\r[{bar}] {self.done}/{self.total} {elapsed:6.1f} s  {label[:50]:<50}", end="", file=sys.stderr)
            if self.done == self.total:
                print(file=sys.stderr)


def _host_port(address: str) -> tuple[str, int] | None:
    """``tcp://host:port`` or ``host:port`` as a pair; ``None`` for other protocols (not probed)."""
    rest = address.removeprefix("tcp://")
    if "://" in rest:
        return None
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        raise SweepError(f"--scheduler {address}: expected HOST:PORT or tcp://HOST:PORT")
    return host.strip("[]") or "127.0.0.1", int(port)


def _read_exactly(sock: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data


def probe_scheduler(address: str, timeout: float) -> None:
    """Check that ``address`` is a Dask scheduler before handing it to ``distributed``: it must accept a TCP
    connection and greet at once (a scheduler writes its handshake first: an 8-byte little-endian length, then
    that many bytes). A silent listener, a refused port or another service is a :class:`SweepError` saying what
    answered, within ``timeout`` seconds — never a hang or a huge allocation from a misread length."""
    pair = _host_port(address)
    if pair is None:
        return
    try:
        sock = socket.create_connection(pair, timeout=timeout)
    except TimeoutError:
        raise SweepError(f"--scheduler {address}: no connection within {timeout:g} s") from None
    except OSError as exc:
        raise SweepError(f"--scheduler {address}: cannot connect: {exc.strerror or exc}") from None
    with sock:
        try:
            head = _read_exactly(sock, 8)
        except TimeoutError:
            raise SweepError(
                f"--scheduler {address}: accepted the connection but sent nothing within {timeout:g} s "
                "(a Dask scheduler greets at once): not a Dask scheduler"
            ) from None
        except OSError as exc:
            raise SweepError(f"--scheduler {address}: connection failed: {exc.strerror or exc}") from None
        if len(head) < 8:
            raise SweepError(f"--scheduler {address}: closed the connection (answered {head!r}): not a Dask scheduler")
        (size,) = struct.unpack("<Q", head)
        if size > HANDSHAKE_LIMIT:
            try:
                more = sock.recv(56)
            except OSError:
                more = b""
            shown = (head + more).splitlines()[0][:60]
            raise SweepError(f"--scheduler {address}: answered {shown!r}: not a Dask scheduler")


def executor(
    workers: int, scheduler: Any, timeout: float = SCHEDULER_TIMEOUT
) -> tuple[Any, Callable[..., Any], Callable[[], None]]:
    """(submit, wait_first, close) for local processes or a Dask cluster (connected, with ``timeout``, here)."""
    if scheduler is None:
        # spawn, not fork: a forked child of a process with running threads (BLAS, Dask, IPOPT) can deadlock
        pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=exit_with_parent,
            initargs=(os.getpid(), PARENT_POLL_SECONDS),
        )

        def wait_first(futs: set[Any]) -> set[Any]:
            done, _ = cf.wait(futs, return_when=cf.FIRST_COMPLETED)
            return done

        return pool.submit, wait_first, lambda: pool.shutdown(wait=True, cancel_futures=True)
    try:
        import distributed
    except ImportError:
        raise SweepError("--scheduler needs the optional extra: pip install '.[cluster]'") from None
    if isinstance(scheduler, distributed.Client):
        client, own = scheduler, False
    else:
        probe_scheduler(str(scheduler), timeout)
        try:
            client = distributed.Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"--scheduler {scheduler}: {' '.join(str(exc).split())}") from None
        own = True

    def dask_wait(futs: set[Any]) -> set[Any]:
        return set(distributed.wait(list(futs), return_when="FIRST_COMPLETED").done)

    def submit(fn: Callable[..., Any], *args: Any) -> Any:
        return client.submit(fn, *args, pure=False)

    return submit, dask_wait, (lambda: client.close()) if own else (lambda: None)
