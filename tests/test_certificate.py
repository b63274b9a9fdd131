"""Calibration certificates: a short campaign on the simulated rig ends in a certificate;
its PDF, JSON and StationXML agree, ObsPy can use the StationXML, numbers are never reused."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from obspy import UTCDateTime, read, read_inventory
from pypdf import PdfReader

from analysis.calibration_earth import EARTH_RATE
from rig.certificate.compose import Issue, compose
from rig.certificate.limits import default_limits_path, load_limits, verdict
from rig.certificate.model import Certificate
from rig.cli import main
from rig.cli_certificate import issue_certificate
from rig.config import DEFAULT_SENSORS, load_sensors
from rig.engine.events import Analysis
from rig.engine.journal import read_journal
from rig.history import History, HistoryEntry

LIMITS = default_limits_path("IMU50")


pytestmark = [pytest.mark.campaign, pytest.mark.xdist_group("certificate_campaign")]


@pytest.fixture(scope="module")
def campaign(certificate_campaign) -> Path:
    """procedures/certificate_campaign.yaml, shortened, on the simulated rig; it ends in a certificate."""
    return certificate_campaign.run_dir


@pytest.fixture(scope="module")
def issued(campaign, tmp_path_factory) -> tuple[Certificate, dict[str, Path]]:
    cert, paths = issue_certificate([campaign], out_dir=tmp_path_factory.mktemp("issued"))
    return cert, paths


def _segment(run: Path, label: str) -> tuple[float, float]:
    ev = {e.event: e.ts for e in read_journal(run) if getattr(e, "label", None) == label
          and e.event in ("segment_start", "segment_end")}
    return ev["segment_start"], ev["segment_end"]


def test_the_engine_step_makes_a_certificate(campaign):
    ev = [e for e in read_journal(campaign) if isinstance(e, Analysis) and e.method == "certificate"]
    assert len(ev) == 1 and ev[0].status == "ok", ev
    files = ev[0].result["files"]
    for kind in ("pdf", "json", "xml"):
        assert (campaign / files[kind]).stat().st_size > 1000
    cert = Certificate.model_validate_json((campaign / files["json"]).read_text())
    assert cert.number == ev[0].result["number"]
    # the run is still running at its last step (run_end comes after it): the run's own, not provisional
    assert cert.provisional is None and cert.procedures[0].status == "running its last step (this certificate)"
    # the archive's files only: the recorder's tail file is there while the run records, gone after
    assert cert.data_files and not [f.path for f in cert.data_files if Path(f.path).name.startswith(".")]


def test_pdf_text_has_serial_number_on_every_page_results_and_verdicts(issued):
    cert, paths = issued
    pages = [p.extract_text() for p in PdfReader(paths["pdf"]).pages]
    assert len(pages) >= 3
    for i, text in enumerate(pages, 1):
        assert cert.number in text, f"page {i} lacks the certificate number"
        assert f"page {i} of {len(pages)}" in text
    text = "\n".join(pages)
    assert "0083" in text
    for a in cert.results:
        for m in (a.primary, a.secondary):
            if m is not None:
                assert m.result in text, m.result  # scale factor ± U as rounded
    assert cert.conformity
    for c in cert.conformity:
        assert c.verdict.upper() in text
    assert f"End of certificate {cert.number}" in pages[-1]
    assert "relate only to the item calibrated" in text
    assert cert.decision_rule.split()[0] in text


def test_both_tilt_positions_are_pooled(issued, campaign):
    cert, _ = issued
    hjz = next(a for a in cert.results if a.channel == "HJZ")
    assert hjz.primary.method == "tilt table"
    per_step = []
    for pos in ("pos1", "pos2"):
        r = json.loads((campaign / f"results/tilt-HJZ-tilt_HJZ_{pos}.json").read_text())
        per_step += [s["scale_factor"] for s in r["steps"] if s["accepted"]]
    assert len(hjz.primary.positions) == 2 and hjz.primary.n == len(per_step) >= 8
    assert hjz.primary.scale_factor == pytest.approx(float(np.mean(per_step)), rel=1e-12)
    type_a = next(c for c in hjz.primary.budget.components if c.type == "A")
    assert type_a.standard_uncertainty == pytest.approx(np.std(per_step, ddof=1) / math.sqrt(len(per_step)))
    # the earth rotation is the second method of the vertical gyro, the difference in units of U
    assert hjz.secondary is not None and hjz.secondary.method.startswith("earth rotation")
    assert hjz.difference_en == pytest.approx(
        (hjz.primary.scale_factor - hjz.secondary.scale_factor)
        / math.hypot(hjz.primary.expanded_uncertainty, hjz.secondary.expanded_uncertainty))
    # the simulated unit's truth (config/sensors.yaml) lies within 3 standard uncertainties (U is 2 u, so
    # the truth falls outside U in about 5 % of runs of the simulator; outside 3 u in about 0.3 %)
    inventory = load_sensors(DEFAULT_SENSORS)
    truth = inventory.scale_factor(inventory.get("0083"), "HJZ")
    assert abs(hjz.primary.scale_factor - truth) < 3 * hjz.primary.budget.combined


def test_stationxml_round_trips_and_equals_the_json(issued):
    cert, paths = issued
    inv = read_inventory(str(paths["xml"]))
    js = Certificate.model_validate_json(paths["json"].read_text())
    assert js == cert
    got = {ch.code: ch for net in inv for sta in net for ch in sta}
    assert {a.channel for a in js.results} >= {"HJZ", "HNZ"}
    assert list(got) == js.item.channels == [m.channel for m in js.channel_metadata]  # every connected one
    for a in js.results:
        sens = got[a.channel].response.instrument_sensitivity
        assert sens.value == a.primary.scale_factor
        assert sens.input_units == ("rad/s" if a.channel.startswith("HJ") else "m/s**2")
        assert sens.output_units == "count"


def test_remove_sensitivity_gives_the_vertical_earth_rate(issued, campaign):
    cert, paths = issued
    inv = read_inventory(str(paths["xml"]))
    t0, t1 = _segment(campaign, "earth/stream1")
    st = read(str(next((campaign / "data").rglob("*.HJZ.D.*")))).merge()
    st.trim(UTCDateTime(t0), UTCDateTime(t1))
    assert st[0].stats.npts > 60_000
    st.remove_sensitivity(inv)
    expected = EARTH_RATE * math.sin(math.radians(cert.laboratory.latitude_deg))
    assert float(np.mean(st[0].data)) == pytest.approx(expected, rel=0.005)


def test_obspy_ppsd_runs_with_the_stationxml(issued, campaign):
    from obspy.signal import PPSD

    _, paths = issued
    inv = read_inventory(str(paths["xml"]))
    t0, t1 = _segment(campaign, "earth/stream1")
    st = read(str(next((campaign / "data").rglob("*.HNZ.D.*")))).merge().trim(UTCDateTime(t0), UTCDateTime(t1))
    ppsd = PPSD(st[0].stats, metadata=inv, ppsd_length=300.0)
    assert ppsd.add(st)
    assert len(ppsd.times_processed) >= 2


def test_same_inputs_give_the_same_content_but_a_new_number(campaign, issued, tmp_path):
    first, _ = issued
    second, paths = issue_certificate([campaign], out_dir=tmp_path)
    assert second.number != first.number
    a = first.model_dump(exclude={"number"})
    b = second.model_dump(exclude={"number"})
    a["dates"].pop("issued")
    b["dates"].pop("issued")
    assert a == b
    assert json.loads(paths["json"].read_text())["number"] == second.number


def test_numbers_are_unique_and_increasing(tmp_path):
    h = History(tmp_path / "index.sqlite")
    numbers = [h.next_number("0083") for _ in range(5)]
    assert len(set(numbers)) == 5
    assert [int(n.rsplit("-", 1)[1]) for n in numbers] == sorted(int(n.rsplit("-", 1)[1]) for n in numbers)
    # a second handle on the same index continues the count
    assert int(History(tmp_path / "index.sqlite").next_number("0024").rsplit("-", 1)[1]) == \
        int(numbers[-1].rsplit("-", 1)[1]) + 1


def test_previous_calibration_and_drift_from_the_history(campaign, tmp_path):
    index = tmp_path / "index.sqlite"
    h = History(index)
    h.record([HistoryEntry(certificate="SXC-2025-000042", serial="0083", channel="HJZ", method="tilt table",
                           scale_factor=200000.0, expanded_uncertainty=300.0, unit="counts/(rad/s)",
                           calibration_start="2025-12-01T00:00:00+00:00", calibration_end="2025-12-02T00:00:00+00:00",
                           issued="2025-12-03", runs=["old"])])
    cert, _ = issue_certificate([campaign], out_dir=tmp_path / "out", index=index)
    prev = next(p for p in cert.previous if p.channel == "HJZ")
    hjz = next(a for a in cert.results if a.channel == "HJZ")
    assert prev.certificate == "SXC-2025-000042"
    assert prev.drift == pytest.approx(hjz.primary.scale_factor - 200000.0)
    assert prev.drift_per_year is not None and prev.drift_per_year == pytest.approx(prev.drift, rel=0.1)
    assert "SXC-2025-000042" in "\n".join(p.extract_text() for p in PdfReader(_pdf(tmp_path / "out")).pages)


def _pdf(folder: Path) -> Path:
    return next(folder.glob("*.pdf"))


def test_rig_history_lists_the_calibrations(issued, campaign, capsys):
    cert, _ = issued
    assert main(["history", "0083", "--runs-dir", str(campaign.parent), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    rows = obj["calibrations"]
    # the run store's per-run results are listed too, certified or not
    assert {"tilt-HJZ-tilt_HJZ_pos1", "tilt-HJZ-tilt_HJZ_pos2"} <= {r["name"] for r in obj["run_results"]}
    mine = [r for r in rows if r["certificate"] == cert.number]
    assert {r["channel"] for r in mine} == {a.channel for a in cert.results}
    assert main(["history", "0083", "--runs-dir", str(campaign.parent)]) == 0
    assert cert.number in capsys.readouterr().out


def test_rig_certificate_all_makes_one_per_sensor(campaign, tmp_path, capsys):
    runs = tmp_path / "runs"
    shutil.copytree(campaign, runs / campaign.name)
    assert main(["certificate", "--all", str(runs), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out.split()
    assert len(out) == 3 and all(Path(p).is_file() for p in out)
    assert (runs / "index.sqlite").is_file()


def test_bad_limits_file_names_file_line_column(campaign, tmp_path, capsys):
    bad = tmp_path / "limits.yaml"
    bad.write_text("model: IMU50\ndecision_rule: guarded acceptance with w = U\nscale_factors:\n"
                   "  - channels: [HJX, HJQ]\n    nominal: 201000\n    tolerance: 2 %\n    tolerence: 1\n")
    assert main(["certificate", str(campaign), "--limits", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:4:" in err and "HJQ" in err
    assert f"{bad}:7:5: unknown key 'tolerence'" in err
    assert not list(tmp_path.glob("*.pdf"))


def test_not_a_run_directory_exits_2(tmp_path, capsys):
    assert main(["certificate", str(tmp_path)]) == 2
    assert str(tmp_path) in capsys.readouterr().err


def test_guarded_acceptance():
    assert verdict(100.0, 90.0, 110.0, 5.0) == "pass"
    assert verdict(107.0, 90.0, 110.0, 5.0) == "marginal"
    assert verdict(113.0, 90.0, 110.0, 5.0) == "marginal"
    assert verdict(116.0, 90.0, 110.0, 5.0) == "fail"
    assert verdict(0.001, None, 0.005, 0.0005) == "pass"
    limits = load_limits(LIMITS)
    assert limits.scale_factor("HJZ").tolerance == pytest.approx(0.02)


def test_compose_refuses_runs_of_two_sensors(campaign, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(campaign, other)
    meta = json.loads((other / "run.json").read_text())
    meta["sensor"] = "0024"
    (other / "run.json").write_text(json.dumps(meta))
    with pytest.raises(Exception, match="several sensors"):
        compose([campaign, other], limits=load_limits(LIMITS), limits_path=LIMITS, history=None,
                issue=Issue(number="X", issued=""))


def test_engine_tilt_result_and_rig_analyze_agree_to_the_last_digit(campaign, capsys):
    engine = json.loads((campaign / "results/tilt-HJZ-tilt_HJZ_pos1.json").read_text())
    assert main(["analyze", "tilt", str(campaign), "--channel", "HJZ", "--segment", "tilt/HJZ/pos1", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    cli.pop("sources")
    assert cli == engine


def test_rig_analyze_allan_on_the_run_uses_its_inventory_and_repeats_the_engine(campaign, capsys):
    engine = json.loads((campaign / "results/allan-noise_baseline.json").read_text())["results"]["HJZ"]
    assert main(["analyze", "allan", str(campaign), "--channel", "HJZ", "--segment", "noise/baseline", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    # no --scale: the run's sensors.yaml gives it, so the result is in rad/s as the engine's
    assert engine["allan"]["unit"] == "rad/s"
    assert cli["adev"] == engine["allan"]["adev"]
    assert cli["coefficients"] == engine["noise"]["fit"]["coefficients"]


def test_the_noise_section_gives_each_figure_with_its_uncertainty_or_a_bound(issued):
    """10 min of self-noise: the ARW/VRW is resolved (± U, k = 2, with its 95 % interval); the bias
    instability is not, and is a 95 % upper bound, not a dash; the verdicts use them."""
    cert, paths = issued
    assert cert.noise.values
    for v in cert.noise.values:
        assert v.arw.kind == "estimate" and v.arw.expanded_uncertainty > 0
        assert v.arw.lower < v.arw.value < v.arw.upper
        assert v.bias_instability is not None and v.bias_instability.kind in ("estimate", "upper bound")
    text = "\n".join(p.extract_text() for p in PdfReader(paths["pdf"]).pages)
    assert "Bias instability ± U" in text and "<" in text and "Read at a slope" in text
    items = {(c.channel, c.quantity): c for c in cert.conformity}
    for v in cert.noise.values:
        if v.channel.startswith("HJ"):
            arw = items[(v.channel, "angle random walk")]
            assert arw.expanded_uncertainty == v.arw.expanded_uncertainty and arw.guard_band == arw.expanded_uncertainty
            if v.bias_instability.kind == "upper bound":
                b = items[(v.channel, "bias instability (95 % upper bound)")]
                assert b.value == v.bias_instability.value
                assert b.verdict == ("pass" if b.value <= b.upper else "marginal")


def test_noise_verdicts_by_guarded_acceptance_and_bounds():
    from rig.certificate.model import NoiseFigure
    from rig.certificate.noise_figures import noise_item as _noise_item

    limits = load_limits(LIMITS)
    est = NoiseFigure(kind="estimate", value=0.0045, expanded_uncertainty=0.001, lower=0.0036, upper=0.0056)
    assert _noise_item("HJX", "angle random walk", est, "deg/√h", 0.005, limits).verdict == "marginal"
    low = est.model_copy(update={"value": 0.003})
    assert _noise_item("HJX", "angle random walk", low, "deg/√h", 0.005, limits).verdict == "pass"
    high = est.model_copy(update={"value": 0.0065})
    assert _noise_item("HJX", "angle random walk", high, "deg/√h", 0.005, limits).verdict == "fail"
    bound = NoiseFigure(kind="upper bound", value=0.08, upper=0.08)
    # a bound above the limit shows neither conformity nor its absence
    assert _noise_item("HJX", "bias instability", bound, "deg/h", 0.05, limits).verdict == "marginal"
    bound_ok = NoiseFigure(kind="upper bound", value=0.03, upper=0.03)
    assert _noise_item("HJX", "bias instability", bound_ok, "deg/h", 0.05, limits).verdict == "pass"


def test_the_date_of_issue_is_never_before_the_end_of_calibration(issued):
    """The demo's certificate was dated 2026-12-18 (wall clock) for a calibration that ended
    2026-12-19T16:34 on the simulated run's clock."""
    from datetime import UTC, datetime

    from rig.certificate.compose import issue_date

    cert, _ = issued
    assert cert.laboratory.simulated and cert.dates.issued == cert.dates.calibration_end[:10]
    before = datetime(2000, 1, 1, tzinfo=UTC)
    real = cert.model_copy(update={"laboratory": cert.laboratory.model_copy(update={"simulated": False})})
    assert issue_date(before, real) == cert.dates.calibration_end[:10]
    later = datetime(2100, 6, 1, tzinfo=UTC)
    assert issue_date(later, real) == "2100-06-01"


