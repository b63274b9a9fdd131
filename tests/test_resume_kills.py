"""A tilt run killed with SIGKILL and resumed keeps its 16 steps per position.

``fog_tilt_table.yaml`` as shipped (HJY, 16 steps in each of both positions) is killed at a moment
of its life drawn by a seeded generator (``tests/kill_runs.py``: the kill comes when the journal
reaches it), resumed, and its results compared with a clean run: 16 steps measured per position and
none rejected, one window per step label, the restore's movements before any window reopened, the
scale factor within the resumed result's U of the clean run's, the data lost to the kill at most
10 s, and the summary reporting the resume's gap. Three of the 20 moments run here (about 30 s);
``bench/bench_resume_kills.py`` runs all 20.
"""

from __future__ import annotations

import pytest

from tests.kill_runs import (
    KILL_MOMENTS,
    clean_run,
    inspect,
    resume,
    resume_and_kill,
    run_and_kill,
    tilt_results,
)

#: killed in position 1's steps, in position 1's last step (its analysis next), in position 2's steps
MOMENTS = (KILL_MOMENTS[2], KILL_MOMENTS[9], KILL_MOMENTS[15])


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    return tilt_results(clean_run(tmp_path_factory.mktemp("clean")))


@pytest.mark.parametrize("offset", MOMENTS)
def test_a_killed_tilt_run_resumes_to_16_steps_per_position(tmp_path, clean, offset):
    killed = run_and_kill(tmp_path / "runs", offset, speed=100)
    res = resume(killed.run_dir)
    assert res.returncode == 0, res.stderr[-3000:]
    got = inspect(killed, clean)
    assert got.problems() == [], got
    gap_line = next(line for line in got.summary if "after the process stopped at" in line)
    assert "a gap of" in gap_line and "each of HJX, HJY, HJZ, HNX, HNY, HNZ" in gap_line
    assert any("1 where the run was resumed" in line for line in got.summary)


def test_a_resumed_run_mounts_the_simulated_sensor_as_the_operator_had_it(tmp_path):
    """HJX along the tilt axis: the resumed process's simulated rig starts with its default mount (Y),
    and measured no HJX step until the restore declared the set-up of the last prompt again."""
    from rig.engine.journal import read_journal

    killed = run_and_kill(tmp_path / "runs", KILL_MOMENTS[3], speed=100, axis="HJX")
    res = resume(killed.run_dir)
    assert res.returncode == 0, res.stderr[-3000:]
    assert {p: (r["n_steps"], r["n_rejected"]) for p, r in tilt_results(killed.run_dir, "HJX").items()} == {
        1: (16, 0), 2: (16, 0)}
    restore = next(e for e in read_journal(killed.run_dir) if e.event == "restore")
    assert restore.mount["axis"] == "HJX" and restore.mount["position"] == 1


def test_a_resume_killed_in_turn_resumes_to_16_steps_per_position(tmp_path):
    """Killed in position 1's steps, and the resume killed as it starts the step it runs again (its
    restore done, its window reopened and the lead-in recorded): the second resume keeps the lead-in
    that reached the disk, a window without a step, and the restore's settling lies outside it (the
    last 80 ms of the restore's movement at the window's edge were a rejected step)."""
    killed = run_and_kill(tmp_path / "runs", KILL_MOMENTS[7], speed=100)
    resume_and_kill(killed.run_dir, "table.step", speed=100)
    res = resume(killed.run_dir)
    assert res.returncode == 0, res.stderr[-3000:]
    assert {p: (r["n_steps"], r["n_rejected"]) for p, r in tilt_results(killed.run_dir).items()} == {
        1: (16, 0), 2: (16, 0)}
    assert "resumes: 2" in res.stderr
