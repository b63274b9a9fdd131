"""The fuzz test's worker: runs ``rig certificate``, ``rig show`` and the TUI's History loading on
each crafted run directory, in one process (the imports take 2 s; a case takes well under one).

``python -m tests.run_dir_driver CASES.json`` reads a list of ``{"id", "run", "out"}`` and, for each
case and target, prints ``start <id> <target>`` before and ``done <json>`` after, flushed, so the
test can tell which one hangs. An exception that escapes a target is reported with its traceback,
as the console script would print it.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import traceback
from collections.abc import Callable
from pathlib import Path


def _history(run_dir: Path) -> int:
    """What the History tab does with the runs of the run's index: the status of each row from its
    directory, then the selected run's detail (rig/tui/app.py: reload_history, _show_run_detail)."""
    from rig.engine.runstore import IndexUnavailable, RunIndex
    from rig.tui.history_view import detail_lines, shown_status

    index = RunIndex(run_dir.parent / "index.sqlite")
    try:
        rows = index.runs()
    except IndexUnavailable as exc:  # the app shows the line
        print(exc, file=sys.stderr)
        return 2
    for row in rows:
        row["shown"] = shown_status(row, None)
        print("\n".join(detail_lines(row, index.results(row["id"]))))
    return 0


def _target(name: str, case: dict) -> Callable[[], int]:
    from rig.cli import main

    run, out = case["run"], case["out"]
    return {"certificate": lambda: main(["certificate", run, "--out", out]),
            "show": lambda: main(["show", run]),
            "history": lambda: _history(Path(run))}[name]


def run_case(case: dict, target: str) -> dict:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code: int | str = _target(target, case)()
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:  # noqa: BLE001 - reported as the console script would show it
            traceback.print_exc()
            code = "exception"
    return {"id": case["id"], "target": target, "code": code, "stderr": err.getvalue()[-4000:]}


def main(argv: list[str]) -> int:
    cases = json.loads(Path(argv[0]).read_text())
    for case in cases:
        for target in ("certificate", "show", "history"):
            print(f"start {case['id']} {target}", flush=True)
            print(f"done {json.dumps(run_case(case, target))}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
