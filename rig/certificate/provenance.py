"""What a certificate says about where it came from: the software (version and git revision) and the
hash of every file it vouches for."""

from __future__ import annotations

import hashlib
import importlib.metadata
import subprocess
from pathlib import Path

from rig.certificate.model import DataFile
from rig.certificate.runs import source
from rig.run_dir import RunDir
from rig.text_file import open_regular


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open_regular(path) as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def data_files(runs: list[RunDir]) -> list[DataFile]:
    """The hash of every file of each run's ``data/`` tree: only regular files inside it (a symlink
    that leads out, or a FIFO or device, is refused: the certificate vouches for the run's own data)."""
    out = []
    for run in runs:
        # the archive's files: not the recorder's tail file (nor anything named with a leading '.'),
        # which a running run's own certificate step would otherwise hash as it changes
        for p in (f for f in run.data_files() if not f.name.startswith(".")):
            out.append(DataFile(path=source(run, p), sha256=sha256_file(p), bytes=p.stat().st_size))
    return out


def software(repo: Path) -> dict[str, str]:
    """The software that made the certificate: its version, and the git revision of ``repo`` if it is one."""
    try:
        version = importlib.metadata.version("sixcal")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - run from a source tree
        version = "unknown"
    out = {"name": "sixcal", "version": version}
    try:
        rev = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=False)
        if rev.returncode == 0:
            out["git"] = rev.stdout.strip()
    except OSError:
        pass
    return out
