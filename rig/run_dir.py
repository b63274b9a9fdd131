"""A run directory: the names of its files, the engine's writes of them, and one typed reader of each.

``runs/<id>/`` holds what a run is: ``run.json`` (sensor, speed, seed, options), ``procedure.yaml``
(the resolved plan as run, the document of record a certificate hashes) with ``plan.json`` (the same
plan as JSON, for readers: parsing a campaign's 450 kB of YAML takes seconds, its JSON milliseconds),
``rig.yaml`` and ``sensors.yaml`` (copies of the files the run was made with), ``journal.jsonl``,
``results/*.json`` and the SDS archive under ``data/``. The engine writes them through
:class:`RunDir` and every reader reads them through it, each file once per :class:`RunDir`.

What reads a run later cannot tell a damaged or crafted copy from a real one, so every file is read as
untrusted input (:mod:`rig.run_input`): inside the run, regular, bounded. ``plan.json`` is used only
when it names the SHA-256 of the ``procedure.yaml`` beside it (a run written before it existed, or a
``procedure.yaml`` edited since, is read from the YAML).
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import os
import shutil
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from rig.config import RigConfig, SensorInventory, load_rig_doc, load_sensors
from rig.diagnostics import DiagnosticError
from rig.engine.events import Analysis, JournalEvent, Reading
from rig.engine.journal import read_journal
from rig.engine.run_state import RunState, run_state, run_status
from rig.procedure.plan import MountArgs, Plan, PromptArgs
from rig.run_input import (
    RUN_PLAN_LIMITS,
    RunFileError,
    RunMeta,
    data_files,
    inside,
    load_meta,
    load_run_json,
    load_run_yaml,
    read_run_bytes,
)
from rig.yaml_source import load_yaml, validate_model

if TYPE_CHECKING:
    from analysis.io import Segment

#: the files of a run directory
META = "run.json"
PLAN = "procedure.yaml"
PLAN_JSON = "plan.json"
RIG = "rig.yaml"
SENSORS = "sensors.yaml"
JOURNAL = "journal.jsonl"
RESULTS = "results"
DATA = "data"
LOG = "run.log"


@dataclass(frozen=True)
class RunAnalysis:
    """An analysis the journal records as written: its method, its event, and its result file (a
    regular file inside the run's ``results/``)."""

    method: str
    event: Analysis
    file: Path

    @property
    def segments(self) -> str:
        """The segment pattern the analysis ran on ('' when the journal does not say)."""
        return str((self.event.result or {}).get("segments") or "")


class RunDir:
    """One run directory (see the module's docstring); ``path`` as given (messages show it)."""

    def __init__(self, path: str | Path | RunDir) -> None:
        self.path: Path = path.path if isinstance(path, RunDir) else Path(path)

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    def __fspath__(self) -> str:  # a RunDir goes wherever a path does
        return str(self.path)

    # ------------------------------------------------------------------------------------ names
    @property
    def meta_file(self) -> Path:
        return self.path / META

    @property
    def plan_file(self) -> Path:
        return self.path / PLAN

    @property
    def plan_json_file(self) -> Path:
        return self.path / PLAN_JSON

    @property
    def rig_file(self) -> Path:
        return self.path / RIG

    @property
    def sensors_file(self) -> Path:
        return self.path / SENSORS

    @property
    def journal_file(self) -> Path:
        return self.path / JOURNAL

    @property
    def results_dir(self) -> Path:
        return self.path / RESULTS

    @property
    def data_dir(self) -> Path:
        return self.path / DATA

    @property
    def log_file(self) -> Path:
        return self.path / LOG

    def is_run(self) -> bool:
        """True when the directory holds a journal (what makes a directory a run's)."""
        return self.journal_file.is_file()

    def has_meta(self) -> bool:
        """True when it holds a journal and a ``run.json`` (a run ``rig run`` made)."""
        return self.is_run() and self.meta_file.is_file()

    def inside(self, rel: str | Path, *, folder: str = "", role: str = "file") -> Path:
        """``rel`` of the run, once known to be a regular file inside it (:func:`rig.run_input.inside`)."""
        return inside(self.path, rel, folder=folder, role=role)

    # ---------------------------------------------------------------------------------- writing
    def create(self) -> None:
        """The new run's directory with its ``data/`` and ``results/``."""
        self.path.mkdir(parents=True, exist_ok=True)
        self.data_dir.mkdir()
        self.results_dir.mkdir()

    def write_plan(self, plan: Plan) -> None:
        """``procedure.yaml`` and, naming its hash, ``plan.json``."""
        from ruamel.yaml import YAML

        data = json.loads(plan.model_dump_json())
        y = YAML(typ="safe")
        y.default_flow_style = False
        with open(self.plan_file, "w", encoding="utf-8") as fh:
            y.dump(data, fh)
        self._write_plan_json(data, hashlib.sha256(self.plan_file.read_bytes()).hexdigest())

    def cache_plan(self) -> None:
        """``plan.json`` for the ``procedure.yaml`` there is, from the plan as read: a run recorded before
        the engine wrote it is read in milliseconds afterwards (``bench/bench_show_certificate.py``)."""
        self._write_plan_json(json.loads(self.plan().model_dump_json()), self.plan_sha256())

    def _write_plan_json(self, data: Any, digest: str) -> None:
        # written beside and renamed over: a reader never sees half a file, and a symlink there is replaced,
        # not followed
        part = self.path / f".{PLAN_JSON}.part"
        part.write_text(json.dumps({"procedure_sha256": digest, "plan": data}), encoding="utf-8")
        os.replace(part, self.plan_json_file)

    def write_meta(self, *, run_id: str, sensor: str, speed: float | None, rig_file: str, procedure_file: str,
                   parameters: dict[str, Any], seed: int) -> None:
        """``run.json``."""
        self.meta_file.write_text(json.dumps(
            {"run_id": run_id, "sensor": sensor, "speed": speed, "rig_file": rig_file,
             "procedure_file": procedure_file, "parameters": parameters, "seed": seed}, indent=2))

    def copy_configuration(self, rig_path: Path, sensors_path: Path) -> None:
        """The rig file and the sensor inventory the run is made with, as ``rig.yaml`` and ``sensors.yaml``."""
        shutil.copyfile(rig_path, self.rig_file)
        shutil.copyfile(sensors_path, self.sensors_file)

    # ---------------------------------------------------------------------------------- reading
    @cached_property
    def _meta(self) -> RunMeta:
        return load_meta(self.path)

    def meta(self) -> RunMeta:
        """``run.json``, validated (a RunFileError at its place)."""
        return self._meta

    @property
    def run_id(self) -> str:
        return self.meta().run_id

    @cached_property
    def _plan_bytes(self) -> bytes:
        return read_run_bytes(self.path, PLAN, limit=RUN_PLAN_LIMITS.max_file_bytes)

    def plan_sha256(self) -> str:
        """The SHA-256 of ``procedure.yaml``, the plan of record."""
        return hashlib.sha256(self._plan_bytes).hexdigest()

    @cached_property
    def _plan(self) -> Plan:
        cached = self._plan_of_json()
        return cached if cached is not None else self._plan_of_yaml()

    def plan(self) -> Plan:
        """The run's plan: from ``plan.json`` when it is the JSON of this ``procedure.yaml``, else from
        the YAML; any problem a RunFileError at its place."""
        return self._plan

    def _plan_of_json(self) -> Plan | None:
        if not self.plan_json_file.is_file():
            return None
        data = load_run_json(self.path, PLAN_JSON, limit=RUN_PLAN_LIMITS.max_file_bytes, finite=False)
        if not isinstance(data, dict) or data.get("procedure_sha256") != self.plan_sha256():
            return None  # not the JSON of this procedure.yaml: the YAML is the record
        try:
            return Plan.model_validate(data.get("plan"))
        except ValidationError:
            return None  # the YAML says where it is wrong

    def _plan_of_yaml(self) -> Plan:
        # the fast loader (no aliases, bounded depth and size); only a plan that does not validate is
        # read again the slow way, for the line and column of the damage
        data = load_run_yaml(self.path, PLAN, limits=RUN_PLAN_LIMITS)
        try:
            return Plan.model_validate(data)
        except ValidationError:
            pass
        try:
            validate_model(Plan, load_yaml(self.plan_file, limits=RUN_PLAN_LIMITS))
        except DiagnosticError as exc:
            raise RunFileError(exc.diagnostics) from None
        raise RunFileError.at(self.plan_file, "cannot be read as a plan")  # pragma: no cover

    @cached_property
    def _rig(self) -> RigConfig:
        return load_rig_doc(self.inside(RIG))[0]

    def rig(self) -> RigConfig:
        """The run's own ``rig.yaml``, validated (its errors name file:line:column)."""
        return self._rig

    @cached_property
    def _sensors(self) -> SensorInventory:
        return load_sensors(self.inside(SENSORS))

    def sensors(self) -> SensorInventory:
        """The run's own ``sensors.yaml``, validated."""
        return self._sensors

    @cached_property
    def _events(self) -> list[JournalEvent]:
        return list(read_journal(self.inside(JOURNAL)))

    def events(self) -> list[JournalEvent]:
        """Every event of the journal, in order, read once."""
        return self._events

    @cached_property
    def _digest(self) -> tuple[list[Segment], dict[tuple[str, str], list[tuple[float, float]]]]:
        # ObsPy comes with the segments' model: imported when a reader needs segments, not by `rig show`
        from rig.engine.segment_windows import SegmentWindows

        windows = SegmentWindows()
        readings: dict[tuple[str, str], list[tuple[float, float]]] = {}
        for ev in self.events():
            windows.feed(ev)
            if isinstance(ev, Reading) and ev.value is not None and ev.instrument is not None:
                readings.setdefault((ev.instrument, ev.quantity), []).append((ev.ts, ev.value))
        return sorted(windows.closed, key=lambda s: s.start), readings

    def segments(self) -> list[Segment]:
        """The closed segments of the journal as :func:`rig.run_segments.load_segments` gives them, from
        the events read once (a run that has ended: the engine's live readers follow the journal instead)."""
        return [s.model_copy() for s in self._digest[0]]

    def readings(self, instrument: str, quantity: str = "temperature") -> list[tuple[float, float]]:
        """(ts, value) of the journal's readings of one instrument, from the events read once."""
        return list(self._digest[1].get((instrument, quantity), []))

    def analyses(self) -> list[RunAnalysis]:
        """Every analysis the journal records as written, in order. A result file must be a regular
        file inside the run's ``results/``: a journal that names ``../other_run/results/...`` would
        otherwise pass another run's result as this one's."""
        out = []
        for ev in self.events():
            if not isinstance(ev, Analysis) or ev.status != "ok":
                continue
            file = (ev.result or {}).get("file")
            if file:
                role = f"result of the {ev.method} analysis named in the journal"
                out.append(RunAnalysis(ev.method, ev, self.inside(str(file), folder=RESULTS, role=role)))
        return out

    def result(self, file: Path) -> Any:
        """The JSON of one result file (a path inside ``results/``, as :meth:`analyses` gives it)."""
        return load_run_json(self.path, file.relative_to(self.path), folder=RESULTS)

    def result_names(self) -> list[str]:
        """The names of the files in ``results/``, sorted."""
        return sorted(p.name for p in self.results_dir.glob("*.json"))

    def certificate_files(self) -> list[Path]:
        """The JSON of each certificate written into the run directory (``certificate-<serial>-<number>.json``),
        sorted; read them with :func:`rig.run_input.load_run_json` (as untrusted input)."""
        return sorted(self.path.glob("certificate-*.json"))

    def data_files(self) -> list[Path]:
        """Every file of the SDS archive (:func:`rig.run_input.data_files`)."""
        return data_files(self.path, DATA)

    def state(self) -> RunState:
        """Running, interrupted or ended (:func:`rig.engine.run_state.run_state`)."""
        return run_state(self.path)

    def status(self, recorded: str | None = None) -> tuple[str, str]:
        """The status in :data:`rig.run_statuses.STATUSES` and its reason, from the directory alone."""
        return run_status(self.path, recorded)

    def position_of(self, segments: str) -> int | None:
        """The sensor position (the plan's ``mount: {position: n}``) in which the segments of
        ``segments`` (a pattern) were recorded; None when the plan names none or several."""
        if not segments:
            return None
        found: set[int] = set()
        mount: MountArgs | None = None
        for action in self.plan().actions:
            if isinstance(action.args, PromptArgs) and action.args.mount is not None:
                mount = action.args.mount
            if mount is not None and any(fnmatch.fnmatchcase(s, segments) for s in action.segments):
                found.add(mount.position)
        return found.pop() if len(found) == 1 else None


__all__ = ["DATA", "JOURNAL", "LOG", "META", "PLAN", "PLAN_JSON", "RESULTS", "RIG", "SENSORS", "RunAnalysis",
           "RunDir"]
