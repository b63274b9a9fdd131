"""Issue 16 on the simulated rig (virtual time): what the same rig time gives beyond the paper.

The simulator seeds each unit's misalignment (both triads) and gyro bias; these tests run procedures
through the engine and recover them: HNX and HNY scale factors from the tilt runs, every misalignment
angle of both triads, and each gyro's bias and scale factor from the multi-position earth recording,
where the single-orientation estimate is off by the bias.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from drivers.clock import ManualClock
from drivers.sim.sensor_model import SensorModel
from drivers.sim.world import World
from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.sessions import start_run
from rig.sim_rig import truth_of

SERIAL = "0083"
SEED = 16
ROOT = Path(__file__).resolve().parents[1]


def _tilt_block(axis: str, pos: int, steps: int) -> str:
    return f"""
      - prompt: {{message: mount, choices: [ready, abort], mount: {{setup: tilt_lever, axis: {axis}, position: {pos}}}}}
      - table.home
      - wait: 30 s
      - segment:
          label: tilt/{axis}/pos{pos}
          steps:
            - record: 20 s
            - repeat:
                count: {steps}
                as: n
                steps:
                  - segment:
                      label: "tilt/{axis}/pos{pos}/step{{n:02d}}"
                      steps:
                        - table.step: {{direction: alternate}}
                        - record: 20 s"""


STEP_BLOCK = """
      - prompt: {message: mount, choices: [ready, abort], mount: {setup: vertical, axis: HNZ, position: 1}}
      - table.home
      - wait: 30 s
      - segment:
          label: step/HNZ/pos1
          steps:
            - record: 10 s
            - repeat:
                count: 24
                as: n
                steps:
                  - segment:
                      label: "step/HNZ/pos1/step{n:02d}"
                      steps:
                        - table.step: {direction: alternate, height: 0.662 mm}
                        - record: 10 s"""


def _run(tmp_path: Path, text: str, name: str):
    proc = tmp_path / f"{name}.yaml"
    proc.write_text(text)
    cfg, doc = load_rig_doc(DEFAULT_SIM_RIG)
    sensors = load_sensors(DEFAULT_SENSORS)
    plan = load_plan(proc, cfg, rig_doc=doc, sensor=sensors.get(SERIAL))
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial=SERIAL,
                                runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True, seed=SEED,
                                start_time=1_797_000_000.0))
    assert out.status == "completed", out.message
    return out.run_dir


def _truth():
    """The simulated unit's model (same inventory, serial and seed as the run): misalignment, bias, SF."""
    inv = load_sensors(DEFAULT_SENSORS)
    truth = truth_of(inv, inv.get(SERIAL))
    world = World(ManualClock(0.0), truth)
    return world, SensorModel(truth, world, 100.0, SEED)


def _result(run_dir: Path, name: str) -> dict:
    path = run_dir / "results" / f"{name}.json"
    assert path.is_file(), sorted(p.name for p in (run_dir / "results").iterdir())
    return json.loads(path.read_text())


@pytest.fixture(scope="module")
def tilt_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    blocks = "".join(_tilt_block(ax, pos, 16) for ax in ("HJX", "HJY", "HJZ") for pos in (1, 2))
    text = "procedure: beyond\nrequires: [imu, table]\nsteps:" + blocks + STEP_BLOCK + """
      - analyze: {method: tilt, channel: HJY, segments: "tilt/HJY/*", name: tilt-HJY}
      - analyze: {method: accelerometer-tilt, channel: HNX, name: hnx-tilt}
      - analyze: {method: accelerometer-tilt, channel: HNY, name: hny-tilt}
      - analyze: {method: cross-axis, name: cross-axis}
      - analyze: {method: tilt-crosscheck, channel: HJY, name: crosscheck-HJY}
      - analyze: {method: tilt-crosscheck, channel: HJX, name: crosscheck-HJX}
"""
    return _run(tmp_path_factory.mktemp("beyond"), textwrap.dedent(text), "beyond")


