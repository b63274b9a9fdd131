"""Simulated rig on virtual time: wall time of a simulated day of self-noise, and of a whole campaign.

Targets (on the 2-core development machine): one simulated day of self-noise (100 Hz, six channels)
within 3x the floor below; `make demo`'s campaign (`--campaign-set earth=6h`) in under 60 s; the
paper's campaign (about six days of rig time) in under 3 minutes.

    .venv/bin/python bench/bench_sim.py                    # both
    .venv/bin/python bench/bench_sim.py --noise-hours 24   # the self-noise day only
    .venv/bin/python bench/bench_sim.py --noise-hours 0                       # the paper's campaign only
    .venv/bin/python bench/bench_sim.py --noise-hours 0 --campaign-set earth=6h  # what make demo runs

Each run goes through `rig run --sim` in a fresh process, as a user starts it; the wall time includes
start-up (about 2 s of imports).

The floor, measured first in the same run: what the simulated day's data cost at least, drawing its
6 x 8.64 M samples of white noise (int32 counts) and STEIM2-encoding them through ObsPy's miniSEED
writer in 5-minute chunks (the simulated rig's `recording.chunk`) into files in a temporary folder,
in this process. The self-noise day runs twice: recorded only (the simulated rig: the sensor model, the
simulated IMU's wire, the driver, the recorder, the journal, the watchers), and recorded and analysed
(`procedures/self_noise.yaml` as shipped: Allan, PSD and ORD of the six channels, in two worker
processes whose CPU time is not counted). Their wall and CPU seconds are printed as multiples of the
floor's wall seconds (target: at most 3), and the CPU seconds also as a multiple of the floor's CPU
seconds, the ratio that the load of a shared machine moves least. Simulated time is read back from the run's journal. Beside the wall
time it prints the CPU seconds of the rig's process (user + system; its two analysis workers, which
a forkserver starts, are not counted): on a machine shared with other work the wall time grows
with the load, the process's CPU time much less.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np

from rig.engine.events import RunEnd
from rig.engine.journal import read_journal

REPO = Path(__file__).resolve().parent.parent


def _children_cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def floor(hours: float, chunk_s: float = 300.0, fs: float = 100.0) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of drawing and STEIM2-encoding six channels of ``hours`` of white noise."""
    import io

    import obspy

    write = next(iter(entry_points(group="obspy.plugin.waveform.MSEED", name="writeFormat"))).load()
    rng = np.random.default_rng(0)
    n_chunk = int(chunk_s * fs)
    chunks = int(round(hours * 3600.0 / chunk_s))
    t0, cpu0 = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory() as tmp:
        files = [open(Path(tmp) / f"XX.I0083.00.CH{i}.D", "ab", buffering=0) for i in range(6)]  # noqa: SIM115
        try:
            for c in range(chunks):
                counts = np.rint(rng.standard_normal((n_chunk, 6)) * 100.0).astype(np.int32)
                start = obspy.UTCDateTime(c * chunk_s)
                for i, fh in enumerate(files):
                    tr = obspy.Trace(data=np.ascontiguousarray(counts[:, i]),
                                     header={"network": "XX", "station": "I0083", "location": "00",
                                             "channel": f"CH{i}", "sampling_rate": fs, "starttime": start})
                    buf = io.BytesIO()
                    write(obspy.Stream([tr]), buf, encoding="STEIM2", reclen=512)
                    fh.write(buf.getvalue())
        finally:
            for fh in files:
                fh.close()
    return time.perf_counter() - t0, time.process_time() - cpu0


RECORD_ONLY = """\
procedure: self_noise_recorded
title: Self-noise recording, not analysed (bench/bench_sim.py)
revision: 1
parameters:
  duration: {type: duration, default: 1 h, help: length of the quiet recording}
requires: [imu]
steps:
  - imu.check
  - record: {duration: "{duration}", label: "noise/ambient"}
"""


def run(procedure: str, sets: list[str], runs_dir: Path) -> tuple[float, float, str, float]:
    """(wall seconds, simulated seconds, status, CPU seconds) of one `rig run --sim`."""
    cmd = [sys.executable, "-m", "rig.cli", "run", procedure, "--sim", "--sensor", "0083", "--yes",
           "--runs-dir", str(runs_dir)]
    for s in sets:
        cmd += ["--set", s]
    t0, cpu0 = time.perf_counter(), _children_cpu()
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    # stdout: the run directory, then the certificate PDF where one was made
    dirs = [Path(line) for line in res.stdout.splitlines() if line and (Path(line) / "journal.jsonl").exists()]
    run_dir = dirs[-1] if dirs else None
    if run_dir is None:
        return wall, 0.0, f"exit {res.returncode}: {res.stderr[-500:]}", cpu
    events = list(read_journal(run_dir))
    simulated = events[-1].ts - events[0].ts
    status = next((e.status for e in reversed(events) if isinstance(e, RunEnd)), "unknown")
    return wall, simulated, status, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--noise-hours", type=float, default=24.0, help="self-noise duration (0: skip)")
    ap.add_argument("--campaign", default="procedures/campaign.yaml", help="campaign procedure ('' : skip)")
    ap.add_argument("--campaign-set", action="append", default=None, metavar="K=V",
                    help="overrides of the campaign (default: earth=59h, the paper's five days of earth reference)")
    args = ap.parse_args()
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        if args.noise_hours > 0:
            floor_wall, floor_cpu = floor(args.noise_hours)
            print(f"floor (draw and STEIM2-encode 6 channels x {args.noise_hours:g} h at 100 Hz in 5 min chunks): "
                  f"{floor_wall:.2f} s wall, {floor_cpu:.2f} s CPU")
            recorded = Path(tmp) / "self_noise_recorded.yaml"
            recorded.write_text(RECORD_ONLY)
            for what, procedure in (("recorded", str(recorded)), ("recorded and analysed", "procedures/self_noise.yaml")):
                wall, sim, status, cpu = run(procedure, [f"duration={args.noise_hours:g} h"], Path(tmp))
                print(f"self-noise {args.noise_hours:g} h simulated, {what}: {wall:.1f} s wall "
                      f"({sim / wall:,.0f}x real time), {cpu:.1f} s CPU in the rig's process, status {status}; "
                      f"{wall / floor_wall:.2f}x the floor in wall time, {cpu / floor_wall:.2f}x in CPU (target <= 3); "
                      f"CPU {cpu / floor_cpu:.2f}x the floor's CPU (what a loaded machine moves least)")
                ok &= status == "completed"
        if args.campaign and (REPO / args.campaign).exists():
            sets = ["earth=59h"] if args.campaign_set is None else args.campaign_set
            wall, sim, status, cpu = run(args.campaign, sets, Path(tmp))
            print(f"campaign {args.campaign}: {sim / 86400:.2f} simulated days in {wall:.1f} s wall "
                  f"({sim / wall:,.0f}x), {cpu:.1f} s CPU in the rig's process, status {status}; "
                  + ("target < 180 s for the paper's ~6 days" if args.campaign_set is None else
                     "target < 60 s for make demo's (earth=6h)"))
            ok &= status == "completed"
        elif args.campaign:
            print(f"campaign {args.campaign}: not found, skipped")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
