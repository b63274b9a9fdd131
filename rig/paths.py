"""Where the repository's default rig, simulated rig and sensor inventory files are: plain paths, in a
module that imports nothing heavy, so that the command line's parser can name them as defaults."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_RIG = REPO_ROOT / "config" / "rig.yaml"
DEFAULT_SIM_RIG = REPO_ROOT / "config" / "rig.sim.yaml"
DEFAULT_SENSORS = REPO_ROOT / "config" / "sensors.yaml"

__all__ = ["DEFAULT_RIG", "DEFAULT_SENSORS", "DEFAULT_SIM_RIG", "REPO_ROOT"]
