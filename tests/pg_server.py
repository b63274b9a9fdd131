"""A real PostgreSQL server for the laboratory-store tests: initdb + pg_ctl in a temporary folder, on
a free loopback port, trust authentication, stopped at the end.

The binaries are those on PATH or the newest of ``/usr/lib/postgresql/*/bin`` (Debian's
``postgresql`` package; ``.ci/run`` installs it when it is missing). PostgreSQL refuses to run as
root, so under root the server runs as ``nobody`` through ``runuser``. Without binaries (or without a
way to leave root) the tests that need the server are skipped, saying why.
"""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
import tempfile
import uuid
from pathlib import Path

import pytest

USER = "sixcal"


def find_binary(name: str) -> str | None:
    """``name`` (initdb, pg_ctl) on PATH, else in the newest /usr/lib/postgresql/<n>/bin."""
    found = shutil.which(name)
    if found:
        return found
    candidates = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"),
                        key=lambda p: int(Path(p).parts[-3]) if Path(p).parts[-3].isdigit() else 0)
    return candidates[-1] if candidates else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class PgServer:
    """One server: ``url(db)`` for a database on it, ``stop()`` and ``start()`` (same data, same port)."""

    def __init__(self) -> None:
        initdb, self.pg_ctl = find_binary("initdb"), find_binary("pg_ctl")
        if initdb is None or self.pg_ctl is None:
            pytest.skip("no PostgreSQL server binaries (initdb, pg_ctl on PATH or in /usr/lib/postgresql/*/bin; "
                        "Debian: apt-get install postgresql): the laboratory-store tests need a real server")
        self.prefix: list[str] = []
        if os.geteuid() == 0:  # PostgreSQL will not run as root
            runuser = shutil.which("runuser")
            if runuser is None:
                pytest.skip("running as root without runuser: no way to start PostgreSQL as an unprivileged user")
            self.prefix = [runuser, "-u", "nobody", "--"]
        self.root = Path(tempfile.mkdtemp(prefix="sixcal-pg-"))
        self.data = self.root / "data"
        self.port = _free_port()
        if self.prefix:
            os.chown(self.root, 65534, 65534)
        out = self._run([initdb, "-D", str(self.data), "-U", USER, "--auth=trust", "-E", "UTF8", "--no-sync"])
        if out.returncode != 0:
            shutil.rmtree(self.root, ignore_errors=True)
            pytest.skip(f"initdb failed: {out.stderr.strip().splitlines()[-1:] or out.returncode}")
        self.start()

    def _run(self, cmd: list[str]) -> subprocess.CompletedProcess[str]:
        return subprocess.run(self.prefix + cmd, capture_output=True, text=True, timeout=120, cwd=self.root)

    def start(self) -> None:
        opts = (f"-p {self.port} -c listen_addresses=127.0.0.1 -k {self.root} -c fsync=off "
                "-c synchronous_commit=off -c full_page_writes=off -c max_connections=50")
        out = self._run([self.pg_ctl, "start", "-w", "-t", "60", "-D", str(self.data), "-o", opts,
                         "-l", str(self.root / "server.log")])
        if out.returncode != 0:
            log = (self.root / "server.log").read_text(errors="replace") if (self.root / "server.log").exists() else ""
            raise RuntimeError(f"pg_ctl start failed: {out.stderr}\n{log[-2000:]}")

    def stop(self) -> None:
        self._run([self.pg_ctl, "stop", "-w", "-m", "fast", "-D", str(self.data)])

    def url(self, db: str = "postgres") -> str:
        return f"postgresql://{USER}@127.0.0.1:{self.port}/{db}"

    def new_database(self) -> str:
        """A new, empty database; its URL."""
        import psycopg

        name = f"lab_{uuid.uuid4().hex[:12]}"
        with psycopg.connect(self.url(), autocommit=True) as conn:
            conn.execute(f"CREATE DATABASE {name}")
        return self.url(name)

    def close(self) -> None:
        self.stop()
        shutil.rmtree(self.root, ignore_errors=True)
