"""Launching a plant-autopilot pair as two processes connected over UDP on free ports.

The plant binds an ephemeral port and prints it (``plant: listening on udp:HOST:PORT``); the
autopilot is started pointing at it. Both are children of the caller: ``close`` (or leaving the
``with`` block) sends SIGTERM, waits, and kills what is still alive, so no child outlives its
pair.

``ProcessPair`` starts two fresh interpreters (most of a second here: imports and the numba
cache). ``ForkedPair`` forks them from the calling process instead, which must be a warm
template that has already imported and compiled everything (``tuning.flights.template``): a
pair then starts in milliseconds. Forked children die with their parent (``die_with_parent``).
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Callable, NoReturn, Sequence

from link.process import die_with_parent


class LaunchError(RuntimeError):
    """A process of the pair failed to start or to finish in time; the message has its output."""


class ProcessPair:
    """A plant process and an autopilot process talking over loopback UDP."""

    def __init__(self, plant_args: Sequence[str], autopilot_args: Sequence[str],
                 env: dict | None = None) -> None:
        self.env = {**os.environ, **(env or {})}
        self.plant = subprocess.Popen(
            [sys.executable, "-m", "plant", "--port", "0", *plant_args], env=self.env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.plant.stdout.readline()
        if "listening on udp:" not in line:
            self.close()
            raise LaunchError(f"plant did not start: {line}{self.plant.stderr.read()}")
        self.plant_address = line.strip().rsplit("udp:", 1)[1]
        self.autopilot = subprocess.Popen(
            [sys.executable, "-m", "autopilot", "--plant", self.plant_address, *autopilot_args],
            env=self.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def wait(self, timeout_s: float) -> dict[str, tuple[int, str, str]]:
        """Wait for both to exit; {name: (return code, stdout, stderr)}. Raises on timeout."""
        deadline = time.monotonic() + timeout_s
        out = {}
        for name, proc in (("plant", self.plant), ("autopilot", self.autopilot)):
            try:
                stdout, stderr = proc.communicate(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.close()
                raise LaunchError(f"{name} did not finish within {timeout_s:g} s") from None
            out[name] = (proc.returncode, stdout, stderr)
        return out

    def close(self) -> None:
        """Stop both processes (SIGTERM, then SIGKILL after 2 s)."""
        for proc in (getattr(self, "autopilot", None), self.plant):
            if proc is not None and proc.poll() is None:
                proc.terminate()
        for proc in (getattr(self, "autopilot", None), self.plant):
            if proc is None:
                continue
            try:
                proc.communicate(timeout=2.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()

    def __enter__(self) -> "ProcessPair":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


Run = Callable[[], int]


def _fork(run: Run, stdout_path: Path, stderr_path: Path) -> int:
    """Fork a child that calls ``run()`` and exits with its return code; the child's pid."""
    pid = os.fork()
    if pid:
        return pid
    become(run, stdout_path, stderr_path)


def become(run: Run, stdout_path: Path, stderr_path: Path | None = None,
           parent_death: int = signal.SIGKILL) -> NoReturn:
    """In a freshly forked child: die with the parent (``parent_death``), default SIGINT and
    SIGTERM, write standard output to ``stdout_path`` and standard error to ``stderr_path``
    (None: the same file), call ``run()`` and exit with its code (1 on an exception, printed);
    never returns into the caller's stack."""
    code = 1
    try:
        die_with_parent(parent_death)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        for fd, path in ((1, stdout_path), (2, stderr_path)):
            if path is None:
                os.dup2(1, fd)
                continue
            opened = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(opened, fd)
            os.close(opened)
        sys.stdout = os.fdopen(1, "w", buffering=1, closefd=False)
        sys.stderr = os.fdopen(2, "w", buffering=1, closefd=False)
        code = int(run() or 0)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except BaseException:
        traceback.print_exc()
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


class ForkedPair:
    """A plant and an autopilot forked from this (warm) process, talking over loopback UDP.

    ``plant`` and ``autopilot`` are the two processes' loops, already built in this process
    with their sockets bound (so the pair needs no start-up handshake): each child calls its
    function and exits with the returned code. ``start_s`` is the wall time of the two forks.
    Output goes to ``NAME.out`` / ``NAME.err`` in ``workdir``.
    """

    def __init__(self, plant: Run, autopilot: Run, workdir: Path) -> None:
        self.workdir = Path(workdir)
        self.codes: dict[str, int] = {}
        t0 = time.perf_counter()
        self.pids = {name: _fork(run, self.workdir / f"{name}.out", self.workdir / f"{name}.err")
                     for name, run in (("plant", plant), ("autopilot", autopilot))}
        self.start_s = time.perf_counter() - t0

    def stderr(self, name: str) -> str:
        """What process ``name`` wrote to its standard error so far."""
        path = self.workdir / f"{name}.err"
        return path.read_text(errors="replace") if path.exists() else ""

    def _reap(self, name: str, block: bool) -> bool:
        """Collect ``name``'s exit code; True once it has exited."""
        if name in self.codes:
            return True
        done, status = os.waitpid(self.pids[name], 0 if block else os.WNOHANG)
        if done:
            self.codes[name] = os.waitstatus_to_exitcode(status)
        return bool(done)

    def wait(self, name: str, timeout_s: float) -> int | None:
        """Wait up to ``timeout_s`` for process ``name`` to exit; its exit code, or None."""
        if self._reap(name, block=False):
            return self.codes[name]
        fd = os.pidfd_open(self.pids[name])  # readable once the process has exited
        try:
            select.select([fd], [], [], max(0.0, timeout_s))
        finally:
            os.close(fd)
        return self.codes[name] if self._reap(name, block=False) else None

    def terminate(self, name: str, grace_s: float = 2.0) -> int:
        """SIGTERM ``name`` (it stops cleanly and writes its log), SIGKILL after ``grace_s``."""
        if not self._reap(name, block=False):
            os.kill(self.pids[name], signal.SIGTERM)
            if self.wait(name, grace_s) is None:
                os.kill(self.pids[name], signal.SIGKILL)
                self._reap(name, block=True)
        return self.codes[name]

    def close(self) -> None:
        """Kill whatever is still running and reap it: no child outlives the pair."""
        for name in self.pids:
            if not self._reap(name, block=False):
                os.kill(self.pids[name], signal.SIGKILL)
                self._reap(name, block=True)

    def __enter__(self) -> "ForkedPair":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()
