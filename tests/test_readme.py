"""Every command of README.md's ```sh blocks runs as written, on the simulated rig, in README order.

Commands run through bash (globs as a user's shell expands them) in a scratch folder that links the
repository's ``procedures/``, ``config/`` and ``examples/`` and starts with an empty ``runs/``. Each
must exit 0. In a block whose commands start with ``$ ``, the other lines are the output shown and are
not run. The only changes made to a command are those of the tables below, each with its reason; a
line this test does not know (another program, a placeholder it cannot fill) fails with its README
line rather than being skipped. A ``rig run`` that the substitutions make the same run as one before
it (the same procedure and options, the last ``--set`` of a parameter winning) is not run twice.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from rig.config import REPO_ROOT

README = REPO_ROOT / "README.md"
BIN = Path(sys.executable).parent

# (pattern, replacement, why): applied in order to every `rig` command
SUBSTITUTIONS: list[tuple[str, str, str]] = [
    (r"--speed \d+(\.\d+)?", "", "a capped speed only makes the test wait: run uncapped"),
    (r"--rig config/rig\.yaml", "--sim", "the real rig is not here: its commands run on the simulated rig"),
    (r"(rig run procedures/self_noise\.yaml .*)--set duration=2h", r"\1--set duration=10min", "shorter record"),
    (r"(rig run procedures/heat_soak\.yaml .*)$", r"\1 --set soak=5min", "shorter soak"),
    (r"(rig run procedures/temperature_sweep\.yaml .*)$", r"\1 --set noise=5min", "shorter records"),
    (r"(rig run procedures/certificate_campaign\.yaml .*)$", r"\1 --set earth=10min --set noise=5min",
     "shorter records"),
    (r"^(rig run \S+)(?!.*--(sim|rig)\b)", r"\1 --sim", "a real-rig example: on the simulated rig here"),
    (r"^(rig run (?!.*--(yes|answers)\b).*)$", r"\1 --yes", "nobody at a terminal answers its prompts"),
    (r"(rig run procedures/campaign\.yaml .*?)( --set earth=\S+)?$",
     r"\1 --set earth=10min --set noise=5min --set tilt_steps=3 --set accel_steps=3 --set temperatures=20degC"
     r" --set soak=5min --set sweep_noise=5min --set faces=5min", "the whole campaign, shortened to a minute of CPU"),
]

# `runs/<id>` (and a bare `<id>` after `rig show`/`rig resume`): the newest run of the procedure the
# command needs, run first (shortened) if there is none yet
NEEDS: list[tuple[str, str | None]] = [
    (r"^rig analyze tilt ", "fog_tilt_table"),
    (r"^rig analyze step ", "accel_step_table"),
    (r"^rig analyze (earth-rotation|gravity) ", "earth_reference"),
    (r"^rig analyze (allan|psd) ", "self_noise"),
    (r"^rig analyze (gravity|earth)-multiposition ", "multiposition"),
    (r"^rig (resume|show) ", None),  # any run: the newest
]
PREPARE = {
    "fog_tilt_table": ["--yes"],
    "accel_step_table": ["--yes", "--set", "steps=4"],
    "earth_reference": ["--yes", "--set", "duration=20min"],
    "self_noise": ["--set", "duration=10min"],
    "multiposition": ["--yes", "--set", "duration=5min"],
}

# a run id written out in the README (from an example's output) stands for the newest run of its procedure
RUN_ID = re.compile(r"runs/\d{8}T\d{6}Z-(?P<proc>[a-z_]+)-(?P<sensor>\d{4})")

SKIP = [  # (prefix, why): each says why it cannot run here
    ("make ", "make demo/make test set up the machine and run this whole suite"),
    ("rig tui", "the TUI serves a terminal until closed"),
    ("rig sim-mount ", "it needs the control channel of a rig sim that is serving; tests/test_sim_operator.py runs it"
     " against one, with the README's output lines"),
    (".venv/bin/python bench/", "benchmarks take minutes and are run by make bench"),
    ("rig batch examples/campaign-batch.yaml", "three whole campaigns (minutes of CPU each); the campaign itself runs"
     " above and in tests/test_campaign_procedures.py, and the batch file's format in tests/test_cli_batch.py"),
]
SIM_TIMEOUT_S = 30.0  # `rig sim` serves forever: started, checked to print its URLs, stopped


@dataclass
class Command:
    line: int
    text: str

    def where(self) -> str:
        return f"README.md:{self.line}: {self.text}"


def _strip_comment(text: str) -> str:
    quote = None
    for i, ch in enumerate(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or text[i - 1].isspace()):
            return text[:i].rstrip()
    return text.rstrip()


def readme_commands(text: str) -> list[Command]:
    """The commands of every ```sh block, with their README line numbers."""
    out: list[Command] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() != "```sh":
            i += 1
            continue
        start = i + 1
        end = next(j for j in range(start, len(lines)) if lines[j].strip() == "```")
        block = lines[start:end]
        prompt_style = any(b.startswith("$ ") for b in block)
        for n, raw in enumerate(block, start=start + 1):
            if prompt_style and not raw.startswith("$ "):
                continue  # output shown in the README
            cmd = _strip_comment(raw[2:] if prompt_style else raw)
            if cmd:
                out.append(Command(n, cmd))
        i = end + 1
    return out


