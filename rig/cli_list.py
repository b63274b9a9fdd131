"""Listings: ``rig sensors``, ``rig procedures``, ``rig runs`` and ``rig show RUN``, each with ``--json``.

They only read: the sensor inventory, the procedure files, ``runs/index.sqlite`` and a run's own
directory (``rig runs --repair`` rebuilds the index from the run directories). A missing or damaged
file is one line naming it and exit 2 (a damaged index: see :mod:`rig.cli`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rig.diagnostics import DiagnosticError
from rig.paths import DEFAULT_SENSORS, REPO_ROOT
from rig.run_statuses import STATUSES
from rig.units import format_duration

if TYPE_CHECKING:
    from rig.engine.runstore import RunIndex

# the models (pydantic) are imported by the commands that read files, so that the parser starts without them

DEFAULT_PROCEDURES = REPO_ROOT / "procedures"


def _emit(args: argparse.Namespace, data: Any, lines: list[str]) -> int:
    if args.json:
        print(json.dumps(data, indent=2, default=str))
    else:
        print("\n".join(lines))
    return 0


def _table(rows: list[list[str]], header: list[str]) -> list[str]:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return [fmt.format(*header).rstrip()] + [fmt.format(*map(str, r)).rstrip() for r in rows]


# ---------------------------------------------------------------- sensors
def sensors_data(path: Path) -> list[dict[str, Any]]:
    """Every unit of the inventory: serial, connected channels and scale factors."""
    from rig.config import load_sensors

    inv = load_sensors(path)
    out = []
    for s in inv.sensors:
        channels = {}
        for ch in ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ"):
            spec = s.channels.get(ch)
            connected = s.is_connected(ch)
            channels[ch] = {"connected": connected,
                            "scale_factor": inv.scale_factor(s, ch) if connected else None,
                            "source": spec.source if spec is not None else "nominal"}
        out.append({"serial": s.serial, "model": inv.model, "channels": channels,
                    "not_connected": [ch for ch, c in channels.items() if not c["connected"]]})
    return out


def cmd_sensors(args: argparse.Namespace) -> int:
    """The sensor inventory."""
    try:
        data = sensors_data(args.sensors)
    except DiagnosticError as exc:
        print(exc, file=sys.stderr)
        return 2
    rows = [[d["serial"], d["model"], *(f"{c['scale_factor']:.0f}" if c["connected"] else "nc"
                                       for c in d["channels"].values())] for d in data]
    return _emit(args, data, _table(rows, ["serial", "model", "HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ"]))


# ---------------------------------------------------------------- procedures
def procedures_data(folder: Path) -> list[dict[str, Any]]:
    """Every procedure file of ``folder``: name, title, parameters (type, default, help), instruments."""
    from rig.procedure.schema import ProcedureFile
    from rig.yaml_source import load_yaml, validate_model

    out = []
    for path in sorted(folder.glob("*.yaml")):
        entry: dict[str, Any] = {"file": str(path)}
        try:
            proc = validate_model(ProcedureFile, load_yaml(path))
        except DiagnosticError as exc:
            entry["error"] = str(exc.diagnostics[0]) if exc.diagnostics else "unreadable"
        else:
            entry.update(procedure=proc.procedure, title=proc.title, requires=proc.requires,
                         parameters={k: {"type": p.type, "default": p.default, "help": p.help}
                                     for k, p in proc.parameters.items()})
        out.append(entry)
    return out


def cmd_procedures(args: argparse.Namespace) -> int:
    """The procedure library."""
    if not args.dir.is_dir():
        print(f"rig procedures: error: {args.dir}: no such directory", file=sys.stderr)
        return 2
    data = procedures_data(args.dir)
    lines = []
    for d in data:
        if "error" in d:
            lines.append(f"{Path(d['file']).name}: invalid: {d['error']}")
            continue
        params = ", ".join(f"{k}={v['default']}" for k, v in d["parameters"].items())
        lines.append(f"{Path(d['file']).name}: {d['title'] or d['procedure']} "
                     f"[requires {', '.join(d['requires']) or 'nothing'}]" + (f"  ({params})" if params else ""))
    return _emit(args, data, lines)


# ---------------------------------------------------------------- runs
def _index(runs_dir: Path) -> RunIndex | None:
    path = runs_dir / "index.sqlite"
    from rig.engine.runstore import RunIndex

    return RunIndex(path) if path.is_file() else None


def cmd_runs(args: argparse.Namespace) -> int:
    """Past runs from ``runs/index.sqlite``, oldest first, with how each ended and why (``--repair``:
    rebuild the index from the run directories first)."""
    if args.repair:
        from rig.index_repair import repair_index

        if not args.runs_dir.is_dir():
            print(f"rig runs: error: {args.runs_dir}: no such directory", file=sys.stderr)
            return 2
        report = repair_index(args.runs_dir)
        print("\n".join(report.lines()), file=sys.stderr)
    from rig.engine.run_state import run_status

    index = _index(args.runs_dir)
    rows = index.runs(args.sensor) if index is not None else []
    for r in rows:  # the index is a cache a dead process leaves at 'running': the directory says
        r["status"], r["message"] = run_status(Path(r["directory"]), r["status"])
    wanted = {s for group in (args.status or []) for s in group}
    if wanted:
        rows = [r for r in rows if r["status"] in wanted]
    data = [{k: r[k] for k in ("id", "procedure", "sensor", "status", "started", "ended", "message", "directory")}
            for r in rows]
    lines = _table([[r["id"], r["status"], r["message"] or ""] for r in data], ["run", "status", "reason"])
    if not data:
        lines = [f"no runs in {args.runs_dir}" + (" matching" if args.sensor or wanted else "")]
    return _emit(args, data, lines)


def _statuses(text: str) -> list[str]:
    out = [s.strip() for s in text.split(",") if s.strip()]
    bad = [s for s in out if s not in STATUSES]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown status {', '.join(bad)} (one of {', '.join(STATUSES)})")
    return out


# ---------------------------------------------------------------- show
def _find(run: str, runs_dir: Path) -> Path | None:
    from rig.run_dir import RunDir

    for p in (Path(run), runs_dir / run):
        if RunDir(p).meta_file.is_file():
            return p
    return None


def show_data(run_dir: Path, runs_dir: Path) -> dict[str, Any]:
    """One run: its plan, how it ended and why, and its results (each of its files read once)."""
    from rig.run_files import check_resumable

    files = check_resumable(run_dir)  # every file the run needs, read as untrusted input
    run, meta, plan = files.run, files.meta, files.plan
    index = _index(run_dir.parent) or _index(runs_dir)
    row = index.run(meta.run_id) if index is not None else None
    results = index.results(meta.run_id) if index is not None else []
    status, reason = run.status()
    return {
        "run_id": meta.run_id, "directory": str(run_dir), "sensor": meta.sensor,
        "status": status, "reason": reason,
        "started": row["started"] if row else None, "ended": row["ended"] if row else None,
        "plan": {"procedure": plan.procedure, "title": plan.title, "parameters": plan.parameters,
                 "steps": plan.last_index, "duration_s": plan.total_duration},
        "results": _results(run_dir, results),
        "result_files": run.result_names(),
    }


def _results(run_dir: Path, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each scale factor of the run's results with its U, and each channel's noise figures."""
    from rig.noise_text import noise_texts, run_limits
    from rig.result_text import row_payload, shown_of_row

    out: list[dict[str, Any]] = []
    limits = None
    for r in rows:
        shown = shown_of_row(r)
        out += [{"name": r["name"], "channel": s.channel, "value": s.value, "uncertainty": s.expanded,
                 "unit": s.unit, "text": s.text()} for s in shown]
        payload = row_payload(r) if not shown else None
        if payload is not None:
            limits = limits or run_limits(run_dir)
            texts = noise_texts(payload, limits) or [f"{r['channel'] or ''}: curves, in results/{r['name']}.json"]
            out += [{"name": r["name"], "channel": text.split()[0].rstrip(":"), "value": None, "uncertainty": None,
                     "unit": None, "text": text} for text in texts]
    return out


