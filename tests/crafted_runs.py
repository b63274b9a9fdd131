"""A small real run on the simulated rig, and copies of it to damage: what the tests of untrusted run
directories (``test_untrusted_run_dirs.py``, ``test_run_dir_fuzz.py``) start from.

The run is one tilt-table position of HJY (3 steps) ending in its own certificate: ~3 s on virtual
time, with every kind of file a run directory has (journal, plan, rig and sensor files, a result,
the SDS archive, certificate JSON/PDF/XML, run.lock, the index row).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from rig.engine.runstore import ResultRow, RunIndex, RunRow
from tests.engine_runs import plan_for, run

PROCEDURE = """
    procedure: tiny_tilt
    requires: [imu, table]
    steps:
      - table.home
      - wait: 30 s
      - segment:
          label: tilt/HJY/pos1
          steps:
            - record: 20 s
            - repeat:
                count: 3
                as: n
                steps:
                  - segment:
                      label: "tilt/HJY/pos1/step{n:02d}"
                      steps:
                        - table.step: {direction: alternate}
                        - record: 20 s
      - analyze: {method: tilt, channel: HJY, segments: tilt/HJY/pos1}
      - analyze: {method: certificate}
    """

RESULT = "results/tilt-HJY-tilt_HJY_pos1.json"


def make_base_run(tmp: Path) -> Path:
    """The completed run's directory (in ``tmp/runs``)."""
    tmp.mkdir(parents=True, exist_ok=True)
    out = run(plan_for(tmp, PROCEDURE), tmp)
    assert out.status == "completed", out.message
    return out.run_dir


def copy_run(base: Path, root: Path) -> Path:
    """A copy of the run in ``root/runs/`` with its own index row (pointing at the copy)."""
    runs = root / "runs"
    runs.mkdir(parents=True)
    target = runs / base.name
    shutil.copytree(base, target, symlinks=True)
    index = RunIndex(base.parent / "index.sqlite")
    row = dict(index.run(base.name) or {})
    results = [ResultRow(name=r["name"], sensor=r["sensor"], channel=r["channel"], value=r["value"],
                         uncertainty=r["uncertainty"], unit=r["unit"], created=r["created"],
                         payload=json.loads(r["json"])) for r in index.results(base.name)]
    RunIndex(runs / "index.sqlite").replace_run(RunRow(**{**row, "directory": str(target),
                                                          "simulated": bool(row["simulated"])}), results)
    return target


def edit_journal(run_dir: Path, edit) -> None:
    """Rewrite each journal record through ``edit(record) -> record``."""
    path = run_dir / "journal.jsonl"
    lines = [json.dumps(edit(json.loads(line))) for line in path.read_text(encoding="utf-8").splitlines()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def edit_result(run_dir: Path, edit) -> None:
    """Rewrite the tilt result through ``edit(data) -> data`` (NaN and infinities written as JSON does)."""
    path = run_dir / RESULT
    path.write_text(json.dumps(edit(json.loads(path.read_text(encoding="utf-8")))), encoding="utf-8")
