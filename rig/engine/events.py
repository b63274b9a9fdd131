"""The journal's events: one pydantic model per event type, and the one list of them (``EVENTS``).

Every line of ``journal.jsonl`` is one of these models: ``ts`` (clock time, UNIX s), ``utc`` (ISO text
of ``ts``, never the wall clock: a simulated run repeats to the bit) and ``event`` (the type's name),
then the type's own fields. :func:`make_event` builds one for writing and is strict: an unknown event
name, an unknown field, a missing or mistyped field is an error (:class:`JournalEventError`), so a
misspelt field fails the test that writes it. :func:`parse_event` reads one line back and is lenient
where the past requires it:

- a field this version does not know (written by an older or newer version) is kept in
  ``model_extra`` and written back unchanged, but no reader looks at it;
- an event type this version does not know becomes an :class:`UnknownEvent` (name and fields kept),
  which readers skip.

The fields are those the previous, dict-based journal wrote, so journals of earlier runs read as they
are (``tests/data/journal-v1.jsonl`` is one).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator


class JournalEventError(ValueError):
    """An event does not match its model (at write time), or a line is not an event (at read time)."""


class JournalEvent(BaseModel):
    """What every journal line has."""

    # extra='allow' is for reading lines of other versions; writing refuses extras (see make_event)
    model_config = ConfigDict(extra="allow", frozen=True)

    ts: float
    utc: str
    event: str

    @model_validator(mode="before")
    @classmethod
    def _utc_of_ts(cls, data: Any) -> Any:
        # every version wrote utc; a hand-made line without it gets it from ts rather than failing
        if isinstance(data, dict) and "utc" not in data and isinstance(data.get("ts"), int | float):
            data = {**data, "utc": utc_text(float(data["ts"]))}
        return data

    @property
    def extra(self) -> dict[str, Any]:
        """Fields of another version of the journal that this one does not know (kept, not used)."""
        return dict(self.model_extra or {})


# ----------------------------------------------------------------------------------- the run
class RunStart(JournalEvent):
    """A run directory was created and the run begins."""

    event: Literal["run_start"] = "run_start"
    run_id: str
    procedure: str
    sensor: str
    rig: str
    simulated: bool
    speed: float | None = None
    parameters: dict[str, Any] = Field(default_factory=dict)
    actions: int


class Connected(JournalEvent):
    """The instruments the plan needs are connected (name -> URL)."""

    event: Literal["connected"] = "connected"
    instruments: dict[str, str]


class RunEnd(JournalEvent):
    """The run is over and the rig safe: completed, aborted, failed or unsafe."""

    event: Literal["run_end"] = "run_end"
    status: str
    message: str = ""


class Resume(JournalEvent):
    """``rig resume`` continues the run after action ``after_index`` (see :mod:`rig.engine.resume_point`).

    ``crashed_at`` is the dead process's last journal line, ``data_end`` where the archive's channels
    end (after the repair); windows of the journal from ``void_from`` on were cut (``segment_cut``),
    the completed steps ``redone`` are run again, the steps ``missing`` cannot be (``missing_reason``).
    ``reopened_segments`` were open at the crash and go on after the restore and ``lead_in_s``
    seconds recorded at rest inside them.
    """

    event: Literal["resume"] = "resume"
    after_index: int
    crashed_at: float
    speed: float | None = None
    reopened_segments: list[str] = Field(default_factory=list)
    completed_index: int | None = None  # the last action the journal records as done
    data_end: dict[str, float] = Field(default_factory=dict)
    void_from: float | None = None
    redone: list[str] = Field(default_factory=list)
    missing: list[str] = Field(default_factory=list)
    missing_reason: str | None = None
    lead_in_s: float = 0.0


class Repair(JournalEvent):
    """What ``rig resume`` cut back before appending (see :mod:`rig.engine.repair`)."""

    event: Literal["repair"] = "repair"
    what: Literal["archive_tail", "archive_trim", "journal_tail", "spill_restored", "recorder_tail"]
    file: str
    action: str | None = None  # journal_tail: what was done with the torn line
    at_byte: int | None = None
    bytes: int | None = None
    side_file: str | None = None
    from_bytes: int | None = None  # archive_*: the file's length before and after
    to_bytes: int | None = None
    records_kept: int | None = None
    journal_lines: int | None = None  # spill_restored: what a full disk had kept outside the run
    data_files: int | None = None
    first_bad_byte: int | None = None
    samples_dropped: int | None = None
    common_end: float | None = None
    samples_recovered: int | None = None  # recorder_tail: frames of the tail file written into the archive
    recovered_from: float | None = None
    recovered_until: float | None = None
    records_replaced: int | None = None  # records of the chunk the kill interrupted, written again whole


class Restore(JournalEvent):
    """A resumed run brings the rig back to the state its plan had reached."""

    event: Literal["restore"] = "restore"
    table_target: float | None = None
    setpoint: float | None = None
    mount: dict[str, Any] | None = None  # the set-up of the last prompt before the restart


class Resoak(JournalEvent):
    """A resumed run soaks again: the temperature left its band while the process was down."""

    event: Literal["resoak"] = "resoak"
    index: int
    temperatures: list[float]
    setpoint: float


# ----------------------------------------------------------------------------------- steps
class ActionStart(JournalEvent):
    """A plan step begins."""

    event: Literal["action_start"] = "action_start"
    index: int
    kind: str
    source: str = ""
    description: str = ""


class ActionEnd(JournalEvent):
    """A plan step is done (resume continues after the last one)."""

    event: Literal["action_end"] = "action_end"
    index: int
    kind: str


class SegmentStart(JournalEvent):
    """A labelled time window opens (``ts`` is its start)."""

    event: Literal["segment_start"] = "segment_start"
    label: str
    reopened: bool = False  # opened again by a resume


class SegmentEnd(JournalEvent):
    """A labelled time window closes (``ts`` is its end)."""

    event: Literal["segment_end"] = "segment_end"
    label: str
    closed_by: str | None = None  # 'resume': closed where the data of a crashed run stopped


class SegmentCut(JournalEvent):
    """``rig resume`` takes back the end of a window whose data did not reach the disk (the steps there
    are run again, or were lost): the window of ``label`` that started at ``start`` ends at ``until``;
    one that starts at or after ``until`` is gone, open or closed (:mod:`rig.engine.segment_windows`)."""

    event: Literal["segment_cut"] = "segment_cut"
    label: str
    start: float
    until: float


class Command(JournalEvent):
    """A driver call of a step, with its reply or its error."""

    event: Literal["command"] = "command"
    instrument: str
    method: str
    args: list[Any] = Field(default_factory=list)
    reply: Any = None
    error: str | None = None


class Reading(JournalEvent):
    """A reading of an instrument (the IMU's adds its accelerometer and board temperatures)."""

    event: Literal["reading"] = "reading"
    instrument: str | None
    quantity: str = "temperature"
    value: float | None
    unit: str = "degC"
    accelerometer: float | None = None
    board: float | None = None


class Stable(JournalEvent):
    """The temperature held inside its band long enough."""

    event: Literal["stable"] = "stable"
    setpoint: float
    tolerance: float
    after: float


class ImuCheck(JournalEvent):
    """The IMU delivers frames."""

    event: Literal["imu_check"] = "imu_check"
    frames: int


class Recording(JournalEvent):
    """The recorder's account at the end of the run."""

    event: Literal["recording"] = "recording"
    frames: int
    written: int
    dropped: int
    corrupted: int
    gaps: int


# ----------------------------------------------------------------------------------- the operator
class Prompt(JournalEvent):
    """The operator is asked."""

    event: Literal["prompt"] = "prompt"
    message: str
    choices: list[str]


class Answer(JournalEvent):
    """The operator answered."""

    event: Literal["answer"] = "answer"
    message: str
    answer: str


class Setup(JournalEvent):
    """The set-up the operator confirmed (``simulated``: a simulated rig mounted its sensor so)."""

    event: Literal["setup"] = "setup"
    simulated: bool
    setup: str
    axis: str
    position: int
    heading_deg: float | None = None
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    face: str | None = None  # the sensor axis up, where the prompt named it (Xup, Zdown, ...)


class Pause(JournalEvent):
    """The procedure is held (the recorder keeps recording)."""

    event: Literal["pause"] = "pause"
    reason: str


class Continue(JournalEvent):
    """The procedure continues after a pause."""

    event: Literal["continue"] = "continue"


class Abort(JournalEvent):
    """The run ends early (``by``: operator or interlock)."""

    event: Literal["abort"] = "abort"
    reason: str
    by: str
    index: int | None = None


# ----------------------------------------------------------------------------------- safety
class Interlock(JournalEvent):
    """An interlock tripped."""

    event: Literal["interlock"] = "interlock"
    name: str  # the interlock's
    message: str
    reaction: str


class InterlockClear(JournalEvent):
    """A tripped interlock's condition is gone."""

    event: Literal["interlock_clear"] = "interlock_clear"
    name: str  # the interlock's


class LinkLost(JournalEvent):
    """An instrument's link failed; its driver reconnects with back-off (``link_restored`` when back)."""

    event: Literal["link_lost"] = "link_lost"
    instrument: str
    reason: str


class LinkRestored(JournalEvent):
    """An instrument's link works again after an outage of ``outage_s`` clock seconds."""

    event: Literal["link_restored"] = "link_restored"
    instrument: str
    outage_s: float


class InterlockBlind(JournalEvent):
    """The interlocks that judge temperatures (``interlocks``) have no fresh reading of ``instrument``:
    the one due at ``since`` (clock time) did not come."""

    event: Literal["interlock_blind"] = "interlock_blind"
    instrument: str
    interlocks: list[str]
    since: float


class InterlockSighted(JournalEvent):
    """A reading of ``instrument`` came again; the interlocks could not judge it for ``blind_s`` seconds."""

    event: Literal["interlock_sighted"] = "interlock_sighted"
    instrument: str
    blind_s: float


class SafeState(JournalEvent):
    """An instrument's safe command, read back: ``confirmed`` (None: a trip of an earlier version) or not."""

    event: Literal["safe_state"] = "safe_state"
    instrument: str
    action: str
    confirmed: bool | None = None
    read_back: str | None = None  # what the read-back showed ('stopped, output 0 %'); absent: nothing read
    problem: str | None = None  # why it is not confirmed (a read-back that failed, with its reason)
    reason: str | None = None  # the interlock that asked for it
    retry: int | None = None  # the retry that confirmed it


class Error(JournalEvent):
    """Something failed (a step, a reading, a link, the teardown)."""

    event: Literal["error"] = "error"
    message: str
    index: int | None = None
    source: str | None = None


# ----------------------------------------------------------------------------------- results
class Analysis(JournalEvent):
    """An analysis step's outcome: ``ok`` with its summary (``result``), ``failed`` or ``skipped``."""

    event: Literal["analysis"] = "analysis"
    method: str
    status: Literal["ok", "failed", "skipped"]
    result: dict[str, Any] | None = None
    message: str | None = None
    reason: str | None = None


class IndexWrite(JournalEvent):
    """The run index (``runs/index.sqlite``) refused a write of this run (locked past its bounded
    wait, or damaged: ``ok`` false), or the run's rows were written again from the run directory
    (``write`` 'catch-up'). The run goes on either way: its directory is the record."""

    event: Literal["index"] = "index"
    write: str  # what was written: 'run', 'status', 'catch-up'
    ok: bool
    message: str


class UnknownEvent(JournalEvent):
    """A line of an event type this version does not know (another version wrote it): kept, not used."""


#: the one list of event types; a new event is a model above and a line here
EVENT_TYPES: tuple[type[JournalEvent], ...] = (
    RunStart, Connected, RunEnd, Resume, Repair, Restore, Resoak,
    ActionStart, ActionEnd, SegmentStart, SegmentEnd, SegmentCut, Command, Reading, Stable, ImuCheck, Recording,
    Prompt, Answer, Setup, Pause, Continue, Abort,
    Interlock, InterlockClear, LinkLost, LinkRestored, InterlockBlind, InterlockSighted, SafeState, Error,
    Analysis, IndexWrite,
)
EVENTS: dict[str, type[JournalEvent]] = {t.model_fields["event"].default: t for t in EVENT_TYPES}

#: the union of the list, for schemas (``TypeAdapter(Event)``), discriminated by the event name
Event = Annotated[Union[EVENT_TYPES], Field(discriminator="event")]  # type: ignore[valid-type]  # noqa: UP007 - a union built from the list at run time


def utc_text(ts: float) -> str:
    """The ``utc`` field of ``ts`` (derived from the clock time, so it repeats with it)."""
    return datetime.fromtimestamp(ts, tz=UTC).isoformat()


def _problems(exc: ValidationError) -> str:
    return "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'event'}: {e['msg']}" for e in exc.errors())


