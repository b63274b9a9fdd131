"""``rig db upgrade`` and ``rig sync``: the laboratory's shared PostgreSQL store.

``rig db upgrade`` applies the schema steps the store does not have yet (each numbered SQL file once,
in order); ``rig db version`` says which it has. ``rig sync [--runs-dir runs]`` (re)sends every run
and certificate of the runs directory, which changes nothing for what the store has already. The
store is the ``history:`` URL of ``--rig FILE``, else of the laboratory file (``--lab FILE``, default
``config/laboratory.yaml``). Exit 2: nothing configured or bad input; 3: the server did not answer.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

#: exit status when the laboratory store does not answer (2 is bad input)
EXIT_UNREACHABLE = 3


def add_store_options(p: argparse.ArgumentParser) -> None:
    """``--rig FILE`` and ``--lab FILE``: where the laboratory store's URL is read."""
    p.add_argument("--rig", type=Path, metavar="FILE", default=None,
                   help="a rig file whose history: names the laboratory store (before the laboratory file's)")
    p.add_argument("--lab", type=Path, metavar="FILE", default=None,
                   help="the laboratory file whose history: names the store (default: config/laboratory.yaml)")


def lab_url_of(args: argparse.Namespace) -> str | None:
    """The laboratory store's URL the options name, None if none does (the embedded index)."""
    from rig.store_url import history_of, store_url

    return store_url(history_of(args.rig) if args.rig is not None else None, args.lab)


def _configured(args: argparse.Namespace, command: str) -> str | None:
    url = lab_url_of(args)
    if url is None:
        print(f"rig {command}: error: no laboratory store configured (history: postgresql://... in the laboratory "
              "file or the rig file); runs/index.sqlite needs no upgrade and no sync", file=sys.stderr)
    return url


def _guarded(command: str, args: argparse.Namespace, run: Callable[[argparse.Namespace], int]) -> int:
    from rig.diagnostics import DiagnosticError
    from rig.engine.store import LabStoreUnavailable
    from rig.store_url import StoreUrlError

    try:
        return run(args)
    except LabStoreUnavailable as exc:
        print(f"rig {command}: error: {exc}", file=sys.stderr)
        return EXIT_UNREACHABLE
    except DiagnosticError as exc:
        for d in exc.diagnostics:
            print(d, file=sys.stderr)
        return 2
    except (StoreUrlError, OSError) as exc:
        print(f"rig {command}: error: {exc}", file=sys.stderr)
        return 2


def _upgrade(args: argparse.Namespace) -> int:
    from rig.engine.lab_pg import LAB_VERSION, LabDatabase

    url = _configured(args, "db upgrade")
    if url is None:
        return 2
    db = LabDatabase(url)
    applied = db.upgrade()
    if applied:
        print(f"{db.server}: schema upgraded to version {LAB_VERSION} (applied {', '.join(map(str, applied))})")
    else:
        print(f"{db.server}: schema already at version {LAB_VERSION}")
    return 0


def _version(args: argparse.Namespace) -> int:
    from rig.engine.lab_pg import LAB_VERSION, LabDatabase

    url = _configured(args, "db version")
    if url is None:
        return 2
    db = LabDatabase(url)
    have = db.version()
    print(f"{db.server}: schema version {have} (this Sixcal: {LAB_VERSION})"
          + ("; run `rig db upgrade`" if have < LAB_VERSION else ""))
    return 0


def _sync(args: argparse.Namespace) -> int:
    from rig.lab_sync import sync_runs_dir

    url = _configured(args, "sync")
    if url is None:
        return 2
    if not args.runs_dir.is_dir():
        print(f"rig sync: error: {args.runs_dir}: no such directory", file=sys.stderr)
        return 2
    report = sync_runs_dir(args.runs_dir, url)
    for line in report.lines():
        print(line)
    return 0


def cmd_db(args: argparse.Namespace) -> int:
    return _guarded(f"db {args.db_command}", args, {"upgrade": _upgrade, "version": _version}[args.db_command])


def cmd_sync(args: argparse.Namespace) -> int:
    return _guarded("sync", args, _sync)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rig db`` and ``rig sync``."""
    p = sub.add_parser("db", help="the laboratory's shared store (PostgreSQL): schema upgrade and version")
    db_sub = p.add_subparsers(dest="db_command", required=True, metavar="DB_COMMAND")
    for name, text in (("upgrade", "apply the schema steps the store does not have yet"),
                       ("version", "the schema version the store has")):
        q = db_sub.add_parser(name, help=text)
        add_store_options(q)
        q.set_defaults(func=cmd_db)

    p = sub.add_parser("sync", help="(re)send every run and certificate of a runs directory to the laboratory store")
    p.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where runs are stored (default runs/)")
    add_store_options(p)
    p.set_defaults(func=cmd_sync)
