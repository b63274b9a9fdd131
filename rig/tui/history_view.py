"""What the History tab says of a past run: its status as its directory tells it, its results and its
certificates' verdicts.

The run directories are input like any other (:mod:`rig.run_input`): nothing here opens a FIFO or a
device (one would block the app's thread for ever), and a malformed file is one line of the run's
detail, never an exception that takes the app down.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict

from rig.certificate.limits import Limits
from rig.engine.run_state import run_status
from rig.engine.runstore import IndexUnavailable
from rig.history import History, reissue_text
from rig.noise_text import noise_texts, run_limits
from rig.result_text import row_payload, shown_of_row
from rig.run_input import RunFileError, load_run_json, validated


def shown_status(row: dict[str, Any], active_id: str | None) -> str:
    """The run's status as its directory tells it (:func:`~rig.engine.run_state.run_status`: the
    index still says 'running' for a run whose process died); the app's own run is running."""
    if row["id"] == active_id:
        return str(row["status"])
    return run_status(Path(row["directory"]), row["status"])[0]


class ConformityVerdict(BaseModel):
    channel: str
    verdict: str


class _Verdicts(BaseModel):
    """What the History shows of a certificate file (the rest of the model is not read)."""

    model_config = ConfigDict(extra="ignore")

    number: str = ""
    conformity: list[ConformityVerdict]


def certificate_lines(run_dir: Path) -> list[str]:
    """Each certificate of the run directory: its number and verdicts, and its PDF; a file that
    cannot be read is one line saying why."""
    out = []
    for p in sorted(run_dir.glob("certificate-*.json")):
        try:
            cert = validated(_Verdicts, load_run_json(run_dir, p.name, finite=False), p, what="certificate")
        except RunFileError as exc:
            out.append(f"  {str(exc).splitlines()[0]}")
            continue
        out.append(f"  certificate {cert.number}: {', '.join(f'{c.channel} {c.verdict}' for c in cert.conformity)}")
        out.append(f"  {p.with_suffix('.pdf')}")
    return out


def detail_lines(row: dict[str, Any], results: list[dict[str, Any]]) -> list[str]:
    """The run's detail: procedure, sensor and status (``row['shown']``), its scale factors with U
    (``results``: its rows of the run index), its certificates, then its noise figures with their
    verdicts (six lines a recording: the scale factors come first, where the panel shows them)."""
    lines = [f"{row['procedure']}  sensor {row['sensor']}  {row['shown']}"
             + (f": {row['message']}" if row.get("message") else "")]
    noise: list[str] = []
    limits: list[Limits | None] = []  # read once, for the first noise result
    for r in results:
        shown = shown_of_row(r)
        lines += [f"  {r['name']}: {s.text()}" for s in shown]
        payload = row_payload(r) if not shown else None
        if payload is not None:
            if not limits:
                limits.append(run_limits(Path(row["directory"])))
            noise += [f"  {r['name']}: {text}" for text in noise_texts(payload, limits[0])]
    lines += certificate_lines(Path(row["directory"])) + noise
    if len(lines) == 1:
        lines.append("  no results")
    return lines


def certificate_question(index: Path, row: dict[str, Any]) -> str:
    """What the TUI asks before it issues a certificate of the run ``row``: a new number, and whether
    these runs were certified before (a new one then re-issues that one)."""
    question = (f"Issue a calibration certificate of sensor {row['sensor']} from run {row['id']}? It takes a "
                "new certificate number, never used again.")
    try:
        before = History(index).same_runs(str(row["sensor"]), [str(row["id"])]) if index.is_file() else None
    except IndexUnavailable:
        before = None
    if before is not None:
        question += f"\n\nThis run was certified before: the new certificate would be {reissue_text(before)}."
    return question


__all__ = ["certificate_lines", "certificate_question", "detail_lines", "reissue_text", "shown_status"]
