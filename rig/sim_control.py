"""The operator's hands on a rig served by ``rig sim``: physical actions on a control channel.

On the real rig a person turns the sensor when a prompt asks; a run against ``rig sim`` (``rig run
--rig FILE`` over TCP, on the wall clock) has nobody to turn the simulated one, so only the axis the
simulator happens to have on the tilt axis could be calibrated. ``rig sim`` therefore listens on a
loopback control port for one JSON object per line, ``{"mount": {"axis": "HJX", "position": 2}}``
(the fields of a procedure's ``mount:``: setup, axis, position, heading_deg, roll_deg, pitch_deg, face),
mounts its simulated sensor so and answers ``{"ok": true, ...}`` or ``{"ok": false, "error": ...}``.
``rig sim-mount`` sends one such action.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any, Protocol

from pydantic import ValidationError

from rig.procedure.schema import Mount

MAX_LINE = 4096  # an action is a short JSON object; a longer line is refused, not buffered


class Mountable(Protocol):
    """What the control channel acts on: the simulated rig."""

    def declare_setup(self, *, setup: str, axis: str, position: int, heading_deg: float | None = None,
                      roll_deg: float = 0.0, pitch_deg: float = 0.0) -> None: ...


def apply_action(rig: Mountable, message: Any) -> dict[str, Any]:
    """Carry out one action (a decoded JSON object) on ``rig``; the reply to send back."""
    if not isinstance(message, dict) or set(message) != {"mount"}:
        return {"ok": False, "error": 'expected {"mount": {...}}, the only action the simulated operator takes'}
    try:
        mount = Mount.model_validate(message["mount"])
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'mount'}: {e['msg']}" for e in exc.errors())
        return {"ok": False, "error": f"mount: {problems}"}
    # a heading only where one was given: a tilt set-up keeps the pier heading the world has
    heading = mount.heading_deg if "heading_deg" in mount.model_fields_set else None
    rig.declare_setup(setup=mount.setup, axis=mount.axis, position=mount.position, heading_deg=heading,
                      roll_deg=mount.roll_deg, pitch_deg=mount.pitch_deg)
    done = {"setup": mount.setup, "axis": mount.axis, "position": mount.position, "heading_deg": heading,
            "roll_deg": mount.roll_deg, "pitch_deg": mount.pitch_deg}
    return {"ok": True, "mount": {k: v for k, v in done.items() if v is not None}}


async def serve_control(rig: Mountable, host: str = "127.0.0.1", port: int = 0) -> asyncio.Server:
    """Listen for actions on ``host:port`` (0: any free port) until the server is closed."""

    async def handle(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while line := await reader.readline():
                if len(line) > MAX_LINE:
                    reply: dict[str, Any] = {"ok": False, "error": f"line longer than {MAX_LINE} bytes"}
                else:
                    try:
                        reply = apply_action(rig, json.loads(line))
                    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                        reply = {"ok": False, "error": f"not JSON: {exc}"}
                writer.write(json.dumps(reply).encode() + b"\n")
                await writer.drain()
        except (ConnectionError, asyncio.LimitOverrunError, ValueError):
            pass  # a client that went away or sent an endless line: drop it, keep serving the others
        finally:
            writer.close()

    return await asyncio.start_server(handle, host, port, limit=MAX_LINE + 2)


def control_url(server: asyncio.Server) -> str:
    """``socket://HOST:PORT`` of a listening control server."""
    host, port = server.sockets[0].getsockname()[:2]
    return f"socket://{host}:{port}"


async def send_action(url: str, action: dict[str, Any], timeout: float = 10.0) -> dict[str, Any]:
    """Send one action to ``rig sim``'s control channel at ``url`` (``socket://HOST:PORT``); its reply."""
    host, _, port = url.removeprefix("socket://").rpartition(":")
    reader, writer = await asyncio.wait_for(asyncio.open_connection(host, int(port)), timeout)
    try:
        writer.write(json.dumps(action).encode() + b"\n")
        await writer.drain()
        line = await asyncio.wait_for(reader.readline(), timeout)
    finally:
        writer.close()
    if not line:
        raise ConnectionError(f"{url}: closed without a reply")
    reply: dict[str, Any] = json.loads(line)
    return reply
