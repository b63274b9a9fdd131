"""The certificate's statements and traceability text, worded by the laboratory in
``rig/certificate/templates/statements.yaml`` (beside the PDF template)."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict

from rig.calibration_context import CalibrationContext
from rig.yaml_source import load_yaml, validate_model

STATEMENTS_FILE = Path(__file__).resolve().parent / "templates" / "statements.yaml"


class Statements(BaseModel):
    """``statements.yaml``: the fixed statements, those made when simulated or provisional, and the
    traceability text (with ``{latitude_deg}``, ``{gravity}``, ``{gravity_source}``)."""

    model_config = ConfigDict(extra="forbid")

    statements: list[str]
    simulated: str
    provisional: str
    traceability: str


def load_statements(path: Path = STATEMENTS_FILE) -> Statements:
    """The statements file, validated (errors name file:line:column)."""
    return validate_model(Statements, load_yaml(path))


def statements(s: Statements, *, simulated: bool, mark: str | None) -> list[str]:
    """The statements of one certificate: the provisional one first, then the simulated rig's."""
    out = list(s.statements)
    if simulated:
        out.insert(0, s.simulated)
    if mark is not None:
        out.insert(0, s.provisional.format(mark=mark))
    return out


def traceability(s: Statements, ctx: CalibrationContext) -> str:
    """The traceability text with the site's latitude and gravity."""
    return s.traceability.format(latitude_deg=ctx.latitude_deg, gravity=ctx.gravity,
                                 gravity_source=ctx.gravity_source or "source not stated")
