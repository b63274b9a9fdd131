"""``rig monitor``: deployed sensors' state of health against their certificates; ``rig sim-deploy``:
a simulated deployment (an SDS archive with injected faults and the unit's certificate) to monitor.

Exit status of ``rig monitor``: 0 no day flagged, 1 a day flagged, 2 a usage or input error (the
message names the file).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from datetime import date
from pathlib import Path

DEFAULT_OUT = "monitor"


def _day(text: str) -> date:
    try:
        return date.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a date (YYYY-MM-DD): {text!r}") from None


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"not a positive whole number: {text!r}")
    return n


def _positive(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"not a positive number: {text!r}")
    return x


def normal_gravity(latitude_deg: float, height_m: float) -> float:
    """WGS84 normal gravity (Somigliana) with the free-air gradient, m/s²."""
    s2 = math.sin(math.radians(latitude_deg)) ** 2
    gamma = 9.7803253359 * (1 + 0.00193185265241 * s2) / math.sqrt(1 - 0.00669437999013 * s2)
    return gamma - 3.086e-6 * height_m


def _error(msg: str) -> int:
    print(f"rig monitor: error: {msg}", file=sys.stderr)
    return 2


def cmd_monitor(args: argparse.Namespace) -> int:
    from rig.monitor.job import StationDayJob, days_in_archive
    from rig.monitor.limits import default_monitor_limits_path, load_monitor_limits
    from rig.monitor.references import MonitorInputError, load_references
    from rig.yaml_source import DiagnosticError

    archive = Path(args.archive)
    if not archive.is_dir():
        return _error(f"{archive}: no such archive folder")
    try:
        refs = load_references(Path(args.inventory), Path(args.certificate) if args.certificate else None)
        limits = load_monitor_limits(args.limits or default_monitor_limits_path("IMU50"))
    except MonitorInputError as exc:
        return _error(str(exc))
    except DiagnosticError as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"{exc.filename}: {exc.strerror}")
    if args.station:
        refs = [r for r in refs if r.station in args.station or f"{r.network}.{r.station}" in args.station]
        if not refs:
            return _error(f"{args.inventory}: no station {', '.join(args.station)}")
    jobs = []
    for ref in refs:
        g = args.gravity or normal_gravity(ref.latitude_deg, ref.elevation_m)
        g_u = args.gravity_uncertainty if args.gravity_uncertainty is not None else (5e-5 if args.gravity else 5e-4)
        for d in days_in_archive(archive, ref):
            if (args.start and d < args.start) or (args.end and d > args.end):
                continue
            jobs.append(StationDayJob(archive=str(archive), reference=ref, limits=limits, day=d, gravity=g,
                                      gravity_u=g_u))
    if not jobs:
        return _error(f"{archive}: no day of {', '.join(f'{r.network}.{r.station}' for r in refs)} "
                      "in the archive (SDS layout YEAR/NET/STA/CHAN.D/...) within the dates given")
    return _run(args, jobs)


def _run(args: argparse.Namespace, jobs: list) -> int:
    from rig.monitor.dispatch import run_dask, run_serial
    from rig.monitor.output import summaries, write_days, write_summaries

    t0 = time.perf_counter()
    if args.serial:
        days = run_serial(jobs)
    else:
        days = run_dask(jobs, scheduler=args.scheduler, workers=args.workers)
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    write_days(out, days)
    sums = summaries(days)
    write_summaries(out, sums)
    reports = [] if args.no_report else _reports(out, sums, days)
    _print_table(days, sums, out, elapsed, "serial" if args.serial else (args.scheduler or "local Dask cluster"))
    for p in reports:
        print(f"report {p}")
    return 1 if any(d.flags for d in days) else 0


def _reports(out: Path, sums: list, days: list) -> list[Path]:
    from rig.monitor.report import render_report

    paths = []
    for s in sums:
        mine = [d for d in days if (d.network, d.station, d.location) == (s.network, s.station, s.location)]
        path = out / f"{s.network}.{s.station}" / f"{s.network}.{s.station}.{s.location}.report.pdf"
        paths.append(render_report(s, mine, path))
    return paths


def _print_table(days: list, sums: list, out: Path, elapsed: float, where: str) -> None:
    from rich.console import Console
    from rich.table import Table

    from rig.monitor.output import grouped_reasons

    console = Console(highlight=False)
    if not console.is_terminal:  # a log or a pipe: wide enough for a flag's reason on one line
        console = Console(highlight=False, width=160)
    table = Table(title="rig monitor: station-days against the certificate", expand=True)
    for col in ("station", "day", "avail.", "gaps", "timing", "HJZ earth rate", "HNZ gravity", "flags"):
        table.add_column(col, justify="left" if col in ("station", "day", "flags") else "right")
    for d in sorted(days, key=lambda d: (d.network, d.station, d.day)):
        avail = min(c.coverage.availability for c in d.channels)
        gaps = sum(c.coverage.gaps + c.coverage.overlaps for c in d.channels)
        tq = [c.timing_quality_min for c in d.channels if c.timing_quality_min is not None]
        ref = {c.channel: c.reference for c in d.channels if c.reference is not None}

        def dev(ch: str, ref: dict = ref) -> str:
            r = ref.get(ch)
            return f"{100 * r.relative_deviation:+.3f} %" if r is not None else "-"
        flags = "; ".join(grouped_reasons(d.flags, [c.channel for c in d.channels]))
        table.add_row(f"{d.network}.{d.station}", d.day, f"{100 * avail:.1f} %", str(gaps),
                      f"{min(tq):.0f} %" if tq else "-", dev("HJZ"), dev("HNZ"),
                      f"[red]{flags}[/red]" if flags else "[green]ok[/green]")
    console.print(table)
    for s in sums:
        console.print(f"{s.network}.{s.station}.{s.location} {s.first_day}..{s.last_day}: {s.days} days, "
                      f"{len(s.flagged_days)} flagged")
        for t in s.trends:
            if t.metric.startswith("apparent"):
                console.print(f"  trend {t.channel} {t.metric}: {100 * t.change_over_span:+.3f} % over the span "
                              f"({t.days} days)")
    console.print(f"{len(days)} station-days in {elapsed:.1f} s ({where}); JSON in {out}/")


def cmd_sim_deploy(args: argparse.Namespace) -> int:
    from rig.sim_deployment import deployment_of, write_deployment

    start = args.start or date(2026, 3, 1)
    from datetime import UTC, datetime

    try:
        dep = deployment_of(args.sensor, start=datetime(start.year, start.month, start.day, tzinfo=UTC),
                            days=args.days, sample_rate=args.sample_rate, seed=args.seed,
                            faults=[] if args.no_faults else None)
    except ValueError as exc:
        print(f"rig sim-deploy: error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    archive, cert, xml = write_deployment(dep, args.out)
    print(f"archive {archive}\ncertificate {cert}\ninventory {xml}")
    for f in dep.faults:
        print(f"fault {f.kind} days {f.first}-{f.last} on {','.join(f.channels) or 'all channels'} (size {f.size:g})")
    print(f"{args.days} days at {args.sample_rate:g} Hz in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("monitor", help="state of health of deployed sensors (an SDS archive) against their certificates")
    p.add_argument("archive", help="SDS archive folder (YEAR/NET/STA/CHAN.D/NET.STA.LOC.CHAN.D.YEAR.DOY)")
    p.add_argument("--inventory", required=True, help="the sensor's StationXML from its certificate")
    p.add_argument("--certificate", help="the certificate JSON (default: beside the StationXML, same name)")
    p.add_argument("--limits", help="monitor limits file (default config/monitor/IMU50.yaml)")
    p.add_argument("--station", action="append", help="only this station (STA or NET.STA; repeatable)")
    p.add_argument("--start", type=_day, help="first day (YYYY-MM-DD)")
    p.add_argument("--end", type=_day, help="last day (YYYY-MM-DD)")
    p.add_argument("--gravity", type=_positive, help="local gravity, m/s² (default: normal gravity at the station)")
    p.add_argument("--gravity-uncertainty", type=_positive, help="its expanded uncertainty, m/s²")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"folder for the JSON files (default ./{DEFAULT_OUT})")
    p.add_argument("--scheduler", help="run the jobs on this Dask cluster (tcp://HOST:8786)")
    p.add_argument("--workers", type=_positive_int, help="workers of the local Dask cluster (default: the cores)")
    p.add_argument("--serial", action="store_true", help="run the jobs in this process, without Dask")
    p.add_argument("--no-report", action="store_true", help="no PDF report per station (the JSON files only)")
    p.set_defaults(func=cmd_monitor)

    s = sub.add_parser("sim-deploy", help="write a simulated deployment: an SDS archive with faults, and its certificate")
    s.add_argument("out", help="output folder (archive/, certificate-SERIAL.json and .xml)")
    s.add_argument("--days", type=_positive_int, default=30, help="days to simulate (default 30)")
    s.add_argument("--sample-rate", type=_positive, default=10.0, help="Hz (default 10)")
    s.add_argument("--start", type=_day, help="first day (default 2026-03-01)")
    s.add_argument("--sensor", default="0083", help="unit of the sensor inventory (default 0083)")
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--no-faults", action="store_true", help="a healthy deployment")
    s.set_defaults(func=cmd_sim_deploy)