@pytest.mark.parametrize(("name", "channel"), [("hnx-tilt", "HNX"), ("hny-tilt", "HNY")])
def test_horizontal_accelerometers_from_the_tilt_runs(tilt_campaign, name, channel):
    _, model = _truth()
    res = _result(tilt_campaign, name)
    true = model.truth.scale_factors[channel]
    u = res["uncertainty"]["expanded"]
    print(f"\n{channel} from tilt: {res['scale_factor']:.0f} ± {u:.0f} (truth {true:.0f})")
    assert abs(res["scale_factor"] - true) <= u
    assert u < 0.01 * true
    assert res["n_steps"] == 32
    assert "beyond the reference method" in res["method"]


def test_the_misalignment_angles_cover_the_truth(tilt_campaign):
    world, model = _truth()
    mg, ma = model.misalignment
    # the gyro sees the sensing axes against the rig's tilt axis: each placement's own turn (drawn within
    # the rig file's ±0.1 mrad, a line of the budget) leaks into the next axis; the truth is the nominal
    # placement
    v = np.zeros((3, 3))
    for j, ax in enumerate("XYZ"):
        world.mount.axis, world.mount.sign, world.mount.misalignment_rad = ax, 1, 0.0
        v[:, j] = world.tilt_axis_vector()
    a_g = (np.eye(3) + mg) @ v
    expect = {"gyro": a_g / np.diag(a_g)[:, None], "accelerometer": np.eye(3) + ma}
    res = _result(tilt_campaign, "cross-axis")
    names = {"gyro": ("HJX", "HJY", "HJZ"), "accelerometer": ("HNX", "HNY", "HNZ")}
    z = []
    for triad in ("gyro", "accelerometer"):
        entries = res[triad]["entries"]
        assert len(entries) == 6, triad
        for e in entries:
            i, j = names[triad].index(e["row"]), names[triad].index(e["column"])
            true = expect[triad][i, j]
            u = e["uncertainty"]["expanded"]
            print(f"{triad} m({e['row']},{e['column']}) {e['misalignment_rad'] * 1e3:+.3f} ± {u * 1e3:.3f} mrad "
                  f"(truth {true * 1e3:+.3f})")
            z.append(abs(e["misalignment_rad"] - true) / u)
            # sub-milliradian for the gyros; a few mrad for the accelerometers: the step table's Z column
            # (MEMS noise on a 0.66 s pulse), and the tilt columns, whose 20 s flats see the MEMS slow
            # noise of Table 5 (35 µg) against g·sin θ = 820 µg
            assert u < (1e-3 if triad == "gyro" else 5e-3), e["source"]
    # twelve estimates at 95 % coverage: four or more outside U has a 0.2 % chance; none far outside.
    # (Over seeds 20-31, 4 of 72 gyro and 3 of 72 accelerometer entries lay outside; this seed has three
    # just outside, at 1.01-1.05 U.)
    assert len(z) == 12 and sum(x > 1.0 for x in z) <= 3 and max(z) < 2.0, [round(x, 2) for x in z]


def test_tilt_crosscheck_agrees_on_the_clean_simulated_runs(tilt_campaign):
    for name in ("crosscheck-HJY", "crosscheck-HJX"):
        res = _result(tilt_campaign, name)
        assert res["verdict"] == "agree", [s for s in res["steps"] if s["flagged"]]
        assert len(res["steps"]) == 32
        assert res["mean_ratio"] == pytest.approx(1.0, abs=3e-3)


@pytest.fixture(scope="module")
def earth_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    text = (ROOT / "procedures" / "earth_multiposition.yaml").read_text().replace(
        "default: 30 min", "default: 20 min")
    return _run(tmp_path_factory.mktemp("earth-mp"), text, "earth_multiposition")


def test_earth_multiposition_separates_bias_and_scale_factor(earth_run):
    _, model = _truth()
    res = _result(earth_run, "earth-multiposition-mp1")
    bias = model.bias[:3]
    for i, ch in enumerate(("HJX", "HJY", "HJZ")):
        g = res["gyros"][ch]
        s_true = model.truth.scale_factors[ch]
        u_s, u_b = g["uncertainty"]["expanded"], g["bias_uncertainty"]["expanded"]
        print(f"\n{ch}: S {g['scale_factor']:.0f} ± {u_s:.0f} (truth {s_true:.0f}); bias {g['bias_deg_h']:+.4f} deg/h "
              f"± {u_b * 206264.8:.4f} (truth {bias[i] * 206264.8:+.4f}); single {g['single_position_scale_factor']:.0f}")
        assert abs(g["scale_factor"] - s_true) <= u_s, ch
        assert abs(g["bias_rad_s"] - bias[i]) <= u_b, ch
        # the single-orientation estimate is off by the bias: S·b/ω, within what the multi-position U allows
        assert g["single_position_scale_factor"] - s_true == pytest.approx(g["expected_bias_error"], abs=2 * u_s)
    # on the vertical axis (the paper's 11 counts) the bias shows far beyond the multi-position U
    z = res["gyros"]["HJZ"]
    assert abs(z["single_position_scale_factor"] - model.truth.scale_factors["HJZ"]) > 2 * z["uncertainty"]["expanded"]


