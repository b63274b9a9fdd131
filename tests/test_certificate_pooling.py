"""Combining the positions of one axis as the paper does (section 2.1/2.2): all steps of both
positions form one set; the Type B lines, common to both, are not averaged down."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.calibration_step import step_scale_factor
from analysis.io import Piece
from rig.certificate.pooled import combine_steps

try:
    from tests import calib_synth as cs
except ImportError:  # tests/ on sys.path instead of the repository root
    import calib_synth as cs  # type: ignore[no-redef]


def _position(seed: int, sf: float):
    mv = cs.plan_moves(18, np.random.default_rng(seed), move_s=(0.5, 1.0), dwell_s=(4.0, 10.0))
    counts = cs.step_counts(mv, 100.0, sf=sf, seed=seed)
    piece = Piece(channel="HNZ", start=cs.T0, sampling_rate=100.0, data=np.asarray(counts, float))
    return step_scale_factor([piece], with_figure=False)


def test_both_step_table_positions_pool_into_one_set_of_steps():
    # position 2 reads 1 % high (a misaligned mounting): pooling averages it out, as in the paper
    p1, p2 = _position(11, 413_184.0), _position(12, 413_184.0 * 1.01)
    # given in the other order: shown in position order (the labels come from the plan's mounts)
    m = combine_steps("HNZ", [("r/results/b.json", "pos2", p2), ("r/results/a.json", "pos1", p1)])
    values = [s.scale_factor for r in (p1, p2) for s in r.steps if s.accepted]
    assert m.method == "step table"
    assert m.n == p1.n_steps + p2.n_steps == len(values)
    assert m.scale_factor == pytest.approx(float(np.mean(values)), rel=1e-12)
    assert m.std == pytest.approx(float(np.std(values, ddof=1)))
    assert [p.label for p in m.positions] == ["pos1", "pos2"]
    lines = {c.name: c for c in m.budget.components}
    a = next(c for c in m.budget.components if c.type == "A")
    assert a.standard_uncertainty == pytest.approx(np.std(values, ddof=1) / math.sqrt(len(values)))
    # the gauge is the same for both positions: its relative share stays that of one position
    gauge = next(n for n in lines if "height" in n or "gauge" in n)
    one = next(c for c in p1.uncertainty.components if c.name == gauge)
    assert lines[gauge].relative == pytest.approx(one.relative, rel=1e-6)
    assert m.budget.expanded == pytest.approx(2.0 * m.budget.combined)
    assert "difference between the positions" in m.notes[0]


def test_a_list_parameter_left_at_its_default_is_no_deviation(tmp_path):
    """The demo's certificate named 'temperatures' a deviation: the plan records a list as '20 degC,25 degC',
    the procedure file's default was compared as "['20 degC', '25 degC']"."""
    from rig.certificate.deviations import _as_text, _defaults, _same

    proc = tmp_path / "p.yaml"
    proc.write_text("procedure: p\nparameters:\n  temperatures: {type: 'list[temperature]', default: [20 degC, 25 degC]}\n"
                    "  soak: {type: duration, default: 1 h}\nsteps: []\n")
    defaults = _defaults(str(proc), tmp_path)
    assert _same(defaults["temperatures"], _as_text("20 degC,25 degC"))
    assert _same(defaults["temperatures"], _as_text(["20 degC", "25 degC"]))
    assert not _same(defaults["temperatures"], "20 degC,30 degC") and not _same(defaults["soak"], "30 min")
    # a float parameter the plan records as 0.0 against the file's default 0 (multiposition.yaml's heading)
    assert _same("0", "0.0") and not _same("0", "0.5")


def test_two_results_of_the_same_data_are_refused_not_pooled():
    """Two step-table runs of one simulated seed, positions=1 and positions=2, gave the same steps;
    pooled, their U shrank from 21558 to 16949 and MARGINAL became PASS."""
    from rig.certificate.runs import CertificateInputError

    p1 = _position(11, 413_184.0)
    twin = p1.model_copy(deep=True)
    with pytest.raises(CertificateInputError, match=r"HNZ: .*pos1.json and .*pos2.json hold the same 18 step values"):
        combine_steps("HNZ", [("a/results/step-HNZ-step_HNZ_pos1.json", "pos1", p1),
                              ("b/results/step-HNZ-step_HNZ_pos2.json", "pos2", twin)])
    # one step measured differently is another recording: pooled as before
    twin.steps[0].scale_factor = (twin.steps[0].scale_factor or 0.0) * (1 + 1e-9)
    assert combine_steps("HNZ", [("a/p_pos1.json", "pos1", p1), ("b/p_pos2.json", "pos2", twin)]).n == 2 * p1.n_steps


def test_two_streams_of_the_same_data_are_refused_not_pooled():
    from analysis.results import SectionScaleFactor
    from rig.certificate.pooled import combine_sections
    from rig.certificate.runs import CertificateInputError

    s = SectionScaleFactor(scale_factor=2.0, std=0.1, n_sections=3, reference=1.0, reference_unit="m/s**2",
                           values=[1.9, 2.0, 2.1], uncertainty=None, indicative="no bias limits")
    with pytest.raises(CertificateInputError, match="same 3 section values"):
        combine_sections("gravity", "HNZ", [("a/g1.json", s), ("b/g2.json", s.model_copy())], "counts/(m/s**2)")


def test_a_value_other_than_the_reference_methods_is_a_deviation(tmp_path):
    """The demo's certificate said "Deviations: none" for 6 h earth streams against the paper's 59 h."""
    from rig.certificate.deviations import procedure_run

    proc = tmp_path / "p.yaml"
    proc.write_text("procedure: p\nparameters:\n  earth: {type: duration, default: 6 h, reference: 59 h}\n"
                    "  steps: {type: int, default: 16}\nsteps: []\n")
    run = _written_run(tmp_path / "r", str(proc), {"earth": "6 h", "steps": "16"})
    assert procedure_run(run, tmp_path, "completed").deviations == ["earth = 6 h (reference method: 59 h)"]
    run = _written_run(tmp_path / "r2", str(proc), {"earth": "59 h", "steps": "4"})
    assert procedure_run(run, tmp_path, "completed").deviations == ["earth = 59 h (default 6 h)", "steps = 4 (default 16)"]


def _written_run(path, procedure_file: str, parameters: dict[str, str]):
    """A run directory with its run.json and plan, as the engine writes them."""
    from rig.procedure.plan import Plan
    from rig.run_dir import RunDir

    run = RunDir(path)
    run.create()
    run.write_plan(Plan(procedure="p", title="t", source=procedure_file, rig="r", parameters=parameters, actions=[]))
    run.write_meta(run_id=path.name, sensor="0083", speed=None, rig_file="", procedure_file=procedure_file,
                   parameters=parameters, seed=0)
    return run
