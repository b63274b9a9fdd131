"""``rig certificate`` and ``rig history``: calibration certificates and the calibration history.

``rig certificate RUN_DIR... [--sensor SERIAL] [--out DIR] [--limits FILE]`` composes the results of
the runs of one sensor into one certificate (PDF, JSON, StationXML) with a new, never reused number;
``rig certificate --all RUNS_DIR`` makes one per sensor found. A run still running or interrupted is
refused (``--all`` leaves it out) unless ``--provisional``, which marks the certificate PROVISIONAL.
``rig history SERIAL`` prints the certified scale factors over time and the drift between
calibrations. Bad input: one line naming the file (file:line:column for a limits file) and exit 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import TYPE_CHECKING

from rig.certificate.issue import DEFAULT_TEMPLATE, issue_certificate
from rig.cli_db import EXIT_UNREACHABLE, add_store_options
from rig.diagnostics import DiagnosticError

if TYPE_CHECKING:
    from rig.engine.store import RunStore
    from rig.lab_register import Register
    from rig.run_dir import RunDir

# the certificate machinery and the models the index and the run files are read with are imported
# when a command needs them, not whenever the `rig` command line starts


def _runs_by_sensor(runs_dir: Path) -> dict[str, list[RunDir]]:
    from rig.run_dir import RunDir

    out: dict[str, list[RunDir]] = defaultdict(list)
    for d in sorted(p for p in runs_dir.iterdir() if p.is_dir()):
        run = RunDir(d)
        if run.has_meta():
            try:
                out[run.meta().sensor].append(run)
            except ValueError as exc:  # a damaged run.json: the other runs are certified all the same
                print(f"rig certificate: {d} left out: {str(exc).splitlines()[0]}", file=sys.stderr)
    return out


def _complete(run: RunDir) -> bool:
    """``--all`` leaves out a run that is still running or was interrupted, and says so."""
    why = run.state().why_not_complete()
    if why is not None:
        print(f"rig certificate: {run.path} left out: {why} (--provisional takes it in)", file=sys.stderr)
    return why is None


def _has_calibration(run: RunDir) -> bool:
    from rig.certificate.methods import CALIBRATION_METHODS
    from rig.certificate.runs import certified_analyses, load_run

    try:
        return any(a.method in CALIBRATION_METHODS for a in certified_analyses(load_run(run)))
    except ValueError as exc:  # a damaged file of the run (named): the other runs are certified all the same
        print(f"rig certificate: {run.path} left out: {str(exc).splitlines()[0]}", file=sys.stderr)
        return False


def cmd_certificate(args: argparse.Namespace) -> int:
    from analysis.io import AnalysisInputError
    from rig.engine.store import LabStoreUnavailable
    from rig.history import reissue_text

    try:
        if args.all is not None:
            if args.runs:
                raise AnalysisInputError("give either RUN_DIR... or --all RUNS_DIR, not both")
            if not args.all.is_dir():
                raise AnalysisInputError(f"{args.all}: no such directory")
            groups = {s: [r for r in runs if _has_calibration(r) and (args.provisional or _complete(r))]
                      for s, runs in _runs_by_sensor(args.all).items() if args.sensor is None or s == args.sensor}
            groups = {s: r for s, r in groups.items() if r}
            if not groups:
                raise AnalysisInputError(f"{args.all}: no run with a scale-factor result")
        else:
            if not args.runs:
                raise AnalysisInputError("give one or more run directories, or --all RUNS_DIR")
            for r in args.runs:
                if not r.is_dir():
                    raise AnalysisInputError(f"{r}: no such directory")
            groups = {args.sensor or "": list(args.runs)}
        index = args.all / "index.sqlite" if args.all is not None else None
        for serial, runs in groups.items():
            t0 = time.perf_counter()
            cert, paths = issue_certificate(runs, serial=serial or None, out_dir=args.out, limits_path=args.limits,
                                            template=args.template, index=index, provisional=args.provisional,
                                            lab_path=args.lab)
            took = time.perf_counter() - t0
            print(f"certificate {cert.number} for sensor {cert.item.serial} ({took:.1f} s)"
                  + (f", {cert.provisional}" if cert.provisional else "")
                  + (f", {reissue_text(cert.reissue_of)}" if cert.reissue_of else "") + ":", file=sys.stderr)
            for kind in ("pdf", "json", "xml"):
                print(paths[kind])
    except DiagnosticError as exc:
        for d in exc.diagnostics:
            print(d, file=sys.stderr)
        return 2
    except LabStoreUnavailable as exc:
        print(f"rig certificate: error: {exc}; no certificate number can be issued while the register is "
              "away (nothing was written; run it again when the server answers)", file=sys.stderr)
        return EXIT_UNREACHABLE
    except (AnalysisInputError, KeyError, OSError, ValueError) as exc:
        print(f"rig certificate: error: {str(exc).strip().splitlines()[0]}", file=sys.stderr)
        return 2
    return 0


def cmd_history(args: argparse.Namespace) -> int:
    from rig.cli_db import lab_url_of
    from rig.engine.store import LabStoreUnavailable

    try:
        return _history(args, lab_url_of(args))
    except LabStoreUnavailable as exc:
        print(f"rig history: error: {exc}", file=sys.stderr)
        return EXIT_UNREACHABLE


def _history(args: argparse.Namespace, lab_url: str | None) -> int:
    """``rig history`` from the laboratory store at ``lab_url`` (every rig's runs), else the run index."""
    from rig.engine.lab_pg import LabRunStore
    from rig.engine.runstore import RunIndex
    from rig.history import History, drift_table, run_results
    from rig.lab_register import LabRegister

    index = args.runs_dir / "index.sqlite"
    store: RunStore
    register: Register | History  # what is read of it: entries()
    if lab_url is not None:
        store, register, where = LabRunStore(lab_url), LabRegister(lab_url), LabRunStore(lab_url).server
    elif not index.is_file():
        print(f"rig history: error: {index}: no run index", file=sys.stderr)
        return 2
    else:
        store, register, where = RunIndex(index), History(index), str(index)
    rows = drift_table(register.entries(args.serial))
    per_run = run_results(store, args.serial)
    runs = store.runs(args.serial)
    if not rows and not runs:
        known = sorted({r["sensor"] for r in store.runs() if r["sensor"]})
        print(f"rig history: error: no run and no calibration of sensor {args.serial!r} in {where} "
              f"(sensors there: {', '.join(known) or 'none'})", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"serial": args.serial, "calibrations": rows, "run_results": per_run,
                          "runs": [{k: r[k] for k in ("id", "rig", "procedure", "status", "started", "ended")}
                                   for r in runs]}))
        return 0
    if not rows:
        print(f"no certified calibration of sensor {args.serial} in {where}")
    else:
        _print_calibrations(args.serial, rows)
    print(f"\nruns of sensor {args.serial} in {where}, oldest first:")
    for r in runs:
        print(f"  {r['started'][:19]}  {r['rig']:<16} {r['status']:<10} {r['id']}")
    if per_run:
        print(f"\nanalysis results of the runs of sensor {args.serial} (U, k = 2):")
        for r in per_run:
            print(f"  {r['started'][:19]}  {r['run_id']:<48} {r['name']:<32} {r['text']}")
    return 0