def make_event(event: str, ts: float, **fields: Any) -> JournalEvent:
    """The model of a new event, checked strictly: unknown name, unknown or wrong field -> error."""
    model = EVENTS.get(event)
    if model is None:
        raise JournalEventError(f"unknown journal event {event!r} (known: {', '.join(sorted(EVENTS))})")
    unknown = sorted(set(fields) - set(model.model_fields))
    if unknown:
        known = ", ".join(f for f in model.model_fields if f not in ("ts", "utc", "event")) or "none"
        raise JournalEventError(f"journal event {event!r}: unknown field(s) {', '.join(unknown)} (its fields: {known})")
    try:
        return model.model_validate({"ts": ts, "utc": utc_text(ts), "event": event, **fields})
    except ValidationError as exc:
        raise JournalEventError(f"journal event {event!r}: {_problems(exc)}") from None


def parse_event(record: dict[str, Any]) -> JournalEvent:
    """A journal line's record as its model; an event type of another version as :class:`UnknownEvent`."""
    model = EVENTS.get(str(record.get("event", "")), UnknownEvent)
    try:
        return model.model_validate(record)
    except ValidationError as exc:
        raise JournalEventError(_problems(exc)) from None


def event_record(ev: JournalEvent) -> dict[str, Any]:
    """What a journal line holds: the fields given when the event was made (defaults not written, so
    a line is as short as before) and any field of another version it was read with."""
    return ev.model_dump(exclude_unset=True)
