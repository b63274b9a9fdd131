"""Where a rig's certificate register and calibration history live: the ``history:`` of the rig file
or of the laboratory file (``config/laboratory.yaml``), else the embedded ``runs/index.sqlite``.

``history: postgresql://lab-db.example/sixcal`` (or ``postgresql:///sixcal?service=lab``) points a rig
at the laboratory's PostgreSQL store. The URL names the server and the database only: the user and
the password come from the environment (``PGUSER``, ``PGPASSWORD``), ``~/.pgpass`` or a libpq service
file (``PGSERVICE``, ``~/.pg_service.conf``), never from a file of the repository, so a URL that
carries a password is refused.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import urlsplit

from rig.paths import REPO_ROOT

DEFAULT_LAB_FILE = REPO_ROOT / "config" / "laboratory.yaml"

SCHEMES = ("postgresql", "postgres")


class StoreUrlError(ValueError):
    """A ``history:`` value that is no PostgreSQL URL this code accepts (the message says why)."""


def check_store_url(url: str) -> str:
    """``url`` if it is a ``postgresql://`` URL without a password; :class:`StoreUrlError` otherwise."""
    parts = urlsplit(url)
    if parts.scheme not in SCHEMES:
        raise StoreUrlError(f"history: {url!r} is not a postgresql:// URL (leave it out for runs/index.sqlite)")
    if parts.password is not None:
        raise StoreUrlError("history: the URL carries a password; give it in PGPASSWORD, ~/.pgpass or a libpq "
                            "service file instead, never in a file of the repository")
    return url


def server_name(url: str) -> str:
    """The server and database a URL names, for messages (no user): ``lab-db:5432/sixcal``."""
    parts = urlsplit(url)
    host = parts.hostname or "localhost"
    port = f":{parts.port}" if parts.port else ""
    query = f"?{parts.query}" if parts.query else ""
    return f"postgresql://{host}{port}{parts.path}{query}"


def history_of(path: Path) -> str | None:
    """The ``history:`` URL a rig file or the laboratory file names, None if it names none (or there
    is no such file). Only that key is read, so reading it needs none of the rest of the file."""
    from rig.yaml_source import load_yaml

    if not path.is_file():
        return None
    data = load_yaml(path).data
    value = data.get("history") if isinstance(data, dict) else None
    return check_store_url(str(value)) if value else None


def store_url(rig_history: str | None, lab_path: Path | None = None) -> str | None:
    """The lab store's URL: the rig file's ``history:``, else the laboratory file's; None: SQLite."""
    if rig_history:
        return check_store_url(rig_history)
    return history_of(lab_path or DEFAULT_LAB_FILE)
