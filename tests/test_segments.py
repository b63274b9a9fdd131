"""One segment selection: the merging rule at window boundaries, and the engine's analysis step and
``rig analyze RUN_DIR`` choosing the same samples for the same segments."""

from __future__ import annotations

import json

import numpy as np
import obspy
import pytest

from analysis.io import AnalysisInputError, Piece, Segment
from analysis.selection import merge_windows, select_pieces
from rig.cli import main
from rig.config import load_sensors
from rig.engine.method_call import run_method
from rig.methods.registry import METHODS
from rig.procedure.plan import AnalyzeArgs
from rig.run_segments import load_segments

FS = 100.0
T0 = 1_700_000_000.0
SCALE = 2.0e5


def _piece(n: int = 1000) -> list[Piece]:
    return [Piece(channel="HJX", start=T0, sampling_rate=FS, data=np.arange(n, dtype=np.float64))]


def _segs(*windows: tuple[float, float]) -> list[Segment]:
    return [Segment(label=f"noise/{i}", start=T0 + a, end=T0 + b) for i, (a, b) in enumerate(windows)]


def test_touching_windows_are_one_piece_and_a_sample_apart_are_two():
    touching = select_pieces(_piece(), _segs((1.0, 2.0), (2.0, 3.0)), "noise/*")
    assert [len(p.data) for p in touching] == [200]
    assert touching[0].data[0] == 100 and touching[0].data[-1] == 299
    apart = select_pieces(_piece(), _segs((1.0, 2.0), (2.01, 3.0)), "noise/*")
    assert [len(p.data) for p in apart] == [100, 99]  # sample 200 lies between the two windows
    assert apart[1].data[0] == 201


def test_overlapping_and_nested_windows_keep_every_sample_once():
    segs = _segs((1.0, 2.5), (2.0, 3.0), (1.2, 1.3))  # overlap, and one inside the first
    assert merge_windows(segs) == [(T0 + 1.0, T0 + 3.0)]
    (piece,) = select_pieces(_piece(), segs, "noise/*")
    np.testing.assert_array_equal(piece.data, np.arange(100, 300))


