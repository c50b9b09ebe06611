"""Launching a plant-autopilot pair as two processes connected over UDP on free ports.

The plant binds an ephemeral port and prints it (``plant: listening on udp:HOST:PORT``); the
autopilot is started pointing at it. Both are children of the caller: ``close`` (or leaving the
``with`` block) sends SIGTERM, waits, and kills what is still alive, so no child outlives its
pair.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from typing import Sequence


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
