"""Coverage of the stated uncertainties: simulated units and seeds through the calibration procedures.

A stated expanded uncertainty U promises that about 95 % of results lie within U of the truth. The
simulated rig knows the truth, and draws every imperfection the rig file and inventory state with a
tolerance (drivers/sim/imperfections.py, the sensor model's unit constants), so this is counted, not
assumed. Each (unit, seed) runs, on the simulated rig on virtual time, in a fresh run directory each:

    fog_tilt_table.yaml axis=HJZ     (16 steps in each of two positions)
    accel_step_table.yaml axes=HNZ   (18 steps in each of two positions)
    earth_reference.yaml duration=2h (two quiet streams: earth rotation and gravity)
    earth_multiposition.yaml duration=20min (five orientations: each gyro's scale factor and bias)
    multiposition.yaml duration=20min (six faces: each accelerometer's scale factor, bias and
                                       misalignment, each gyro's scale factor and bias)

(the units with every channel these use connected: 16 of the 20; each job a rig of its own, drawn
from seed·1000 + serial), and every result is compared with the truth: the unit's scale factor from config/sensors.yaml (the
horizontal and total earth-rotation results with the true heading and latitude the simulator drew),
and for the multi-position biases the unit's bias during the recording. Per method the table gives
the number of results N, how many lie within U (with a Clopper-Pearson 95 % interval of the
fraction), and the median |x − truth| / U (about 0.34 for an honest normal budget, 0.43 for one a
rectangular line dominates; far below means U is inflated). Rows "certificate …" are the results as
the certificate pools them (both positions, both streams).

    .venv/bin/python bench/bench_coverage.py                       # 16 units x 3 seeds (N >= 48 per method)
    .venv/bin/python bench/bench_coverage.py --units 0083 --seeds 1-6
    .venv/bin/python bench/bench_coverage.py --procedures earth --set earth:duration=1h --units 0083,0024 --seeds 1-2

Targets: coverage at least 90 % and median |z| between 0.2 and 0.5 for every method with
N >= 40. Results that state no U (indicative) are counted apart.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from drivers.virtual_time import run_virtual  # noqa: E402
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, load_rig_doc, load_sensors  # noqa: E402
from rig.engine.operator import ScriptedOperator  # noqa: E402
from rig.procedure import load_plan  # noqa: E402
from rig.procedure.parameters import parse_overrides  # noqa: E402
from rig.sessions import start_run  # noqa: E402

EARTH_RATE = 7.292115e-5
START = 1_790_000_000.0  # a fixed simulated start: the runs repeat to the bit

#: name -> (procedure file, --set overrides)
PROCEDURES: dict[str, tuple[str, list[str]]] = {
    "tilt": ("fog_tilt_table.yaml", ["axis=HJZ"]),
    "step": ("accel_step_table.yaml", ["axes=HNZ"]),
    "earth": ("earth_reference.yaml", ["duration=2h"]),
    "multiposition": ("earth_multiposition.yaml", ["duration=20min"]),
    "faces": ("multiposition.yaml", ["duration=20min"]),
}


@dataclass
class Row:
    """One result against its truth."""

    method: str
    unit: str
    seed: int
    value: float
    expanded: float | None  # None: indicative
    truth: float

    @property
    def z(self) -> float | None:
        return None if not self.expanded else abs(self.value - self.truth) / self.expanded


def all_units() -> list[str]:
    """The units every procedure here can run on (HJX, HJY, HJZ and HNZ connected)."""
    return [s.serial for s in load_sensors(DEFAULT_SENSORS).sensors
            if all(s.is_connected(c) for c in ("HJX", "HJY", "HJZ", "HNZ"))]


def sim_seed(serial: str, seed: int) -> int:
    """The simulator's seed of one unit and seed: a rig draw of its own (a seed alone would give every
    unit the same rig, and the count would run over three rigs, not over the jobs)."""
    return 1000 * seed + int(serial)


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def _run(procedure: str, sets: list[str], serial: str, seed: int, runs: Path) -> tuple[Path, Any]:
    """One procedure on the simulated rig, in process; the run directory and the simulated rig."""
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    sensor = load_sensors(DEFAULT_SENSORS).get(serial)
    plan = load_plan(REPO / "procedures" / procedure, rig, rig_doc=doc, sensor=sensor,
                     overrides=parse_overrides(sets))
    captured: dict[str, Any] = {}

    def keep(engine: Any) -> None:
        captured["sim"] = engine.conn.sim

    outcome = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                    sensor_serial=serial, runs_dir=runs, operator=ScriptedOperator(default_first=True),
                                    unattended=True, seed=seed, start_time=START, on_engine=keep))
    if outcome.status != "completed":
        raise RuntimeError(f"{procedure} {serial} seed {seed}: {outcome.status}: {outcome.message}")
    return outcome.run_dir, captured["sim"]


def _results(run_dir: Path) -> dict[str, dict[str, Any]]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((run_dir / "results").glob("*.json"))}


def _u(budget: dict[str, Any] | None) -> float | None:
    return None if not budget else float(budget["expanded"])


def one_unit(serial: str, seed: int, procedures: list[str], overrides: dict[str, list[str]]) -> list[Row]:
    """Every result of one unit and seed, against the truth."""
    inventory = load_sensors(DEFAULT_SENSORS)
    spec = inventory.get(serial)
    sf = {c: inventory.scale_factor(spec, c) for c in ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")}
    rows: list[Row] = []
    run_dirs: list[Path] = []
    sims: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        runs = Path(tmp) / "runs"
        for name in procedures:
            procedure, sets = PROCEDURES[name]
            sets = sets + overrides.get(name, [])
            channel = {"tilt": "HJZ", "step": "HNZ"}.get(name)
            if channel and not spec.is_connected(channel):
                continue
            run_dir, sims[name] = _run(procedure, sets, serial, sim_seed(serial, seed), runs)
            run_dirs.append(run_dir)
            for res in _results(run_dir).values():
                rows += _rows(name, res, serial, seed, sf, sims[name])
        if run_dirs and set(procedures) & {"tilt", "step", "earth"}:
            rows += _certificate_rows(run_dirs, serial, seed, sf, sims.get("earth"))
    return rows


def _true_earth(sim: Any, sf: dict[str, float]) -> tuple[float, float]:
    """The horizontal and total earth-rotation 'scale factors' the truth gives at the heading and latitude
    the simulator drew (what those results measure)."""
    w = sim.world.earth_rate_sensor()
    h = math.hypot(sf["HJX"] * w[0], sf["HJY"] * w[1]) / math.hypot(w[0], w[1])
    t = math.sqrt(sum((sf[c] * w[i]) ** 2 for i, c in enumerate(("HJX", "HJY", "HJZ")))) / EARTH_RATE
    return h, t


def _rows(name: str, res: dict[str, Any], serial: str, seed: int, sf: dict[str, float], sim: Any) -> list[Row]:
    if name in ("tilt", "step"):
        return [Row(f"{name} (one position)", serial, seed, res["scale_factor"], _u(res["uncertainty"]),
                    sf[res["channel"]])]
    if "vertical" in res:  # earth rotation, one stream
        h, t = _true_earth(sim, sf)
        z = res["channels"]["z"]
        return [Row("earth rotation vertical (one stream)", serial, seed, res["vertical"]["scale_factor"],
                    _u(res["vertical"]["uncertainty"]), sf[z]),
                Row("earth rotation horizontal (one stream)", serial, seed, res["horizontal"]["scale_factor"],
                    _u(res["horizontal"]["uncertainty"]), h),
                Row("earth rotation total (one stream)", serial, seed, res["total"]["scale_factor"],
                    _u(res["total"]["uncertainty"]), t)]
    if "g" in res:  # gravity, one stream
        return [Row("gravity (one stream)", serial, seed, res["scale_factor"], _u(res["uncertainty"]),
                    sf[res["channel"]])]
    if "accelerometers" in res:  # on six faces: scale factor, bias and misalignment of each accelerometer
        model = sim.sims["imu"].model
        t_mid = float(np.mean([p["mid_time"] for p in res["positions"]]))
        bias = model.bias_at(t_mid)
        mis = model.misalignment[1]
        acc = ("HNX", "HNY", "HNZ")
        out = []
        for a in res["accelerometers"].values():
            i = acc.index(a["channel"])
            out.append(Row("faces: accelerometer scale factor", serial, seed, a["scale_factor"],
                           _u(a["uncertainty"]), sf[a["channel"]]))
            out.append(Row("faces: accelerometer bias", serial, seed, a["bias_m_s2"], _u(a["bias_uncertainty"]),
                           float(bias[3 + i])))
            for other, m in a["misalignment_rad"].items():
                out.append(Row("faces: accelerometer misalignment", serial, seed, m,
                               a["misalignment_expanded_rad"][other], float(mis[i, acc.index(other)])))
        return out
    if "gyros" in res:  # multi-position: scale factor and bias of each gyro
        model = sim.sims["imu"].model
        t_mid = float(np.mean([p["mid_time"] for p in res["positions"]]))
        bias = model.bias_at(t_mid)
        out = []
        for g in res["gyros"].values():
            i = ("HJX", "HJY", "HJZ").index(g["channel"])
            what = "faces: gyro" if name == "faces" else "multi-position"
            out.append(Row(f"{what} scale factor", serial, seed, g["scale_factor"],
                           _u(g["uncertainty"]), sf[g["channel"]]))
            out.append(Row(f"{what} bias", serial, seed, g["bias_rad_s"], _u(g["bias_uncertainty"]),
                           float(bias[i])))
        return out
    return []


def _certificate_rows(run_dirs: list[Path], serial: str, seed: int, sf: dict[str, float],
                      sim: Any | None) -> list[Row]:
    """The certificate's pooled results; ``sim``: the earth reference's simulated rig (its heading)."""
    from rig.certificate.compose import method_results

    axes, other = method_results(run_dirs)
    rows = []
    for a in axes:
        for m in (a.primary, a.secondary):
            if m is not None:
                rows.append(Row(f"certificate {m.method}", serial, seed, m.scale_factor, m.expanded_uncertainty,
                                sf[a.channel]))
    for m in other:
        h, t = _true_earth(sim, sf)
        truth = t if "total" in m.method else h
        rows.append(Row(f"certificate {m.method}", serial, seed, m.scale_factor, m.expanded_uncertainty, truth))
    return rows


def coverage_table(rows: list[Row]) -> list[dict[str, Any]]:
    """Per method: N, within U, the fraction with its Clopper-Pearson 95 % interval, median |z|."""
    by: dict[str, list[Row]] = defaultdict(list)
    for r in rows:
        by[r.method].append(r)
    out = []
    for method, rs in by.items():
        zs = [r.z for r in rs if r.z is not None]
        n, k = len(zs), sum(1 for z in zs if z <= 1.0)
        lo = float(stats.beta.ppf(0.025, k, n - k + 1)) if k > 0 else 0.0
        hi = float(stats.beta.ppf(0.975, k + 1, n - k)) if k < n else 1.0
        out.append({"method": method, "n": n, "within": k, "fraction": k / n if n else float("nan"),
                    "ci_low": lo, "ci_high": hi, "median_z": statistics.median(zs) if zs else float("nan"),
                    "max_z": max(zs) if zs else float("nan"), "indicative": len(rs) - n})
    return out


def print_table(table: list[dict[str, Any]]) -> None:
    width = max(len("method"), *(len(t["method"]) for t in table))
    print(f"{'method':<{width}}  {'N':>4}  {'within U':>8}  {'coverage (95 % CI)':>20}  {'median |z|':>10}  "
          f"{'max |z|':>7}")
    for t in table:
        ci = f"{t['fraction']:.0%} ({t['ci_low']:.0%}-{t['ci_high']:.0%})" if t["n"] else "-"
        extra = f"  ({t['indicative']} indicative, no U)" if t["indicative"] else ""
        print(f"{t['method']:<{width}}  {t['n']:>4}  {t['within']:>8}  {ci:>20}  {t['median_z']:>10.2f}  "
              f"{t['max_z']:>7.2f}{extra}")


def _job(args: tuple[str, int, list[str], dict[str, list[str]]]) -> list[dict[str, Any]]:
    serial, seed, procedures, overrides = args
    try:
        return [asdict(r) for r in one_unit(serial, seed, procedures, overrides)]
    except Exception as exc:  # noqa: BLE001 - handed back as plain text: some errors do not pickle
        raise RuntimeError(f"unit {serial} seed {seed}: {exc}") from None


def run_coverage(units: list[str], seeds: list[int], procedures: list[str], overrides: dict[str, list[str]],
                 workers: int = 1) -> list[Row]:
    """Every unit and seed through the procedures (on ``workers`` processes), as rows."""
    jobs = [(u, s, procedures, overrides) for u in units for s in seeds]
    # the jobs already fill the cores: each run's per-channel analyses stay in its own process rather
    # than start a pool of two workers inside every job (four processes fighting for two cores)
    os.environ.setdefault("SIXCAL_ANALYSIS_PROCESSES", "0")
    if workers <= 1:
        return [r for job in jobs for r in one_unit(*job)]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return [Row(**d) for part in pool.map(_job, jobs) for d in part]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--units", default="all",
                    help="serials, comma-separated (default: every unit of config/sensors.yaml with HJX, HJY, "
                         "HJZ and HNZ connected)")
    ap.add_argument("--seeds", default="1-3", help="seeds, e.g. 1-6 or 1,3,5 (default 1-3)")
    ap.add_argument("--procedures", default=",".join(PROCEDURES), help=f"of {', '.join(PROCEDURES)}")
    ap.add_argument("--set", action="append", default=[], metavar="PROC:K=V",
                    help="override a procedure parameter, e.g. earth:duration=1h")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes (default 2)")
    ap.add_argument("--json", type=Path, help="also write the rows and the table to this file")
    args = ap.parse_args()
    serials = all_units() if args.units == "all" else args.units.split(",")
    overrides: dict[str, list[str]] = defaultdict(list)
    for item in args.set:
        proc, _, kv = item.partition(":")
        overrides[proc].append(kv)
    procedures = args.procedures.split(",")
    t0 = time.perf_counter()
    rows = run_coverage(serials, _seeds(args.seeds), procedures, dict(overrides), workers=args.workers)
    table = coverage_table(rows)
    print(f"{len(serials)} unit(s) x {len(_seeds(args.seeds))} seed(s), {', '.join(procedures)}: "
          f"{len(rows)} results in {time.perf_counter() - t0:.0f} s")
    print_table(table)
    if args.json:
        args.json.write_text(json.dumps({"rows": [asdict(r) for r in rows], "table": table}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
