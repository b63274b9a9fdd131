"""Compose a :class:`Certificate` from the results of one or more runs of one sensor.

Everything comes from the run directories, read through :class:`~rig.run_dir.RunDir`: the journal
(which analysis wrote which result, the multimeter readings, start and end), ``results/*.json``, the
run's own ``rig.yaml`` (the calibration context of record), ``sensors.yaml``, the plan and the SDS
archive (hashed). The parts are gathered by :mod:`~rig.certificate.collect`, pooled by
:mod:`~rig.certificate.pooled` (both tilt positions of an axis are one set of 2n steps, as in the paper),
judged by :mod:`~rig.certificate.conformity`; the statements are the laboratory's
(:mod:`~rig.certificate.statements`).
"""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path
from typing import Protocol

from pydantic import BaseModel

from analysis.uncertainty import STATEMENT_K2
from rig.calibration_context import CalibrationContext
from rig.certificate.beyond import collect_beyond
from rig.certificate.channels import channel_metadata, imu_sample_rate
from rig.certificate.collect import Collected, collect
from rig.certificate.conformity import conformity
from rig.certificate.deviations import procedure_run, run_parameter
from rig.certificate.limits import Limits
from rig.certificate.methods import CALIBRATION_METHODS
from rig.certificate.model import (
    AxisResult,
    Certificate,
    Dates,
    Item,
    Laboratory,
    MethodResult,
    PreviousCalibration,
    ReferenceItem,
)
from rig.certificate.noise_scale import in_certified_scale
from rig.certificate.noise_section import noise_section
from rig.certificate.pooled import axis_results
from rig.certificate.provenance import data_files, sha256_file, software
from rig.certificate.runs import (
    CertificateInputError,
    environment,
    load_run,
    refuse_incomplete,
    started,
    times,
)
from rig.certificate.statements import load_statements, statements, traceability
from rig.certificate.sweep import sweep_tempcos
from rig.config import CHANNELS
from rig.engine.recorder import station_code
from rig.history import HistoryEntry, drift_values
from rig.run_dir import RunDir
from rig.run_input import non_finite

__all__ = ["CALIBRATION_METHODS", "CertificateInputError", "Issue", "compose", "history_entries", "issue_date",
           "load_run", "method_results", "today"]


class Issue(BaseModel):
    """What differs between two issues of the same content: the number and the date."""

    number: str
    issued: str


def issue_date(now: datetime, cert: Certificate) -> str:
    """The date of issue: never before the end of calibration. A simulated rig's runs have the run's
    own clock, whose days lie ahead of the wall clock's (31 simulated hours in a minute): its
    certificate is dated the day the calibration ended on that clock."""
    end = cert.dates.calibration_end[:10]
    if cert.laboratory.simulated:
        return end
    return max(now.date().isoformat(), end)


class PreviousCalibrations(Protocol):
    """What a certificate reads of the calibration history (the run index's, or a laboratory register's)."""

    def previous(self, serial: str, channel: str, before: str) -> HistoryEntry | None:
        """The latest certified result of ``channel`` whose calibration ended before ``before``."""


