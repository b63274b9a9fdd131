"""``rig monitor``'s station-day jobs: station-days per second serially, on 1 and on 2 Dask workers, and
the time one station-year takes; and how many healthy days raise a flag (false alarms).

    .venv/bin/python bench/bench_monitor.py                      # a 10-day deployment at 10 Hz, faults on
    .venv/bin/python bench/bench_monitor.py --days 90 --healthy  # 90 healthy days: the false alarms
    .venv/bin/python bench/bench_monitor.py --deployment DIR     # an existing `rig sim-deploy DIR`

CPU time is given beside wall time: on a shared machine the wall time says more about the load.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rig.monitor.dispatch import run_dask, run_serial
from rig.monitor.job import StationDayJob, days_in_archive
from rig.monitor.limits import default_monitor_limits_path, load_monitor_limits
from rig.monitor.references import load_references
from rig.sim_deployment import deployment_of, write_deployment


def _jobs(dep: Path) -> list[StationDayJob]:
    from rig.cli_monitor import normal_gravity

    ref = load_references(next(dep.glob("certificate-*.xml")))[0]
    limits = load_monitor_limits(default_monitor_limits_path("IMU50"))
    g = normal_gravity(ref.latitude_deg, ref.elevation_m)
    return [StationDayJob(archive=str(dep / "archive"), reference=ref, limits=limits, day=d, gravity=g, gravity_u=5e-4)
            for d in days_in_archive(dep / "archive", ref)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--days", type=int, default=10)
    ap.add_argument("--sample-rate", type=float, default=10.0)
    ap.add_argument("--healthy", action="store_true", help="no injected faults")
    ap.add_argument("--deployment", type=Path, help="an existing simulated deployment")
    ap.add_argument("--no-dask", action="store_true", help="the serial run only")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-monitor-") as tmp:
        dep = args.deployment
        if dep is None:
            dep = Path(tmp)
            t = time.perf_counter()
            write_deployment(deployment_of(days=args.days, sample_rate=args.sample_rate,
                                           faults=[] if args.healthy else None), dep)
            print(f"simulated {args.days} days at {args.sample_rate:g} Hz in {time.perf_counter() - t:.1f} s")
        jobs = _jobs(dep)
        runs = [("serial", lambda: run_serial(jobs))]
        if not args.no_dask:
            runs += [(f"Dask, {n} worker{'s' * (n > 1)}", lambda n=n: run_dask(jobs, workers=n)) for n in (1, 2)]
        for name, run in runs:
            t, c = time.perf_counter(), time.process_time()
            days = run()
            wall, cpu = time.perf_counter() - t, time.process_time() - c
            job_cpu = sum(d.seconds for d in days)
            flagged = [d.day for d in days if d.flags]
            print(f"{name:18s} {len(days)} station-days in {wall:6.1f} s: {len(days) / wall:5.2f} station-days/s, "
                  f"a station-year {365 * wall / len(days) / 60:5.1f} min (jobs' own time {job_cpu:.1f} s, "
                  f"this process' CPU {cpu:.1f} s); {len(flagged)} days flagged: {', '.join(flagged) or 'none'}")


if __name__ == "__main__":
    main()
