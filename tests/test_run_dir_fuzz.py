"""Fuzzing the readers of a run directory: ``rig certificate``, ``rig show`` and the TUI's History on
crafted copies of a real run end in exit 0 or 2 with no traceback, within a bounded time.

The copies carry each fault a hostile or damaged run directory can hold (an alias bomb, deep nesting, non-finite numbers, a
huge journal line, a result of another run, symlinks out of the run, FIFOs, wrong types) and random
damage to each file (byte flips, truncations, insertions, JSON values replaced, a file deleted or
swapped for a FIFO or a symlink). Cases come from a seeded generator, so CI runs the same ones each
time; ``SIXCAL_FUZZ_CASES=500 SIXCAL_FUZZ_SEED=7`` runs a longer, other search by hand. All cases run
in one worker process (``tests/run_dir_driver.py``, under a 4 GB address-space limit), which says
when it starts and ends each command: one that takes longer than ``HANG_S`` is a hang.
"""

from __future__ import annotations

import json
import os
import random
import resource
import select
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.crafted_runs import RESULT, copy_run, edit_journal, make_base_run

REPO = Path(__file__).resolve().parent.parent
CASES = int(os.environ.get("SIXCAL_FUZZ_CASES", "30"))
SEED = int(os.environ.get("SIXCAL_FUZZ_SEED", "20261218"))
HANG_S = 60.0  # one command on one case (a certificate takes ~1 s; a loaded CI machine is slower)
MEMORY = 4 << 30


# ------------------------------------------------------------------------------------ the faults
def _alias_bomb(run: Path) -> None:
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    levels += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    plan = run / "procedure.yaml"
    plan.write_text("\n".join(levels) + "\n" + plan.read_text().replace("parameters: {}", "parameters: {p: *a8}"))


def _append(run: Path, line: str) -> None:
    with open(run / "journal.jsonl", "a", encoding="utf-8") as fh:
        fh.write(line + "\n")


def _deep(n: int = 100_000) -> str:
    return "[" * n + "]" * n


def _tilt_file(name: str) -> Callable[[dict], dict]:
    def edit(r: dict) -> dict:
        if r["event"] == "analysis" and r["method"] == "tilt":
            r["result"]["file"] = name
        return r
    return edit


def _other_run(run: Path) -> None:
    other = run.parent / "other_run" / "results"
    other.mkdir(parents=True)
    (run / RESULT).rename(other / "tilt.json")
    edit_journal(run, _tilt_file("../other_run/results/tilt.json"))


def _replace_result(text: str) -> Callable[[Path], None]:
    return lambda run: (run / RESULT).write_text(text)


def _swap(rel: str, make: Callable[[Path, Path], None]) -> Callable[[Path], None]:
    def mutate(run: Path) -> None:
        path = run / rel if not rel.startswith("data:") else _data_file(run)
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()
        make(path, run)
    return mutate


def _fifo(path: Path, run: Path) -> None:
    os.mkfifo(path)


def _link_out(path: Path, run: Path) -> None:
    outside = run.parent.parent / f"outside-{path.name}"
    shutil.copy(REPO / "config" / ("sensors.yaml" if "sensors" in path.name else "rig.sim.yaml"), outside)
    path.symlink_to(outside)


def _link(target: str) -> Callable[[Path, Path], None]:
    return lambda path, run: path.symlink_to(target)


def _data_file(run: Path) -> Path:
    return sorted(p for p in (run / "data").rglob("*") if p.is_file())[0]


def _certificate_json(run: Path) -> Path:
    return sorted(run.glob("certificate-*.json"))[0]


