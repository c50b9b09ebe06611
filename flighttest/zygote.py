"""A warm process that forks vehicle processes: a plant or an autopilot starts in milliseconds.

A fresh ``python -m autopilot`` spends about two seconds importing and loading its compiled
kernels before it serves. The zygote does that once (``tuning.flights.template.warm_template``)
and then forks a child per request that runs the process's ``main`` with the request's
arguments, as Android's zygote and Python's ``forkserver`` do. Each child is exactly what
``python -m plant ARGS`` or ``python -m autopilot ARGS`` would be, minus the start-up.

Protocol, on a Unix SOCK_SEQPACKET socket the parent passes as ``--socket-fd``:

* the zygote sends ``{"ready": true}`` once warm;
* the parent sends ``{"run": "plant"|"autopilot", "argv": [...], "log": PATH}`` with file
  descriptors attached (SCM_RIGHTS); ``{fd0}``, ``{fd1}``, ... in ``argv`` become their numbers
  in the child. The zygote answers ``{"pid": PID}``;
* when a child exits the zygote sends ``{"exited": PID, "code": CODE}``.

Children die with the zygote, and the zygote with its parent (``PR_SET_PDEATHSIG``); the
zygote exits when its socket closes.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import select
import signal
import socket
import sys
from pathlib import Path
from typing import NoReturn

from link.launch import become
from link.process import die_with_launcher

MAX_FDS = 8
MAINS = ("plant", "autopilot")


def _child(request: dict, fds: list[int]) -> NoReturn:
    """In the forked child: become the requested process (``link.launch.become``); with
    ``QUADSITL_PROFILE`` set, under cProfile, its statistics written beside its log
    (``LOG.prof``: where a vehicle's tick goes)."""
    os.setsid()
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    argv = [re.sub(r"\{fd(\d+)\}", lambda m: str(fds[int(m.group(1))]), arg)
            for arg in request["argv"]]

    def run() -> int:
        if request["run"] == "plant":
            from plant.__main__ import main
        else:
            from autopilot.__main__ import main
        if not os.environ.get("QUADSITL_PROFILE"):
            return main(argv)
        import cProfile
        profile = cProfile.Profile()
        try:
            return profile.runcall(main, argv)
        finally:
            profile.dump_stats(request["log"] + ".prof")

    become(run, Path(request["log"]), None, signal.SIGTERM)


def _send(sock: socket.socket, message: dict) -> None:
    try:
        sock.send(json.dumps(message).encode())
    except OSError:  # the parent is gone; the next receive ends the loop
        pass


def serve(sock: socket.socket) -> int:
    """Fork children on request until the socket closes; returns the exit code."""
    children: set[int] = set()
    while True:
        ready, _, _ = select.select([sock], [], [], 0.05)
        while children:  # reap and report every child that has exited
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            children.discard(pid)
            _send(sock, {"exited": pid, "code": os.waitstatus_to_exitcode(status)})
        if not ready:
            continue
        try:
            data, fds, _, _ = socket.recv_fds(sock, 65536, MAX_FDS)
        except OSError:
            return 0
        if not data:
            return 0
        try:
            request = json.loads(data)
            valid = (isinstance(request, dict) and request.get("run") in MAINS
                     and isinstance(request.get("argv"), list) and isinstance(request.get("log"), str)
                     and all(isinstance(a, str) for a in request["argv"]))
        except ValueError:
            valid = False
        if not valid:
            for fd in fds:
                os.close(fd)
            _send(sock, {"error": f"refused request {data[:200]!r}"})
            continue
        pid = os.fork()
        if pid == 0:
            sock.close()
            _child(request, fds)
        for fd in fds:
            os.close(fd)
        children.add(pid)
        _send(sock, {"pid": pid})


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m flighttest.zygote", description=__doc__.split(
        "\n\n")[0])
    p.add_argument("--socket-fd", type=int, required=True, help="the parent's SOCK_SEQPACKET end")
    args = p.parse_args(argv)
    die_with_launcher()
    sock = socket.socket(fileno=args.socket_fd)
    from tuning.flights.template import warm_template
    warm_template()
    _send(sock, {"ready": True})
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    return serve(sock)


if __name__ == "__main__":
    sys.exit(main())