def cmd_show(args: argparse.Namespace) -> int:
    """A run's plan, status, reason and results."""
    run_dir = _find(args.run, args.runs_dir)
    if run_dir is None:
        print(f"rig show: error: no run '{args.run}' (not a run directory, nor a run id in {args.runs_dir})",
              file=sys.stderr)
        return 2
    try:
        d = show_data(run_dir, args.runs_dir)
    except DiagnosticError as exc:
        print(exc, file=sys.stderr)
        return 2
    p = d["plan"]
    lines = [f"run       {d['run_id']}  ({d['directory']})",
             f"sensor    {d['sensor']}",
             f"plan      {p['procedure']}: {p['steps']} steps, {format_duration(p['duration_s'])} of machine time"
             + "".join(f"\n          {k} = {v}" for k, v in p["parameters"].items()),
             f"status    {d['status']}" + (f": {d['reason']}" if d["reason"] else ""),
             f"started   {d['started']}   ended {d['ended']}"]
    if d["results"]:
        lines.append("results (± expanded U)")
        lines += ["  " + line for line in _table([[r["name"], r["text"]] for r in d["results"]],
                                                 ["name", "result"])]
    else:
        lines.append("results   none")
    return _emit(args, d, lines)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rig sensors``, ``rig procedures``, ``rig runs`` and ``rig show``."""
    json_help = "print JSON on stdout instead of a table"
    p = sub.add_parser("sensors", help="list the sensors of the inventory")
    p.add_argument("--sensors", type=Path, default=DEFAULT_SENSORS, help="sensor inventory (default config/sensors.yaml)")
    p.add_argument("--json", action="store_true", help=json_help)
    p.set_defaults(func=cmd_sensors)

    p = sub.add_parser("procedures", help="list the procedure library")
    p.add_argument("--dir", type=Path, default=DEFAULT_PROCEDURES, help="folder of procedures (default procedures/)")
    p.add_argument("--json", action="store_true", help=json_help)
    p.set_defaults(func=cmd_procedures)

    p = sub.add_parser("runs", help="list past runs with their status and reason")
    p.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where runs are stored (default runs/)")
    p.add_argument("--sensor", help="only the runs of this serial number")
    p.add_argument("--status", type=_statuses, action="append", metavar="STATUS[,STATUS]",
                   help=f"only runs with this status ({', '.join(STATUSES)}; repeatable)")
    p.add_argument("--repair", action="store_true",
                   help="rebuild runs/index.sqlite from the run directories first (a damaged file is kept aside)")
    p.add_argument("--json", action="store_true", help=json_help)
    p.set_defaults(func=cmd_runs)

    p = sub.add_parser("show", help="one run: plan, status, reason, results")
    p.add_argument("run", help="run directory, or run id with --runs-dir")
    p.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where runs are stored (default runs/)")
    p.add_argument("--json", action="store_true", help=json_help)
    p.set_defaults(func=cmd_show)
