"""What ``rig tui`` hands the app: where things are and how a simulated run runs."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

#: seconds between looks at the runs directory for runs started elsewhere (a few stat calls)
HISTORY_POLL_S = 2.0


@dataclass
class TuiConfig:
    """Where things are and how a simulated run runs."""

    rig_path: Path
    sensors_path: Path
    procedures_dir: Path
    runs_dir: Path
    simulated: bool
    speed: float | None
    seed: int = 0
    watch_rig: bool = True  # connect to the rig read-only while no run owns it (the Rig tab is live)