FAULTS: dict[str, Callable[[Path], None]] = {
    "alias bomb in procedure.yaml": _alias_bomb,
    "nested result": _replace_result('{"method": "tilt", "steps": ' + _deep() + "}"),
    "nested journal line": lambda run: _append(run, '{"ts": 1, "utc": "x", "event": "reading", "x": ' + _deep() + "}"),
    "NaN scale factor": lambda run: (run / RESULT).write_text(
        (run / RESULT).read_text().replace('"scale_factor": 2', '"scale_factor": NaN, "x": 2', 1)),
    "1e999 in a step": lambda run: (run / RESULT).write_text(
        (run / RESULT).read_text().replace('"scale_factor": 2', '"scale_factor": 1e999, "x": 2')),
    "huge journal line": lambda run: _append(run, json.dumps({"ts": 1.0, "utc": "x", "event": "note",
                                                              "x": "y" * (8 << 20)})),
    "huge torn last line": lambda run: _append(run, '{"event": "run_end", "x": "' + "z" * (8 << 20)),
    "result of another run": _other_run,
    "result outside, absolute": lambda run: edit_journal(run, _tilt_file(str(REPO / "pyproject.toml"))),
    "result file a folder": lambda run: edit_journal(run, _tilt_file("results")),
    "result file with a NUL": lambda run: edit_journal(run, _tilt_file("results/a\u0000b.json")),
    "result file a number": lambda run: edit_journal(run, _tilt_file(5)),  # type: ignore[arg-type]
    "data symlink out": _swap("data:", _link("/etc/hostname")),
    "data FIFO": _swap("data:", _fifo),
    "data folder a file": lambda run: (shutil.rmtree(run / "data"), (run / "data").write_text("x")),
    "data folder symlink out": _swap("data", _link("/etc")),
    "results folder symlink out": lambda run: (shutil.move(run / "results", run.parent / "res"),
                                               (run / "results").symlink_to(run.parent / "res")),
    "run.lock FIFO": _swap("run.lock", _fifo),
    "run.lock symlink to /dev/zero": _swap("run.lock", _link("/dev/zero")),
    "journal FIFO": _swap("journal.jsonl", _fifo),
    "procedure.yaml FIFO": _swap("procedure.yaml", _fifo),
    "rig.yaml /dev/zero": _swap("rig.yaml", _link("/dev/zero")),
    "rig.yaml symlink out": _swap("rig.yaml", _link_out),
    "sensors.yaml symlink out": _swap("sensors.yaml", _link_out),
    "rig.yaml symlink loop": _swap("rig.yaml", _link("rig.yaml")),
    "result FIFO": _swap(RESULT, _fifo),
    "run.json wrong types": lambda run: (run / "run.json").write_text('{"run_id": 1, "sensor": ["0083"]}'),
    "run.json a list": lambda run: (run / "run.json").write_text("[1]"),
    "run.json NaN speed": lambda run: (run / "run.json").write_text(
        json.dumps({"run_id": run.name, "sensor": "0083", "speed": float("nan")})),
    "result a list": _replace_result("[1, 2]"),
    "result wrong types": _replace_result('{"method": "tilt", "channel": 5, "steps": "x"}'),
    "plan wrong types": lambda run: (run / "procedure.yaml").write_text("actions: 5\nprocedure: [1]\n"),
    "plan deep": lambda run: (run / "procedure.yaml").write_text(_deep(10_000)),
    "certificate JSON conformity [1]": lambda run: _certificate_json(run).write_text('{"conformity": [1]}'),
    "certificate JSON deep": lambda run: _certificate_json(run).write_text(_deep()),
    "certificate JSON FIFO": lambda run: (_certificate_json(run).unlink(), os.mkfifo(run / "certificate-x-y.json")),
    "journal result null": lambda run: edit_journal(
        run, lambda r: {**r, "result": None} if r["event"] == "analysis" else r),
    "journal analysis a list": lambda run: _append(run, '[{"event": "analysis"}]'),
}


# ------------------------------------------------------------------------------ random damage
FILES = ["journal.jsonl", "procedure.yaml", "rig.yaml", "sensors.yaml", "run.json", RESULT, "certificate", "data",
         "run.lock"]
SPLICES = [b"[", b"{", b'"', b"\xff", b"\x00", b"\n", b"*a ", b"&a ", b"NaN", b"1e999", b"-", b"[" * 200, b": ",
           b"!!python/object:os.system", b"\r", b"\t"]
VALUES = [float("nan"), float("inf"), -float("inf"), 10**400, "x" * 5000, [], {}, None, True, -1, 0, "../x.json",
          "/etc/passwd", [[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]], {"a": {"b": {"c": []}}}, 1e308, "\u0000"]


def _target_file(run: Path, which: str) -> Path:
    return _certificate_json(run) if which == "certificate" else _data_file(run) if which == "data" else run / which


def _random_damage(rng: random.Random, run: Path) -> str:
    which = rng.choice(FILES)
    path = _target_file(run, which)
    if path.is_symlink() or not path.is_file():
        return f"{which}: left as the first damage made it"
    data = bytearray(path.read_bytes())
    op = rng.choice(["flip", "truncate", "splice", "value", "value", "delete", "fifo", "symlink"])
    if op == "flip" and data:
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(len(data))] ^= rng.randint(1, 255)
    elif op == "truncate":
        del data[rng.randrange(len(data) + 1):]
    elif op == "splice":
        at = rng.randrange(len(data) + 1)
        data[at:at] = rng.choice(SPLICES) * rng.randint(1, 3)
    elif op == "value" and path.suffix in (".json", ".jsonl"):
        return f"{which}: {op} {_replace_value(rng, path)}"
    elif op == "value" and data:  # not JSON: a byte changed instead
        data[rng.randrange(len(data))] ^= 0x20
    elif op == "delete":
        path.unlink()
        return f"{which}: deleted"
    elif op in ("fifo", "symlink"):
        path.unlink()
        os.mkfifo(path) if op == "fifo" else path.symlink_to(rng.choice(["/dev/zero", "/etc/hostname", "..", path.name]))
        return f"{which}: {op}"
    path.write_bytes(bytes(data))
    return f"{which}: {op}"


