"""Running a set of processes as one: started in order, their output forwarded, stopped together.

``Supervisor.run`` starts each ``Child`` (after the one before has said it is ready: a child
with ``ready`` set gets ``--ready-fd N`` and writes its readiness message there,
``link.readiness``; no output line is read for it), forwards every line the children print to
standard output, prefixed with the child's name, and returns when

* it receives SIGINT or SIGTERM: it sends SIGTERM to every child (they stop cleanly and write
  their logs), waits for them (SIGKILL after ``grace_s``) and returns 0;
* a child exits on its own: it stops the others the same way, prints that child's exit code
  and last lines to standard error and returns 1.

The children run in their own session (a terminal's Ctrl-C reaches only the supervisor, which
stops them in order) and die with it if it is killed (``PR_SET_PDEATHSIG``), so none is left
behind.
"""

from __future__ import annotations

import os
import queue
import select
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import IO, Sequence

from link.process import die_with_parent
from link.readiness import NotReady, wait_ready


class SupervisorError(RuntimeError):
    """A child did not start; the message has its output."""


@dataclass(frozen=True)
class Child:
    """A process to run: its name (the prefix of its output), its command line, and whether it
    takes ``--ready-fd`` and says there when it is up (False: up once started)."""

    name: str
    argv: tuple[str, ...]
    ready: bool = False


def _child_setup() -> None:
    """In the child before exec: die with the supervisor."""
    die_with_parent(signal.SIGTERM)


class Supervisor:
    """Runs ``children`` as one unit (see the module docstring)."""

    def __init__(self, children: Sequence[Child], env: dict | None = None,
                 keep_lines: int = 20, ready_timeout_s: float = 120.0, grace_s: float = 5.0,
                 out: IO[str] | None = None) -> None:
        self.children = list(children)
        self.env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        self.keep_lines = keep_lines
        self.ready_timeout_s = ready_timeout_s
        self.grace_s = grace_s
        self.out = out or sys.stdout
        self.procs: dict[str, subprocess.Popen] = {}
        self.ready: dict[str, dict] = {}  # each child's readiness message
        self.last_lines: dict[str, deque] = {}
        self._lines: queue.Queue = queue.Queue()
        self._open: set[str] = set()  # children whose output has not ended yet
        self._stop_requested = False

    def request_stop(self, *_args) -> None:
        """Stop every child and return 0 (the SIGINT and SIGTERM handler)."""
        self._stop_requested = True

    def start(self) -> None:
        """Start the children in order, each once the one before is up; raises SupervisorError
        (after stopping what was started) if one exits or stays silent instead."""
        try:
            for child in self.children:
                self._start(child)
        except BaseException:
            self.stop()
            raise
        # reader threads only now: no thread runs while a child forks (preexec_fn is unsafe then)
        for child in self.children:
            self._open.add(child.name)
            threading.Thread(target=self._forward, args=(child.name,), daemon=True).start()

    def run(self, on_started=None) -> int:
        """Start, call ``on_started()``, then supervise until a stop request or a child's exit;
        the exit code (0 stopped on request, 1 a child ended on its own)."""
        previous = {sig: signal.signal(sig, self.request_stop)
                    for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            self.start()
            if on_started is not None:
                on_started()
            ended = None
            while not self._stop_requested and ended is None:
                self._print_lines(timeout_s=0.1)
                ended = next((name for name, proc in self.procs.items()
                              if proc.poll() is not None), None)
            self.stop()
            if ended is None or self._stop_requested:
                return 0
            code = self.procs[ended].returncode
            print(f"sitl: {ended} exited with code {code}; its last lines:", file=sys.stderr)
            for line in self.last_lines[ended]:
                print(f"  {line}", file=sys.stderr)
            return 1
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def stop(self) -> None:
        """SIGTERM every child still running (the last started first), SIGKILL after
        ``grace_s``; then print what they said."""
        for proc in reversed(list(self.procs.values())):
            if proc.poll() is None:
                proc.terminate()
        deadline = time.monotonic() + self.grace_s
        for proc in reversed(list(self.procs.values())):
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self._print_lines(timeout_s=0.0, until_closed=True)

    # --- inside -----------------------------------------------------------------------------

    def _start(self, child: Child) -> None:
        ready_r = ready_w = None
        argv = list(child.argv)
        if child.ready:
            ready_r, ready_w = os.pipe()
            argv += ["--ready-fd", str(ready_w)]
        try:
            proc = subprocess.Popen(argv, env=self.env, stdin=subprocess.DEVNULL,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                    bufsize=1, start_new_session=True, preexec_fn=_child_setup,
                                    pass_fds=() if ready_w is None else (ready_w,))
        finally:
            if ready_w is not None:
                os.close(ready_w)
        self.procs[child.name] = proc
        self.last_lines[child.name] = deque(maxlen=self.keep_lines)
        if ready_r is None:
            return
        # its lines are shown while it starts (read in this thread: no reader threads yet)
        deadline = time.monotonic() + self.ready_timeout_s
        output_open = True
        while time.monotonic() < deadline:
            watched = [ready_r] + ([proc.stdout] if output_open else [])
            readable, _, _ = select.select(watched, [], [], 0.1)
            if proc.stdout in readable:
                line = proc.stdout.readline()
                if line:
                    self._show(child.name, line.rstrip("\n"))
                else:
                    output_open = False
            if ready_r in readable:
                try:  # it reads the whole message (or the end of the pipe) and closes it
                    self.ready[child.name] = wait_ready(ready_r, 1.0)
                    return
                except NotReady:
                    ready_r = None
                    break
            elif proc.poll() is not None and not output_open:
                break
        if ready_r is not None:
            os.close(ready_r)
        proc.wait(timeout=self.grace_s) if proc.poll() is None else None
        raise SupervisorError(f"{child.name} did not start (exit code {proc.poll()}):\n"
                              + "\n".join(self.last_lines[child.name]))

    def _forward(self, name: str) -> None:
        """Reader thread: queue each line of child ``name``, then None when it closes."""
        for line in self.procs[name].stdout:
            self._lines.put((name, line.rstrip("\n")))
        self._lines.put((name, None))

    def _print_lines(self, timeout_s: float, until_closed: bool = False) -> None:
        """Print the queued lines: those there now after waiting up to ``timeout_s`` for the
        first, or (``until_closed``) all until every child's output has ended."""
        while not until_closed or self._open:
            try:
                name, line = self._lines.get(timeout=self.grace_s if until_closed else timeout_s)
            except queue.Empty:
                return
            if line is None:
                self._open.discard(name)
            else:
                self._show(name, line)
            timeout_s = 0.0

    def _show(self, name: str, line: str) -> None:
        self.last_lines[name].append(line)
        print(f"[{name}] {line}", file=self.out, flush=True)
