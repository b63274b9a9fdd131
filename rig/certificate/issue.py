"""Issuing a certificate: compose the runs' results, draw its number, write its files, record it.

One service for ``rig certificate``, the TUI's History and a procedure's own last step
(``analyze: {method: certificate}``, which the engine reaches through the callable it is handed).
"""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rig.certificate.model import Certificate
    from rig.run_dir import RunDir

DEFAULT_TEMPLATE = Path(__file__).resolve().parent / "templates" / "certificate.typ"


def index_path(run_dirs: list[Path] | list[RunDir]) -> Path:
    """The run index the runs belong to: ``index.sqlite`` beside the (first) run directory."""
    return Path(run_dirs[0]).resolve().parent / "index.sqlite"


def issue_certificate(run_dirs: list[Path] | list[RunDir], *, serial: str | None = None, out_dir: Path | None = None,
                      limits_path: Path | None = None, template: Path = DEFAULT_TEMPLATE,
                      index: Path | None = None, provisional: bool = False, own_run: Path | None = None,
                      index_wait: float | None = None, lab_path: Path | None = None,
                      ) -> tuple[Certificate, dict[str, Path]]:
    """Compose, number, write and record one certificate; returns it and its files.

    A run still running or interrupted is refused unless ``provisional``; such a certificate is
    marked PROVISIONAL and enters no calibration history. ``own_run``: the run whose own last step
    asks for this certificate (the engine's ``analyze: {method: certificate}``). ``index_wait``: how
    long the index's lock is waited for (default the index's own, ``INDEX_WAIT_S``).
    """
    # the certificate machinery (matplotlib, Typst, ObsPy) and the models (pydantic) are imported when a
    # certificate is made, not whenever the `rig` command line starts
    from rig.certificate.compose import Issue, compose, history_entries, issue_date
    from rig.certificate.limits import default_limits_path, load_limits
    from rig.certificate.render import write_certificate
    from rig.certificate.runs import load_run
    from rig.lab_register import Registration, open_register

    # each run's files are read once, here and by compose
    runs = [load_run(p) for p in run_dirs]
    wait = {} if index_wait is None else {"timeout": index_wait}
    history = open_register(index or index_path(run_dirs), lab_store_of(runs[0].path, lab_path), **wait)
    if limits_path is None:
        limits_path = default_limits_path(runs[0].sensors().model)
    limits = load_limits(limits_path)
    # compose before drawing a number, so bad input does not use one up
    draft = compose(runs, limits=limits, limits_path=limits_path, history=history,
                    issue=Issue(number="DRAFT", issued=""), serial=serial, own_run=own_run, provisional=provisional,
                    lab_path=lab_path)
    reissue = None if provisional else history.same_runs(draft.item.serial, [p.run_id for p in draft.procedures])
    now = datetime.now(UTC)
    made: dict[str, Any] = {}

    def write(number: str) -> Registration:
        cert = draft.model_copy(update={"number": number, "reissue_of": reissue,
                                        "dates": draft.dates.model_copy(update={"issued": issue_date(now, draft)})})
        folder = out_dir or runs[-1].path
        before = set(folder.iterdir()) if folder.is_dir() else set()
        try:
            made["cert"], made["paths"] = cert, write_certificate(cert, folder, template)
        except BaseException:
            # no half-written certificate bears the number (a laboratory register hands it out again)
            for f in set(folder.iterdir()) - before if folder.is_dir() else ():
                if number in f.name:
                    f.unlink(missing_ok=True)
            raise
        return Registration(serial=cert.item.serial, runs=[p.run_id for p in cert.procedures],
                            issued=cert.dates.issued, provisional=cert.provisional is not None,
                            certificate=cert.model_dump(mode="json"), files=made["paths"],
                            # a provisional one is no calibration a later one drifts from
                            entries=history_entries(cert) if cert.provisional is None else [])

    history.issue(draft.item.serial, now, write)
    return made["cert"], made["paths"]


def lab_store_of(run_dir: Path, lab_path: Path | None) -> str | None:
    """The laboratory store a run's certificate is registered in: its rig file's ``history:``, else the
    laboratory file's (:mod:`rig.store_url`); None: the run index beside the run."""
    from rig.store_url import history_of, store_url

    return store_url(history_of(run_dir / "rig.yaml"), lab_path)


def certify_own_run(run_dir: Path, index_wait: float) -> dict[str, Any]:
    """The certificate of a run's sensor from the run's own results, written into its directory, as
    its own last step asks (the engine's certifier); returns what the journal records of it."""
    cert, paths = issue_certificate([run_dir], own_run=run_dir, index_wait=index_wait)
    return {"name": "certificate", "number": cert.number, "sensor": cert.item.serial,
            "files": {k: str(p.relative_to(run_dir)) for k, p in paths.items()},
            "verdicts": {v: sum(1 for c in cert.conformity if c.verdict == v) for v in ("pass", "marginal", "fail")}}
