"""Start ``l1lab serve`` in its own process for load tests, and read its CPU and memory."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field


@dataclass
class LabProcess:
    """A lab server in a subprocess (so its CPU time is its own, not the clients')."""

    proc: subprocess.Popen
    port: int
    lines: list[str] = field(default_factory=list)

    @classmethod
    def start(cls, timeout: float = 90.0) -> LabProcess:
        env = dict(os.environ)
        env.pop("_VISER_PORT_OVERRIDE", None)
        proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "lab.cli", "serve", "--port", "0"],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
        )
        lines: list[str] = []
        deadline = time.monotonic() + timeout
        port = None
        assert proc.stdout is not None
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            m = re.search(r"l1lab is serving at http://[\d.]+:(\d+)", line)
            if m:
                port = int(m.group(1))
                break
        if port is None:
            proc.kill()
            raise RuntimeError("l1lab serve did not start:\n" + "".join(lines))
        lab = cls(proc, port, lines)
        threading.Thread(target=lab._drain, daemon=True).start()
        return lab

    def _drain(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def cpu_seconds(self) -> float:
        """User + system CPU time of the server process so far [s]."""
        with open(f"/proc/{self.proc.pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def rss_mb(self) -> float:
        with open(f"/proc/{self.proc.pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
        return float("nan")

    def threads(self) -> int:
        return len(os.listdir(f"/proc/{self.proc.pid}/task"))

    def stop(self) -> int:
        self.proc.terminate()
        try:
            return self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()

    def errors(self) -> list[str]:
        """Traceback or error lines the server printed."""
        return [ln for ln in self.lines if "Traceback" in ln or "Error" in ln]