def compose(run_dirs: list[Path] | list[RunDir], *, limits: Limits, limits_path: Path,
            history: PreviousCalibrations | None,
            issue: Issue, serial: str | None = None, own_run: Path | None = None,
            provisional: bool = False, lab_path: Path | None = None) -> Certificate:
    """The certificate of one sensor from ``run_dirs`` (all of that sensor).

    A run that is still running or was interrupted is refused, unless ``provisional`` (the
    certificate is then marked so); ``own_run``: the run whose last step makes this certificate.
    """
    from rig.certificate.laboratory import DEFAULT_LAB, load_lab
    from rig.config import REPO_ROOT

    lab = load_lab(lab_path or DEFAULT_LAB)
    runs = [load_run(p) for p in run_dirs]
    serials = sorted({r.meta().sensor for r in runs})
    if serial is not None:
        runs = [r for r in runs if r.meta().sensor == serial]
        if not runs:
            raise CertificateInputError(f"no run of sensor {serial} among {', '.join(map(str, run_dirs))}")
    elif len(serials) > 1:
        raise CertificateInputError(f"the runs are of several sensors ({', '.join(serials)}): give --sensor")
    serial = runs[0].meta().sensor
    runs.sort(key=started)
    statuses, mark = refuse_incomplete(runs, own_run, provisional)
    ctx = CalibrationContext.of_run(runs[0])
    inventory = runs[0].sensors()
    spec = inventory.get(serial)
    collected = _collected_or_fail(runs)
    axes, other = axis_results(collected)
    noise = in_certified_scale(noise_section(collected), {
        a.channel: inventory.scale_factor(spec, a.channel) / a.primary.scale_factor
        for a in axes if a.primary.expanded_uncertainty is not None and spec.is_connected(a.channel)})
    start, end = times(runs)
    connected = [c for c in CHANNELS if spec.is_connected(c)]
    previous: list[PreviousCalibration] = []
    if history is not None:
        for a in axes:
            prev = history.previous(serial, a.channel, start)
            if prev is not None:
                d = drift_values(a.primary.scale_factor, a.primary.expanded_uncertainty, end, prev)
                previous.append(PreviousCalibration(channel=a.channel, method=prev.method, certificate=prev.certificate,
                                                    calibration_end=prev.calibration_end, scale_factor=prev.scale_factor,
                                                    expanded_uncertainty=prev.expanded_uncertainty, **d))
    refs = [ReferenceItem(name=r.name, description=r.description, serial=r.serial, certificate=r.certificate,
                          calibrated=r.calibrated.isoformat() if r.calibrated else None,
                          calibration_due=r.calibration_due.isoformat(), uncertainty=r.uncertainty,
                          valid_at_calibration=r.calibration_due.isoformat() >= end[:10]) for r in ctx.references]
    wording = load_statements()
    cert = Certificate(
        number=issue.number,
        laboratory=Laboratory(name=ctx.rig_name, organisation=lab.name, address=lab.address,
                              accreditation=lab.accreditation, site=ctx.site_name, latitude_deg=ctx.latitude_deg,
                              longitude_deg=ctx.longitude_deg, height_m=ctx.height_m, simulated=ctx.simulated),
        item=Item(manufacturer=inventory.manufacturer, model=inventory.model, serial=serial,
                  station=f"{ctx.network}.{station_code(serial)}.{ctx.location}", channels=connected,
                  not_connected=[c for c in CHANNELS if c not in connected],
                  condition="as received; no adjustment made by the laboratory",
                  customer=run_parameter(runs, "customer", min), received=run_parameter(runs, "received", min)),
        dates=Dates(calibration_start=start, calibration_end=end, issued=issue.issued),
        procedures=[procedure_run(r, REPO_ROOT, statuses[r.run_id]) for r in runs], provisional=mark,
        references=refs, environment=environment(runs), results=axes, other_results=other,
        tempcos=sweep_tempcos(runs),
        not_calibrated=[c for c in connected if c not in {a.channel for a in axes}],
        noise=noise, limits_file=_shown(limits_path, REPO_ROOT), limits_sha256=sha256_file(limits_path),
        decision_rule=limits.decision_rule, conformity=conformity(axes, noise, limits), previous=previous,
        traceability=traceability(wording, ctx), uncertainty_statement=STATEMENT_K2,
        statements=statements(wording, simulated=ctx.simulated, mark=mark),
        software=software(REPO_ROOT), data_files=data_files(runs), beyond=collect_beyond(runs),
        channel_metadata=channel_metadata([(r.run_id, r.events()) for r in runs], connected=connected, axes=axes,
                                          inventory=inventory, spec=spec, ctx=ctx,
                                          sample_rate=imu_sample_rate(runs)),
    )
    # the results' files hold finite numbers only (rig.run_input), but arithmetic on them can still
    # overflow: refused here, before a number is drawn or a file written (a NaN scale factor made
    # the PDF, then failed the history's NOT NULL)
    where = non_finite(cert.model_dump())
    if where is not None:
        raise CertificateInputError(f"{', '.join(str(r.path) for r in runs)}: not certified: the certificate's "
                                    f"{where} is not a finite number")
    return cert


def _shown(path: Path, repo: Path) -> str:
    """A path as the certificate shows it: relative to the repository when inside it."""
    try:
        return str(path.resolve().relative_to(repo))
    except ValueError:
        return str(path)


def method_results(run_dirs: list[Path]) -> tuple[list[AxisResult], list[MethodResult]]:
    """The certificate's scale-factor results of these runs (per axis, and those of no one axis), pooled
    as the certificate pools them: what ``bench/bench_coverage.py`` checks against the simulator's truth."""
    return axis_results(_collected_or_fail([load_run(d) for d in run_dirs]))


def _collected_or_fail(runs: list[RunDir]) -> Collected:
    c = collect(runs)
    if not c.has_scale_factors():
        raise CertificateInputError(
            f"{', '.join(str(r.path) for r in runs)}: no scale-factor result ({', '.join(CALIBRATION_METHODS)}) "
            "in the journal; nothing to certify")
    return c


def history_entries(cert: Certificate) -> list[HistoryEntry]:
    """The certified results of a certificate, as history rows."""
    return [HistoryEntry(certificate=cert.number, serial=cert.item.serial, channel=a.channel, method=a.primary.method,
                         scale_factor=a.primary.scale_factor, expanded_uncertainty=a.primary.expanded_uncertainty,
                         unit=a.primary.unit, calibration_start=cert.dates.calibration_start,
                         calibration_end=cert.dates.calibration_end, issued=cert.dates.issued,
                         runs=[p.run_id for p in cert.procedures]) for a in cert.results]


def today() -> str:
    return datetime.now(UTC).date().isoformat()