def _replace_value(rng: random.Random, path: Path) -> str:
    lines = path.read_text(encoding="utf-8").splitlines() if path.suffix == ".jsonl" else [path.read_text()]
    i = rng.randrange(len(lines))
    doc = json.loads(lines[i])
    spots: list[tuple[object, object]] = []
    stack = [doc]
    while stack:
        node = stack.pop()
        items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for k, v in items:
            spots.append((node, k))
            stack.append(v)
    value = rng.choice(VALUES)
    if spots:
        node, key = rng.choice(spots)
        node[key] = value  # type: ignore[index]
    lines[i] = json.dumps(doc if spots else value)
    path.write_text("\n".join(lines) + ("\n" if path.suffix == ".jsonl" else ""), encoding="utf-8")
    return f"line {i + 1} := {str(value)[:20]!r}"


# --------------------------------------------------------------------------------------- the test
@pytest.fixture(scope="module")
def cases(tmp_path_factory) -> list[dict]:
    root = tmp_path_factory.mktemp("fuzz")
    base = make_base_run(root / "base")
    rng = random.Random(SEED)
    out = []
    named = list(FAULTS.items())
    randoms = [(f"random {i}", None) for i in range(CASES)]
    for i, (name, fault) in enumerate(named + randoms):
        run = copy_run(base, root / f"case{i:03d}")
        what = name
        if fault is not None:
            fault(run)
        else:
            what = f"{name}: " + "; ".join(_random_damage(rng, run) for _ in range(rng.randint(1, 2)))
        out.append({"id": f"{i:03d}", "what": what, "run": str(run), "out": str(run.parent.parent / "out")})
    return out


def _limit_memory() -> None:  # in the worker, before it starts: a bomb that gets through is a MemoryError
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))


def _run_worker(cases: list[dict], cases_file: Path) -> tuple[list[dict], str | None]:
    """The results of the cases up to the first that hangs, and the case and command that hung
    (None: none did)."""
    cases_file.write_text(json.dumps(cases))
    proc = subprocess.Popen([sys.executable, "-m", "tests.run_dir_driver", str(cases_file)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, preexec_fn=_limit_memory,
                            start_new_session=True)
    assert proc.stdout is not None
    results, current, deadline, buf = [], "the worker's start", time.monotonic() + 4 * HANG_S, b""
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return results, current
            ready, _, _ = select.select([proc.stdout], [], [], left)
            if not ready:
                continue
            chunk = os.read(proc.stdout.fileno(), 1 << 16)
            if not chunk:
                return results, None if proc.wait() == 0 else f"{current} (the worker died: exit {proc.returncode})"
            buf += chunk
            *lines, buf = buf.split(b"\n")
            for line in lines:
                if line.startswith(b"start "):
                    current, deadline = line.decode()[6:], time.monotonic() + HANG_S
                elif line.startswith(b"done "):
                    results.append(json.loads(line[5:]))
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, 9)
            proc.wait()


def test_crafted_run_directories_end_in_0_or_2_without_a_traceback_or_a_hang(cases, tmp_path):
    t0 = time.monotonic()
    what = {c["id"]: c["what"] for c in cases}
    results: list[dict] = []
    hangs: list[str] = []
    todo = cases
    while todo:  # after a hang, a new worker goes on with the next case, so one run reports them all
        done, hung = _run_worker(todo, tmp_path / "cases.json")
        results += done
        if hung is None:
            break
        case = hung.split()[0]
        hangs.append(f"case {hung} ({what.get(case, '?')}): no end within {HANG_S:g} s")
        todo = [c for c in todo if c["id"] > case]
    took = time.monotonic() - t0
    bad = hangs + [f"case {r['id']} ({what[r['id']]}), {r['target']}: exit {r['code']}\n{r['stderr']}"
                   for r in results if r["code"] not in (0, 2) or "Traceback" in r["stderr"]]
    assert not bad, "\n\n".join(bad)
    assert len(results) == 3 * len(cases)
    # the named faults are each refused by the certificate (a random case may well be certified)
    certified = {r["id"] for r in results if r["target"] == "certificate" and r["code"] == 0}
    wrongly = [what[c["id"]] for c in cases[:len(FAULTS)] if c["id"] in certified and c["what"] not in CERTIFIABLE]
    assert not wrongly, f"certified in spite of: {wrongly}"
    print(f"{len(cases)} cases x 3 commands in {took:.1f} s")


#: faults that leave the certificate's inputs whole: the certificate is made (exit 0), and rightly
CERTIFIABLE = {"run.lock FIFO", "run.lock symlink to /dev/zero", "certificate JSON conformity [1]",
               "certificate JSON deep", "certificate JSON FIFO"}