def _print_calibrations(serial: str, rows: list[dict]) -> None:
    from rig.result_text import value_text

    print(f"sensor {serial}: certified scale factors (U, k = 2), drift from the calibration before")
    print(f"{'ended':<11} {'certificate':<16} {'axis':<5} {'method':<26} {'scale factor ± U':>22} "
          f"{'drift':>10} {'per year':>10} {'drift/Uc':>9}")
    for r in rows:
        drift = "" if r.get("drift") is None else f"{r['drift']:+10.1f}"
        if r.get("reissue_of"):
            drift = f"re-issue of {r['reissue_of']}"
        per_year = "" if r.get("drift_per_year") is None else f"{r['drift_per_year']:+10.1f}"
        en = "" if r.get("drift_en") is None else f"{r['drift_en']:+9.2f}"
        value = value_text(r["scale_factor"], r["expanded_uncertainty"])
        print(f"{r['calibration_end'][:10]:<11} {r['certificate']:<16} {r['channel']:<5} {r['method']:<26} "
              f"{value:>22} {drift:>10} {per_year:>10} {en:>9}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rig certificate`` and ``rig history``."""
    p = sub.add_parser("certificate", help="calibration certificate (PDF, JSON, StationXML) from runs of one sensor")
    p.add_argument("runs", nargs="*", type=Path, metavar="RUN_DIR", help="run directories of one sensor")
    p.add_argument("--all", type=Path, metavar="RUNS_DIR", help="one certificate per sensor found in RUNS_DIR")
    p.add_argument("--sensor", metavar="SERIAL", help="only the runs of this sensor")
    p.add_argument("--out", type=Path, metavar="DIR", help="where to write the files (default: the last run directory)")
    p.add_argument("--limits", type=Path, metavar="FILE",
                   help="acceptance limits (default: config/limits/<MODEL>.yaml of the sensor's model)")
    p.add_argument("--template", type=Path, default=DEFAULT_TEMPLATE,
                   help="Typst template of the PDF (files beside it, e.g. a logo, are available to it)")
    p.add_argument("--lab", type=Path, metavar="FILE", default=None,
                   help="the laboratory's name, address and accreditation (default: config/laboratory.yaml)")
    p.add_argument("--provisional", action="store_true",
                   help="certify runs that are still running or were interrupted: the certificate is marked "
                        "PROVISIONAL on every page and in its JSON, and enters no calibration history")
    p.set_defaults(func=cmd_certificate)

    p = sub.add_parser("history", help="certified scale factors of a sensor over time, with the drift")
    p.add_argument("serial", metavar="SERIAL")
    p.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where runs are stored (default runs/)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_store_options(p)
    p.set_defaults(func=cmd_history)
