"""The laboratory file (``config/laboratory.yaml``): the name, address and accreditation a
certificate states for the laboratory that issues it."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict

from rig.config import REPO_ROOT

DEFAULT_LAB = REPO_ROOT / "config" / "laboratory.yaml"


class LabFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str
    address: str
    accreditation: str | None = None  # None: the laboratory is not accredited
    contact: str | None = None
    # the laboratory's shared certificate register and history (postgresql://...; rig.store_url)
    history: str | None = None


def load_lab(path: Path = DEFAULT_LAB) -> LabFile:
    """The laboratory file, read as the limits file is (errors carry file:line:column)."""
    from rig.yaml_source import load_model

    return load_model(path, LabFile, "a laboratory file")[0]