def _newest(runs: Path, procedure: str | None, axis: str | None = None) -> Path | None:
    found = sorted(p for p in runs.glob(f"*-{procedure}-*" if procedure else "*") if (p / "run.json").is_file())
    if axis is not None:  # a tilt or step analysis of one channel needs a run of that axis
        def covers(p: Path) -> bool:
            params = json.loads((p / "run.json").read_text()).get("parameters", {})
            axes = params.get("axes", params.get("axis"))
            return axes is None or axis == axes or (isinstance(axes, list) and axis in axes)

        found = [p for p in found if covers(p)]
    return found[-1] if found else None


class Session:
    """A scratch folder like a fresh clone's working directory, where README commands run in order."""

    def __init__(self, root: Path) -> None:
        self.root = root
        for name in ("procedures", "config", "examples"):
            (root / name).symlink_to(REPO_ROOT / name)
        self.env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}

    def sh(self, cmd: str, where: str, timeout: float = 600.0) -> subprocess.CompletedProcess[str]:
        proc = subprocess.run(["bash", "-c", cmd], cwd=self.root, env=self.env, capture_output=True, text=True,
                              timeout=timeout, stdin=subprocess.DEVNULL)
        if proc.returncode != 0:
            tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-15:])
            pytest.fail(f"{where}\n  ran: {cmd}\n  exit {proc.returncode}:\n{tail}", pytrace=False)
        return proc

    def run_of(self, procedure: str | None, where: str, axis: str | None = None) -> Path:
        runs = self.root / "runs"
        found = _newest(runs, procedure, axis)
        if found is None:
            if procedure is None:
                pytest.fail(f"{where}\n  needs a run, and no README command before it made one", pytrace=False)
            param = "axes" if procedure == "accel_step_table" else "axis"  # it takes HNX and HNZ at once
            extra = " ".join(PREPARE[procedure]) + (f" --set {param}={axis}" if axis else "")
            self.sh(f"rig run procedures/{procedure}.yaml --sim --sensor 0083 {extra}", f"{where} (its run)")
            found = _newest(runs, procedure, axis)
        assert found is not None
        return found

    def fill(self, c: Command) -> str:
        cmd = c.text
        for pattern, replacement, _why in SUBSTITUTIONS:
            cmd = re.sub(pattern, replacement, cmd)
        cmd = RUN_ID.sub(lambda m: str(self.run_of(m["proc"], c.where()).relative_to(self.root)), cmd)
        if "<id>" in cmd:
            need = next((proc for pat, proc in NEEDS if re.search(pat, cmd)), "?")
            if need == "?":
                pytest.fail(f"{c.where()}\n  has <id> and this test does not know which run it needs: "
                            "add the command to NEEDS in tests/test_readme.py", pytrace=False)
            channel = re.search(r"--channel (\w+)", cmd)
            axis = channel[1] if channel and need in ("fog_tilt_table", "accel_step_table") else None
            run = self.run_of(need, c.where(), axis)
            cmd = cmd.replace("runs/<id>", str(run.relative_to(self.root))).replace("<id>", run.name)
        if leftover := re.findall(r"<[a-z_-]+>", cmd):
            pytest.fail(f"{c.where()}\n  placeholder {leftover[0]} that this test cannot fill: add it to "
                        "tests/test_readme.py", pytrace=False)
        return re.sub(r"\s+", " ", cmd).strip()

    def sim(self, cmd: str, where: str) -> None:
        proc = subprocess.Popen(["bash", "-c", f"exec {cmd}"], cwd=self.root, env=self.env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            first = proc.stdout.readline() if proc.stdout else ""  # the URLs, once every simulator listens
        finally:
            proc.terminate()
            try:
                _, err = proc.communicate(timeout=SIM_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
        if not first.startswith('{"imu": "socket://'):
            pytest.fail(f"{where}\n  did not print its URLs: {first!r}\n{err[-2000:]}", pytrace=False)


def test_readme_commands_are_found():
    commands = readme_commands(README.read_text(encoding="utf-8"))
    texts = [c.text for c in commands]
    assert any(t.startswith("rig validate ") for t in texts) and any(t.startswith("rig batch ") for t in texts)
    assert all(not t.startswith("$") and "#" not in t.split('"')[0] for t in texts)


def test_readme_substitutions_are_applied_as_documented(tmp_path):
    s = Session(tmp_path)
    filled = s.fill(Command(1, "rig run procedures/self_noise.yaml --sim --sensor 0083 --speed 500 --set duration=2h"))
    assert filled == "rig run procedures/self_noise.yaml --sim --sensor 0083 --set duration=10min --yes"
    with pytest.raises(pytest.fail.Exception, match="does not know which run it needs"):
        s.fill(Command(7, "rig campaign report runs/<id>"))
    with pytest.raises(pytest.fail.Exception, match="placeholder <campaign>"):
        s.fill(Command(8, "rig campaign show <campaign>"))


def same_run(cmd: str) -> tuple[str, ...] | None:
    """What a ``rig run`` command runs: its words with every ``--set`` but a parameter's last, and the
    default ``--runs-dir runs``, left out (None for other commands)."""
    words = shlex.split(cmd)
    if words[:2] != ["rig", "run"]:
        return None
    sets: dict[str, str] = {}
    rest: list[str] = []
    i = 0
    while i < len(words):
        if words[i] == "--set" and i + 1 < len(words):
            name, _, value = words[i + 1].partition("=")
            sets.pop(name, None)
            sets[name] = value
            i += 2
        elif words[i:i + 2] == ["--runs-dir", "runs"]:
            i += 2
        else:
            rest.append(words[i])
            i += 1
    return (*sorted(rest[2:]), *(f"{k}={v}" for k, v in sorted(sets.items())))


def test_a_run_made_the_same_by_the_substitutions_is_recognised():
    a = same_run("rig run procedures/campaign.yaml --sim --sensor 0083 --yes --runs-dir runs --set earth=10min")
    b = same_run("rig run procedures/campaign.yaml --sensor 0083 --sim --set earth=59h --yes --set earth=10min")
    assert a == b is not None
    assert same_run("rig run procedures/campaign.yaml --sim --sensor 0083 --yes --set earth=59h") != a
    assert same_run("rig run procedures/campaign.yaml --sim --sensor 0110 --yes --set earth=10min") != a
    assert same_run("rig runs --sensor 0083") is None


@pytest.mark.campaign
@pytest.mark.real_time
def test_every_readme_command_runs(tmp_path):
    session = Session(tmp_path)
    commands = readme_commands(README.read_text(encoding="utf-8"))
    assert commands, "no ```sh block in README.md"
    ran: set[tuple[str, ...]] = set()
    for c in commands:
        reason = next((why for prefix, why in SKIP if c.text.startswith(prefix)), None)
        if reason is not None:
            continue  # listed in SKIP, with the reason
        if not c.text.startswith("rig "):
            pytest.fail(f"{c.where()}\n  is not a command this test knows: make it a `rig` command, or add it "
                        "to SKIP in tests/test_readme.py with the reason", pytrace=False)
        cmd = session.fill(c)
        if (run := same_run(cmd)) is not None:
            if run in ran:
                continue  # the same run as an earlier command once the substitutions are made
            ran.add(run)
        if cmd.startswith("rig sim"):
            session.sim(cmd, c.where())
        else:
            session.sh(cmd, c.where())
