"""What the History tab says of a past run: its results, its certificates' verdicts, its noise
figures, and the question asked before a certificate is issued (the files are read by
:mod:`rig.tui.run_files_view`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rig.certificate.limits import Limits
from rig.engine.runstore import IndexUnavailable
from rig.history import History, reissue_text
from rig.noise_text import noise_texts, run_limits
from rig.result_text import row_payload, shown_of_row
from rig.tui.run_files_view import certificate_lines, shown_status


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


__all__ = ["certificate_question", "detail_lines", "reissue_text", "shown_status"]