def test_the_laboratory_file_and_the_customer_are_on_the_certificate(campaign, tmp_path):
    """ISO/IEC 17025 7.8.2.1: the laboratory's name and address, the customer, the date of receipt."""
    from rig.certificate.laboratory import load_lab
    from rig.yaml_source import DiagnosticError

    run = tmp_path / "runs" / campaign.name
    shutil.copytree(campaign, run)
    lab = tmp_path / "lab.yaml"
    lab.write_text("name: Test lab\naddress: 1 Pier Road, Fürstenfeldbruck\naccreditation: DAkkS D-K-0-01-00\n")
    cert, paths = issue_certificate([run], out_dir=tmp_path / "out", lab_path=lab)
    assert (cert.laboratory.organisation, cert.laboratory.accreditation) == ("Test lab", "DAkkS D-K-0-01-00")
    text = "".join(page.extract_text() for page in PdfReader(paths["pdf"]).pages)
    assert "1 Pier Road" in text and "DAkkS D-K-0-01-00" in text
    assert (cert.item.customer, cert.item.received) == ("Geophysik LMU", "2026-12-01")
    assert "Geophysik LMU" in text and "2026-12-01" in text
    # administrative parameters are no deviation from the method
    assert not [d for p in cert.procedures for d in p.deviations if d.startswith(("customer", "received"))]
    # the shipped file; a file with an unknown key is refused with its place
    assert load_lab().name
    lab.write_text("name: x\naddress: y\nphone: 1\n")
    with pytest.raises(DiagnosticError, match=r"lab.yaml:3:1"):
        load_lab(lab)


