"""A UDP relay between a plant and an autopilot process, for tests that tamper with their link."""

from __future__ import annotations

import socket
import threading


class Relay:
    """A relay on one socket, run by a thread: datagrams from the plant (at ``plant_port``) go
    to the autopilot (whoever else spoke last), the autopilot's go to the plant. Both processes
    trust the relay's address. Subclasses change what passes by overriding ``forward``."""

    def __init__(self, plant_port: int) -> None:
        self.plant = ("127.0.0.1", plant_port)
        self.autopilot = None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)  # a close() is seen within 0.1 s
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    def forward(self, data: bytes, target) -> None:
        """Pass ``data`` on to ``target`` (the plant's or the autopilot's address)."""
        self.sock.sendto(data, target)

    def _run(self) -> None:
        while self.running:
            try:
                data, sender = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:
                return
            if sender == self.plant:
                if self.autopilot is not None:
                    self.forward(data, self.autopilot)
            else:
                self.autopilot = sender
                self.forward(data, self.plant)

    def close(self) -> None:
        self.running = False
        self.thread.join(1.0)
        self.sock.close()