def test_the_certificate_carries_the_results_beyond_the_reference_method(tilt_campaign, earth_run, tmp_path):
    from pypdf import PdfReader

    from rig.cli_certificate import issue_certificate

    cert, paths = issue_certificate([tilt_campaign, earth_run], out_dir=tmp_path, index=tmp_path / "index.sqlite")
    b = cert.beyond
    assert b is not None
    assert [a.channel for a in b.horizontal_accelerometers] == ["HNX", "HNY"]
    assert [m.triad for m in b.matrices] == ["gyro", "accelerometer"]
    assert all(len(m.misalignment) == 6 for m in b.matrices)
    assert [g.channel for g in b.biases] == ["HJX", "HJY", "HJZ"]
    assert [c.gyro for c in b.crosschecks] == ["HJX", "HJY"]
    methods = ([a.method for a in b.horizontal_accelerometers] + [m.method for m in b.matrices]
               + [g.method for g in b.biases] + [c.method for c in b.crosschecks])
    assert all("beyond the reference method" in m for m in methods), methods
    hny = b.horizontal_accelerometers[1]
    text = " ".join(page.extract_text() for page in PdfReader(paths["pdf"]).pages)
    assert "Beyond the reference method" in text
    assert "sensitivity matrix" in text and "Gyro bias" in text and "cross-check" in text
    assert hny.result.split(" ")[0] in text.replace("\u2009", "")


def test_each_unit_gets_its_own_seeded_misalignment_of_realistic_size():
    from drivers.sim.sensor_model import NoiseParams

    mats = []
    inventory = load_sensors(DEFAULT_SENSORS)
    for sensor in inventory.sensors:
        truth = truth_of(inventory, sensor)
        world = World(ManualClock(0.0), truth)
        mg, ma = SensorModel(truth, world, 100.0, SEED).misalignment
        again = SensorModel(truth, world, 100.0, SEED).misalignment
        assert np.array_equal(mg, again[0]) and np.array_equal(ma, again[1])  # repeatable from the seed
        assert np.all(np.diag(mg) == 0) and np.all(np.diag(ma) == 0)
        mats.append((mg, ma))
    off = ~np.eye(3, dtype=bool)
    g = np.concatenate([m[0][off] for m in mats])
    a = np.concatenate([m[1][off] for m in mats])
    assert 0.3e-3 < g.std() < 0.8e-3 and 1e-3 < a.std() < 2.2e-3  # FOG triad ~0.5 mrad, MEMS ~1.5 mrad
    assert len({round(float(x), 12) for x in g}) == g.size  # every unit its own
    world, _ = _truth()
    quiet = SensorModel(world.truth, world, 100.0, SEED, params=NoiseParams.quiet())
    assert not np.any(quiet.misalignment[0]) and not np.any(quiet.misalignment[1])  # the exact signal stays exact


def test_misalignment_reaches_the_samples():
    from drivers.sim.sensor_model import NoiseParams

    inv = load_sensors(DEFAULT_SENSORS)
    truth = truth_of(inv, inv.get(SERIAL))
    world = World(ManualClock(0.0), truth)
    params = NoiseParams.quiet()
    params.accel_misalignment_rad = 1.5e-3
    model = SensorModel(truth, world, 100.0, SEED, params=params)
    counts, _ = model.generate(1000)
    _, s_acc = model.sensitivity_matrices()
    # level and at rest: the accelerometers read S·(0, 0, g); HNX and HNY see g through m_xz, m_yz
    expect = s_acc @ np.array([0.0, 0.0, world.gravity])
    assert counts[:, 3:].mean(axis=0) == pytest.approx(expect, abs=0.5)
    assert abs(expect[0]) > 100  # the cross-axis term is large in counts