def test_noise_figures_are_in_the_certified_scale_factors(issued, campaign):
    """The noise analyses divide counts by the inventory's scale factor; the certificate's figures use
    the scale factor it certifies (HJZ 200610 here, the inventory's 200499)."""
    cert, _ = issued
    inv = load_sensors(campaign / "sensors.yaml")
    spec = inv.get(cert.item.serial)
    for a in cert.results:
        if a.primary.expanded_uncertainty is not None:
            assert cert.noise.scaled_by[a.channel] == pytest.approx(inv.scale_factor(spec, a.channel)
                                                                   / a.primary.scale_factor)
    hjz = next(v for v in cert.noise.values if v.channel == "HJZ")
    raw = json.loads(next((campaign / "results").glob("allan*.json")).read_text())["results"]["HJZ"]
    n = raw["noise"]["fit"]["coefficients"]["N"]["value"] * 180 / math.pi * 60
    assert hjz.arw.value == pytest.approx(n * cert.noise.scaled_by["HJZ"], rel=1e-9)
    assert cert.noise.scaled_by["HJZ"] != 1.0


def test_bias_instability_comes_from_the_longest_quiet_recording(issued):
    """A self-noise recording ends at τ where the Allan deviation still falls as τ^-1/2; the earth
    streams are the longest quiet records of a campaign (here 12 min against 10 min of self-noise)."""
    cert, _ = issued
    for v in cert.noise.values:
        assert v.bias_instability_source is not None and v.bias_instability_source.endswith("allan-earth-stream1.json")
        assert v.bias_instability_samples > v.n_samples and "noise_baseline" in v.segments
        assert v.bias_instability is not None
    b = [c for c in cert.conformity if c.quantity.startswith("bias instability")]
    assert b and all(c.value == next(v.bias_instability.value for v in cert.noise.values if v.channel == c.channel)
                     for c in b)


def test_each_result_states_its_conditions(issued):
    """ISO/IEC 17025 7.8.4.1 a: the temperature and the excitation of each result, not one temperature
    range for all."""
    cert, paths = issued
    hjz = next(a for a in cert.results if a.channel == "HJZ")
    assert "°C at the sensor" in hjz.primary.conditions and "rad per step, peak rate" in hjz.primary.conditions
    assert hjz.secondary is not None and "quiet, the earth's rotation" in hjz.secondary.conditions
    text = "".join(page.extract_text() for page in PdfReader(paths["pdf"]).pages)
    assert "Conditions of each result" in text