def test_no_matching_segment_is_refused_not_all_data():
    with pytest.raises(AnalysisInputError, match="no segment matches 'tilt/\\*'"):
        select_pieces(_piece(), _segs((1.0, 2.0)), "tilt/*")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run directory of 3000 s of HJX noise with overlapping, touching and disjoint noise segments."""
    root = tmp_path_factory.mktemp("run")
    rng = np.random.default_rng(5)
    data = np.round(rng.standard_normal(300_000) * 30.0 + 50.0).astype(np.int32)
    tr = obspy.Trace(data=data, header={"network": "XX", "station": "I0083", "location": "00", "channel": "HJX",
                                        "sampling_rate": FS, "starttime": obspy.UTCDateTime(T0)})
    sds = root / "data" / "2023" / "XX" / "I0083" / "HJX.D"
    sds.mkdir(parents=True)
    tr.write(str(sds / "XX.I0083.00.HJX.D.2023.318"), format="MSEED", encoding="STEIM2")
    lines = []
    for label, a, b in (("noise/a", 100, 700), ("noise/a/more", 400, 1000), ("noise/b", 1000, 1300),
                        ("noise/c", 2000, 2600), ("step/HNZ/pos1", 1500, 1900)):
        lines.append({"ts": T0 + a, "event": "segment_start", "label": label})
        lines.append({"ts": T0 + b, "event": "segment_end", "label": label})
    lines.sort(key=lambda e: e["ts"])
    (root / "journal.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines))
    return root


def test_engine_and_rig_analyze_choose_the_same_samples(run_dir, capsys):
    inventory = load_sensors()
    args = AnalyzeArgs(method="allan", channel="HJX", segments="noise/*", pool=True)
    engine, _ = run_method(METHODS["allan"], args, run_dir, None, inventory, inventory.get("0083"), load_segments(run_dir))
    allan = engine.results["HJX"].allan
    # [100, 1300) s merged from three segments, and [2000, 2600) s apart: every sample once
    assert (allan.n_samples, allan.n_pieces) == (180_000, 2)
    capsys.readouterr()
    scale = inventory.scale_factor(inventory.get("0083"), "HJX")
    assert main(["analyze", "allan", str(run_dir), "--channel", "HJX", "--segment", "noise/*", "--pool",
                 "--scale", repr(scale), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["taus"] == allan.taus and cli["adev"] == allan.adev  # to the last digit


def test_the_default_pattern_is_the_first_that_matches_the_run():
    def choose_pattern(segments, explicit, method, channel=None):
        return METHODS[method].choose_pattern(segments, explicit, channel)

    earth_only = [Segment(label="earth/pos1", start=T0, end=T0 + 10)]
    both = [*earth_only, Segment(label="gravity/up", start=T0 + 20, end=T0 + 30)]
    assert choose_pattern(earth_only, None, "gravity", "HNZ") == "earth/*"
    assert choose_pattern(both, None, "gravity", "HNZ") == "gravity/*"
    assert choose_pattern(both, "earth/pos1", "gravity", "HNZ") == "earth/pos1"
    assert choose_pattern(both, None, "tilt", "HJX") == "tilt/HJX/*"  # nothing matches: the first, refused later
    assert choose_pattern(both, None, "allan") == "noise/ambient"  # the first of ambient, baseline, noise/*


def test_the_one_recording_analyses_take_the_ambient_recording_first():
    def choose_pattern(segments, explicit, method):
        return METHODS[method].choose_pattern(segments, explicit)

    def segs(*labels):
        return [Segment(label=lab, start=T0 + 100 * i, end=T0 + 100 * i + 50) for i, lab in enumerate(labels)]

    campaign = segs("noise/ambient", "noise/baseline", *(f"noise/{t}C" for t in range(20, 55, 5)))
    for method in ("allan", "psd", "ord"):
        assert choose_pattern(campaign, None, method) == "noise/ambient"
        assert choose_pattern(segs("noise/baseline", "noise/35C"), None, method) == "noise/baseline"
    assert choose_pattern(campaign, None, "temperature") == "noise/*"  # that one compares them


def test_recordings_of_different_labels_are_analysed_apart_unless_pooled():
    from analysis.selection import split_recordings

    resumed = [Segment(label="noise/30C", start=T0, end=T0 + 50), Segment(label="noise/20C", start=T0 + 60, end=T0 + 90),
               Segment(label="noise/30C", start=T0 + 50, end=T0 + 55)]
    groups = split_recordings(resumed, "noise/*", METHODS["allan"].one_recording)
    # one label is one recording, also where a resume split it in two
    assert [(lab, len(s)) for lab, s in groups] == [("noise/30C", 2), ("noise/20C", 1)]
    assert [(lab, len(s)) for lab, s in split_recordings(resumed, "noise/*", METHODS["allan"].one_recording, pool=True)] == [("noise/*", 3)]
    assert [lab for lab, _ in split_recordings(resumed, "noise/*", METHODS["temperature"].one_recording)] == ["noise/*"]
    assert [lab for lab, _ in split_recordings(resumed, "noise/20C", METHODS["psd"].one_recording)] == ["noise/20C"]


def test_the_engines_noise_step_analyses_each_recording_apart_by_default(run_dir):
    inventory = load_sensors()
    args = AnalyzeArgs(method="allan", channel="HJX")
    res, _ = run_method(METHODS["allan"], args, run_dir, None, inventory, inventory.get("0083"), load_segments(run_dir))
    assert res.results == {} and list(res.recordings) == ["noise/a", "noise/a/more", "noise/b", "noise/c"]
    assert res.recordings["noise/b"]["HJX"].allan.n_samples == 30_000  # its own 300 s, nothing pooled
    assert "each analysed apart" in res.selection
