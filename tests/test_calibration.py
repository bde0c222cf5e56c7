"""Calibration against rig data: synthetic data made by the model with known parameters and seeded
noise of 1 % of the peak torque, data from a finer model, identifiability, bad CSVs, round trips.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import dataclasses
import json
import math

import numpy as np
import pytest

from ctedesign.spring.calibration import IDENTIFIABLE_CORRELATION, calibrate, static_model
from ctedesign.spring.measured import compare_measured
from ctedesign.spring.measurement import Measurement, fit_sine, measurement_csv, parse_measurement
from ctedesign.errors import StudyError
from ctedesign.mechanics.cte_dynamics import HysteresisSettings, simulate_hysteresis
from ctedesign.spring.pipeline import static_curve
from ctedesign.study.cte import load_study

from .conftest import STUDIES
from .test_cli import error_lines, run

TPU = str(STUDIES / "elbow_tpu.toml")
NOISE = 0.01  # of the peak torque
TRUE_E_MPA, TRUE_H_MM, TRUE_TAU_S = 68.0, 4.2, 0.05


@pytest.fixture(scope="module")
def coarse(tpu_study):
    """The TPU study on a coarse mesh (20 elements; hysteresis 20 elements, 100 steps per cycle)."""
    return dataclasses.replace(tpu_study.replace_analysis(elements=20),
                               hysteresis=HysteresisSettings(elements=20, steps_per_cycle=100))


def static_data(study, seed, points=61, noise=NOISE, elements=None):
    """Rig data made by the model: torque at random angles over the range plus Gaussian noise."""
    rng = np.random.default_rng(seed)
    if elements:
        study = study.replace_analysis(elements=elements)
    angle = np.sort(rng.uniform(study.analysis.min_angle_rad, study.analysis.max_angle_rad, points))
    clean = static_model(study)(angle)
    return Measurement(angle, clean + rng.normal(0.0, noise * np.abs(clean).max(), points), source="synthetic.csv")


def loop_data(study, seed, noise=NOISE):
    """A 1 Hz, 15 deg loop of the damped model (last cycle) plus noise."""
    loop = simulate_hysteresis(study.cte, study.material, study.hysteresis, direction=1)
    cycle = loop.loop
    torque = loop.torque_Nmm[cycle]
    rng = np.random.default_rng(seed)
    return Measurement(loop.angle_rad[cycle], torque + rng.normal(0.0, noise * np.abs(torque).max(), torque.size),
                       loop.time_s[cycle], source="loop.csv")


def truth(study, **values):
    paths = {"E_MPa": "material.E_MPa", "thickness_mm": "cte.thickness_mm",
             "retardation_time_s": "material.retardation_time_s"}
    return study.with_values({paths[k]: v for k, v in values.items()})


# ------------------------------------------------------------------------ recovery
def test_E_recovered_within_1_percent_with_H_held(coarse):
    data = static_data(truth(coarse, E_MPa=TRUE_E_MPA), seed=1)
    result = calibrate(coarse, data, ["E_MPa"])
    (E,) = result.parameters
    assert E.initial == 80.0
    assert abs(E.value / TRUE_E_MPA - 1) < 0.01
    assert abs(E.value - TRUE_E_MPA) < 4 * E.standard_error
    # the noise is 1 % of the peak: the residual is that noise, the uncalibrated model far off
    assert result.residual_fraction == pytest.approx(NOISE, rel=0.25)
    assert result.initial_residual_rms_Nmm > 10 * result.residual_rms_Nmm
    assert result.identifiable and result.combination is None


def test_H_recovered_within_1_percent_with_E_held(coarse):
    data = static_data(truth(coarse, thickness_mm=TRUE_H_MM), seed=2)
    result = calibrate(coarse, data, ["thickness_mm"])
    (H,) = result.parameters
    assert abs(H.value / TRUE_H_MM - 1) < 0.01
    assert abs(H.value - TRUE_H_MM) < 4 * H.standard_error
    assert result.study.cte.thickness_mm == H.value


def test_retardation_time_recovered_within_5_percent_from_a_1Hz_loop(coarse):
    data = loop_data(truth(coarse, retardation_time_s=TRUE_TAU_S), seed=3)
    assert fit_sine(data).frequency_Hz == pytest.approx(1.0, rel=1e-6)
    assert math.degrees(fit_sine(data).amplitude_rad) == pytest.approx(15.0, rel=1e-6)
    result = calibrate(coarse, data, ["retardation_time_s"])
    (tau,) = result.parameters
    assert tau.initial == 0.04
    assert abs(tau.value / TRUE_TAU_S - 1) < 0.05
    assert abs(tau.value - TRUE_TAU_S) < 4 * tau.standard_error
    assert result.residual_fraction == pytest.approx(NOISE, rel=0.25)


def test_E_and_retardation_time_fitted_together_from_a_loop(coarse):
    data = loop_data(truth(coarse, E_MPa=TRUE_E_MPA, retardation_time_s=TRUE_TAU_S), seed=4)
    result = calibrate(coarse, data)  # the default for a loop: E and the retardation time
    assert [p.name for p in result.parameters] == ["E_MPa", "retardation_time_s"]
    assert abs(result.value("E_MPa") / TRUE_E_MPA - 1) < 0.01
    assert abs(result.value("retardation_time_s") / TRUE_TAU_S - 1) < 0.05
    assert result.identifiable and abs(result.correlation[0, 1]) < 0.9
    assert result.study.material.retardation_time_s == result.value("retardation_time_s")


def coverage(estimates, errors, true_value):
    z = np.abs(np.asarray(estimates) - true_value) / np.asarray(errors)
    return float(np.mean(z <= 1.0)), float(np.mean(z <= 1.96)), float(np.std(estimates, ddof=1) / np.mean(errors))


def test_standard_errors_cover_the_truth_over_seeded_repeats(coarse):
    """E with H held, 40 seeded data sets: about 68 % within one standard error, 95 % within 1.96,
    and the scatter of the estimates matches the reported errors."""
    model = truth(coarse, E_MPa=TRUE_E_MPA)
    fits = [calibrate(coarse, static_data(model, seed=100 + k, points=31), ["E_MPa"]).parameters[0] for k in range(40)]
    within_1, within_2, ratio = coverage([p.value for p in fits], [p.standard_error for p in fits], TRUE_E_MPA)
    assert 0.5 <= within_1 <= 0.85
    assert within_2 >= 0.85
    assert 0.7 <= ratio <= 1.4


@pytest.mark.slow
def test_standard_errors_cover_the_truth_for_H_and_the_retardation_time(coarse):
    model = truth(coarse, thickness_mm=TRUE_H_MM)
    fits = [calibrate(coarse, static_data(model, seed=200 + k, points=31), ["thickness_mm"]).parameters[0]
            for k in range(100)]
    within_1, within_2, ratio = coverage([p.value for p in fits], [p.standard_error for p in fits], TRUE_H_MM)
    assert 0.58 <= within_1 <= 0.78 and 0.88 <= within_2 <= 1.0 and 0.8 <= ratio <= 1.2
    model = truth(coarse, retardation_time_s=TRUE_TAU_S)
    loop = simulate_hysteresis(model.cte, model.material, model.hysteresis, direction=1)
    cycle, fits = loop.loop, []
    for k in range(30):
        rng = np.random.default_rng(300 + k)
        torque = loop.torque_Nmm[cycle]
        data = Measurement(loop.angle_rad[cycle], torque + rng.normal(0, NOISE * np.abs(torque).max(), torque.size),
                           loop.time_s[cycle])
        fits.append(calibrate(model, data, ["retardation_time_s"]).parameters[0])
    within_1, within_2, ratio = coverage([p.value for p in fits], [p.standard_error for p in fits], TRUE_TAU_S)
    assert 0.5 <= within_1 <= 0.85 and within_2 >= 0.85 and 0.7 <= ratio <= 1.4


def test_data_from_a_finer_model_converges_and_reports_its_residual(coarse):
    """Rig data made at 160 elements, noise-free, fitted at 40: the fit converges near the truth (the
    mesh error is a few tenths of a percent) and the reported residual is the model's real misfit,
    recomputed here from the calibrated study."""
    study = coarse.replace_analysis(elements=40)
    data = static_data(truth(study, E_MPa=TRUE_E_MPA), seed=5, noise=0.0, elements=160)
    result = calibrate(study, data, ["E_MPa"])
    assert abs(result.value("E_MPa") / TRUE_E_MPA - 1) < 0.01
    misfit = static_model(result.study)(data.angle_rad) - data.torque_Nmm
    assert result.residual_rms_Nmm == pytest.approx(float(np.sqrt(np.mean(misfit**2))), rel=1e-9)
    assert 0 < result.residual_fraction < 0.005
    assert result.initial_residual_rms_Nmm > 20 * result.residual_rms_Nmm
    # the misfit is systematic (a mesh error), not noise: the standard error is small but the
    # residual says how far the curve is off
    assert result.residual_rms_Nmm > 1e-3


def test_E_and_H_together_from_one_static_curve_are_reported_not_identifiable(coarse):
    model = truth(coarse, E_MPa=TRUE_E_MPA, thickness_mm=TRUE_H_MM)
    result = calibrate(coarse, static_data(model, seed=6), ["E_MPa", "thickness_mm"])
    assert not result.identifiable
    ((a, b, rho),) = result.not_identifiable
    assert (a, b) == ("E_MPa", "thickness_mm") and rho < -IDENTIFIABLE_CORRELATION
    assert not any(p.identifiable for p in result.parameters)
    # E scales the torque, H mostly as H^3 (bending), a little less (axial and shear terms)
    combination = result.combination
    assert 2.5 < combination["exponent"] < 3.0
    pinned = TRUE_E_MPA * TRUE_H_MM ** combination["exponent"]
    assert combination["value"] == pytest.approx(pinned, rel=4 * combination["relative_standard_error"])
    assert combination["relative_standard_error"] < 0.01
    # the pair alone is far less certain than the combination
    assert min(p.standard_error / p.value for p in result.parameters) > 5 * combination["relative_standard_error"]


# ------------------------------------------------------------------------ CSV and requests
def test_csv_round_trip_and_units():
    data = Measurement(np.radians([-10.0, 0.0, 10.0]), np.array([-100.0, 0.0, 90.0]), np.array([0.0, 0.1, 0.2]))
    back = parse_measurement(measurement_csv(data))
    assert np.allclose(back.angle_rad, data.angle_rad, rtol=1e-15) and np.all(back.time_s == data.time_s)
    radians = parse_measurement("# rig run 3\nangle_rad, torque_Nmm\n0.1, 5\n\n0.2, 9\n")
    assert list(radians.angle_rad) == [0.1, 0.2] and not radians.dynamic


def test_a_spreadsheet_byte_order_mark_is_no_column_name(tmp_path):
    from ctedesign.spring.measurement import read_measurement

    path = tmp_path / "rig.csv"
    path.write_bytes("angle_deg,torque_Nmm\n1,2\n".encode("utf-8-sig"))
    assert list(read_measurement(path).torque_Nmm) == [2.0]


BAD_CSVS = [
    ("", "empty file"),
    ("# only a comment\n", "empty file"),
    ("angle_deg,torque_Nmm\n", "no data rows"),
    ("torque_Nmm\n1\n2\n", "no angle column"),
    ("angle_deg\n1\n2\n", "no torque column"),
    ("angle_deg,torque_Nmm,force_N\n1,2,3\n", "unknown column 'force_N'"),
    ("angle_deg,torque_Nm\n1,2\n", "unknown column 'torque_Nm'"),
    ("angle,torque_Nmm\n1,2\n", "column 'angle' has no unit in the header (write angle_deg or angle_rad)"),
    ("angle_deg,torque\n1,2\n", "column 'torque' has no unit in the header (write torque_Nmm)"),
    ("angle_deg,angle_rad,torque_Nmm\n1,0.01,2\n", "give angle_deg or angle_rad, not both"),
    ("angle_deg,torque_Nmm,torque_Nmm\n1,2,3\n", "appears twice"),
    ("angle_deg,torque_Nmm\n1,2\n2,abc\n", "line 3, column torque_Nmm: 'abc' is not a number (N*mm)"),
    ("angle_deg,torque_Nmm\n1,2\nnan,3\n", "line 3, column angle_deg: 'nan' is not a finite number (deg)"),
    ("angle_deg,torque_Nmm\n1,inf\n", "'inf' is not a finite number"),
    ("angle_deg,torque_Nmm\n1,2,3\n", "line 2: 3 values, the header has 2 columns"),
    ("time_s,angle_deg,torque_Nmm\n0,0,0\n0,1,2\n", "time_s must increase"),
]


@pytest.mark.parametrize("text, message", BAD_CSVS)
def test_bad_csv_is_one_line_and_exit_2(capsys, tmp_path, text, message):
    rig = tmp_path / "rig.csv"
    rig.write_text(text)
    out = tmp_path / "out.toml"
    code, _, err = run(capsys, "calibrate", TPU, "--measured", str(rig), "--out", str(out))
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("error: ") and message in lines[0] and "rig.csv" in lines[0]
    assert not out.exists()


REQUESTS = [
    ("angle_deg,torque_Nmm\n1,20\n", ["--parameters", "E_MPa,thickness_mm"], "1 points for 2 parameter(s)"),
    ("angle_deg,torque_Nmm\n-20,-900\n0,0\n10,700\n", [], "angle -20 deg (data row 1) lies outside the study's "
                                                          "analysis range -15 .. 15 deg"),
    ("angle_deg,torque_Nmm\n-10,-900\n0,0\n10,700\n", ["--parameters", "retardation_time_s"],
     "retardation_time_s needs a dynamic run"),
    ("angle_deg,torque_Nmm\n-10,-900\n0,0\n10,700\n", ["--parameters", "width_mm"], "unknown parameter 'width_mm'"),
    ("angle_deg,torque_Nmm\n-10,0\n0,0\n10,0\n", [], "every torque is zero"),
    ("time_s,angle_deg,torque_Nmm\n" + "".join(f"{t / 10},{t},{10 * t}\n" for t in range(12)), [],
     "not a steady sine"),
]


@pytest.mark.parametrize("text, options, message", REQUESTS)
def test_requests_the_data_cannot_answer_are_one_line_and_exit_2(capsys, tmp_path, text, options, message):
    rig = tmp_path / "rig.csv"
    rig.write_text(text)
    code, _, err = run(capsys, "calibrate", TPU, "--measured", str(rig), "--out", str(tmp_path / "o.toml"), *options)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and message in lines[0], err
    assert not (tmp_path / "o.toml").exists()


def test_unreadable_measurements(capsys, tmp_path):
    binary = tmp_path / "rig.csv"
    binary.write_bytes(b"angle_deg,torque_Nmm\n\xff\xfe\n")
    for path, message in ((binary, "not a text (UTF-8) CSV file"), (tmp_path / "none.csv", "cannot read")):
        code, _, err = run(capsys, "calibrate", TPU, "--measured", str(path), "--out", str(tmp_path / "o.toml"))
        assert code == 2 and len(error_lines(err)) == 1 and message in err


def test_sine_fit_recovers_a_shifted_drive():
    t = np.linspace(3.2, 5.2, 161)[:-1]
    angle = 0.2 * np.sin(2 * math.pi * 1.3 * t + 0.7)
    drive = fit_sine(Measurement(angle, angle, t))
    assert (drive.amplitude_rad, drive.frequency_Hz, drive.phase_rad) == pytest.approx((0.2, 1.3, 0.7), rel=1e-8)
    with pytest.raises(StudyError, match="no time_s column"):
        fit_sine(Measurement(angle, angle))


# ------------------------------------------------------------------------ the calibrated study
def test_calibrated_study_round_trips_through_curve(capsys, tmp_path):
    """calibrate writes a study that `curve` reproduces to 1e-9, comments kept, and that validate uses."""
    study = load_study(TPU)
    rig = tmp_path / "rig.csv"
    rig.write_text(measurement_csv(static_data(truth(study, E_MPa=TRUE_E_MPA), seed=7, points=41)))
    out, report, plot = tmp_path / "cal.toml", tmp_path / "cal.json", tmp_path / "cal.png"
    code, text, err = run(capsys, "calibrate", TPU, "--measured", str(rig), "--out", str(out), "--json", str(report),
                          "--plot", str(plot))
    assert code == 0, err
    assert "E_MPa" in text and "residual RMS" in text and f"calibrated study written to {out}" in text
    document = json.loads(report.read_text())
    (E,) = document["parameters"]
    assert abs(E["value"] / TRUE_E_MPA - 1) < 0.01 and E["identifiable"]
    source = out.read_text()
    assert source.startswith("# calibrated by ctedesign calibrate from elbow_tpu.toml against rig.csv")
    assert "# B, out of plane (Table 1)" in source and "# the paper's test-rig amplitude" in source
    calibrated = load_study(out)
    assert calibrated.material.E_MPa == E["value"] and calibrated.cte == study.cte
    code, curve_text, _ = run(capsys, "curve", str(out), "--json", "-")
    curve = json.loads(curve_text)
    expected = document["calibrated_curve"]
    assert curve["angle_deg"] == pytest.approx(expected["angle_deg"], rel=1e-9, abs=1e-12)
    assert curve["torque_Nmm"] == pytest.approx(expected["torque_Nmm"], rel=1e-9, abs=1e-9)
    code, checks_text, _ = run(capsys, "validate", str(out), "--json", "-")
    checks = json.loads(checks_text)
    assert checks["reachable_stiffness_Nmm_per_rad"] == pytest.approx(
        document["joint_stiffness_Nmm_per_rad"]["calibrated"], rel=1e-12)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_not_identifiable_request_is_reported_as_such(capsys, tmp_path):
    study = load_study(TPU).replace_analysis(elements=20)
    rig = tmp_path / "rig.csv"
    rig.write_text(measurement_csv(static_data(truth(study, E_MPa=TRUE_E_MPA), seed=8, points=31)))
    code, text, err = run(capsys, "calibrate", TPU, "--measured", str(rig), "--parameters", "E_MPa,thickness_mm",
                          "--out", str(tmp_path / "o.toml"), "--json", str(tmp_path / "o.json"))
    assert code == 0
    assert "NOT IDENTIFIABLE" in text and "the data pin down E_MPa * thickness_mm^" in text
    assert "warning: E_MPa and thickness_mm are not identifiable separately" in err
    document = json.loads((tmp_path / "o.json").read_text())
    assert document["identifiable"] is False
    assert document["correlation"]["E_MPa,thickness_mm"] < -IDENTIFIABLE_CORRELATION
    assert "not identifiable" in (tmp_path / "o.toml").read_text()


def test_calibrated_retardation_time_reaches_the_hysteresis_run(coarse, tmp_path):
    """A loop calibration writes material.retardation_time_s, which `hysteresis` (and so `control
    elbow` and `report`) then use."""
    from ctedesign.spring.calibration import calibrated_toml

    result = calibrate(coarse, loop_data(truth(coarse, retardation_time_s=TRUE_TAU_S), seed=9),
                       ["retardation_time_s"])
    path = tmp_path / "cal.toml"
    path.write_text(calibrated_toml(result, "test"))
    loaded = load_study(path)
    assert loaded.material.retardation_time_s == result.value("retardation_time_s")
    assert loaded.material.E_MPa == coarse.material.E_MPa


# ------------------------------------------------------------------------ measured springs
def test_measured_springs_from_the_model_reproduce_the_model_joint(tpu_study):
    """Noise-free rig data made by the model: the joint of two 'measured' springs reaches the range
    the model's joint reaches (validate), the measured curve sits on the model."""
    from ctedesign.elbow.joint import CTECharacteristic
    from ctedesign.elbow.validation import validate_joint

    curve = static_curve(tpu_study)
    angle = np.radians(np.linspace(-15, 15, 121))
    data = Measurement(angle, static_model(tpu_study)(angle))
    comparison = compare_measured(tpu_study, curve, data)
    assert comparison.model_minus_measured_rms_Nmm < 1e-9
    model = validate_joint(CTECharacteristic.from_curve(curve), tpu_study.material, tpu_study.requirements)
    assert comparison.validation.reachable_stiffness_Nmm_per_rad == pytest.approx(
        model.reachable_stiffness_Nmm_per_rad, rel=0.01)


def test_a_loops_elastic_part_is_the_static_curve(coarse):
    """The viscous term takes the damping out of a loop: its elastic part lies on the static curve."""
    curve = static_curve(coarse)
    comparison = compare_measured(coarse, curve, loop_data(coarse, seed=10, noise=0.0))
    assert comparison.fraction_of_peak < 0.02


def test_validate_measured_shows_the_measured_springs(capsys, tmp_path):
    study = load_study(TPU)
    rig = tmp_path / "rig.csv"
    rig.write_text(measurement_csv(static_data(truth(study, E_MPa=TRUE_E_MPA), seed=11, points=31)))
    code, text, _ = run(capsys, "validate", TPU, "--measured", str(rig))
    assert code == 1  # the model's verdict (Table 2 lies outside the validity domain); measured lines follow it
    assert "measured (rig.csv, static, 31 points" in text and "reachable joint stiffness with the measured springs" in text
    code, out, _ = run(capsys, "validate", TPU, "--measured", str(rig), "--json", "-")
    measured = json.loads(out)["measured"]
    lo, hi = measured["reachable_stiffness_Nmm_per_rad"]
    # E 68 of 80: the measured springs are 15 % softer, and so is the joint
    assert lo / 9168.3 == pytest.approx(TRUE_E_MPA / 80.0, rel=0.05)
    code, _, err = run(capsys, "validate", TPU, "--measured", str(tmp_path / "none.csv"))
    assert code == 2 and len(error_lines(err)) == 1


def test_report_measured_adds_the_measured_section(capsys, tmp_path):
    study = tmp_path / "pla.toml"  # no damping data: no hysteresis or control runs, a quick report
    study.write_text((STUDIES / "elbow_abs.toml").read_text().replace('name = "ABS"', 'name = "PLA"'))
    rig = tmp_path / "rig.csv"
    rig.write_text(measurement_csv(static_data(load_study(study), seed=12, points=31)))
    out = tmp_path / "report"
    code, _, err = run(capsys, "report", str(study), "--out", str(out), "--measured", str(rig))
    assert code == 0, err
    markdown = (out / "report.md").read_text()
    assert "## Measured spring" in markdown and "![measured spring and model](measured.png)" in markdown
    assert (out / "measured.png").read_bytes()[:4] == b"\x89PNG"


# ------------------------------------------------------------------------ the joint against Table 1
def test_joint_reach_scales_exactly_with_E(coarse):
    """psi is proportional to E (every section stiffness is): the joint of springs s times stiffer
    under a motor limit L reaches s times the stiffness over the preloads that L / s allows."""
    from ctedesign.spring.joint_reach import joint_reach

    factor, limit = 0.6, 1500.0
    scaled, _ = joint_reach(coarse, {"E_MPa": factor * coarse.material.E_MPa}, span_deg=40.0, limit_Nmm=limit)
    reference, _ = joint_reach(coarse, {}, span_deg=40.0, limit_Nmm=limit / factor)
    assert scaled.low_Nmm_per_rad == pytest.approx(factor * reference.low_Nmm_per_rad, rel=1e-6)
    assert scaled.high_Nmm_per_rad == pytest.approx(factor * reference.high_Nmm_per_rad, rel=1e-6)
    assert scaled.preload_deg == pytest.approx(reference.preload_deg, abs=1e-9)
    free, _ = joint_reach(coarse, {}, span_deg=40.0, limit_Nmm=math.inf)
    assert free.preload_deg == pytest.approx((-40.0, 40.0), abs=1e-9)
    assert free.low_Nmm_per_rad <= reference.low_Nmm_per_rad and free.high_Nmm_per_rad >= reference.high_Nmm_per_rad


def test_table1_range_is_out_of_reach_of_a_single_parameter_but_a_model_range_is_not(coarse):
    from ctedesign.spring.joint_reach import TABLE1_STIFFNESS_RANGE_NMM_PER_RAD, table1_check

    factors = (0.3, 0.7, 1.0)
    check = table1_check(coarse, TABLE1_STIFFNESS_RANGE_NMM_PER_RAD, e_factors=factors, thickness_points=3)
    assert not check["single_parameter_can"]
    assert check["simulated"]["motors only"]["ratio"] < check["target_ratio"]
    # a range the model itself reaches at 0.7 E (narrowed by 1 %) is found, at that E
    reach = next(row for row in check["parameters"]["E_MPa"]["scan"] if row["value"] == pytest.approx(56.0))
    low, high = reach["motors and stress limit"]["stiffness_Nmm_per_rad"]
    found = table1_check(coarse, (1.01 * low, 0.99 * high), e_factors=factors, thickness_points=3)
    assert found["single_parameter_can"]
    assert found["parameters"]["E_MPa"]["motors and stress limit"]["covers_target"] == [pytest.approx(56.0)]


@pytest.mark.parametrize("options, message", [
    ([], "give --measured RIG.csv or --joint-range LO,HI"),
    (["--joint-range", "15830,2417"], "--joint-range: write LO,HI in N*mm/rad"),
    (["--joint-range", "abc"], "--joint-range: write LO,HI in N*mm/rad"),
    (["--joint-range", "2417,15830", "--out", "x.toml"], "--joint-range checks the study as it is"),
])
def test_joint_range_option_errors(capsys, options, message):
    code, _, err = run(capsys, "calibrate", TPU, *options)
    assert code == 2 and len(error_lines(err)) == 1 and message in err


# ------------------------------------------------------------------------ the fit check
def rad_under_deg(data):
    """The same rig log with radians written under an angle_deg header."""
    return Measurement(np.radians(data.angle_rad), data.torque_Nmm, source=data.source)


@pytest.fixture(scope="module")
def model_data(coarse):
    return static_data(truth(coarse, E_MPa=TRUE_E_MPA), seed=11)


def test_model_made_data_pass_the_fit_check(coarse, model_data):
    result = calibrate(coarse, model_data, ["E_MPa"])
    verdict = result.verdict
    assert verdict.passed and verdict.reasons == () and verdict.slip is None
    # the data's scatter is the noise put in; the residual is that noise
    peak = model_data.peak_torque_Nmm
    assert verdict.scatter_Nmm == pytest.approx(NOISE * peak, rel=0.25)
    assert 0.8 < result.residual_rms_Nmm / verdict.scatter_Nmm < 1.25


@pytest.mark.parametrize("slip, expected", [
    (lambda d: dataclasses.replace(d, torque_Nmm=d.torque_Nmm / 1000), "logged in N*m, not N*mm (x 1000)"),
    (lambda d: dataclasses.replace(d, torque_Nmm=d.torque_Nmm / 10), "logged in N*cm, not N*mm (x 10)"),
    (lambda d: dataclasses.replace(d, torque_Nmm=d.torque_Nmm * 1000), "mN*mm or N*um, not N*mm (x 1/1000)"),
    (lambda d: dataclasses.replace(d, torque_Nmm=-d.torque_Nmm), "sign looks reversed"),
    (rad_under_deg, "logged in rad under an angle_deg header"),
], ids=["N*m", "N*cm", "mN*mm", "sign", "rad as deg"])
def test_a_slipped_rig_log_is_refused_and_the_slip_named(coarse, model_data, slip, expected):
    data = slip(model_data)
    result = calibrate(coarse, data, ["E_MPa"])
    verdict = result.verdict
    assert not verdict.passed
    # as logged the fit runs E to a bound (or, for N*cm, to a 12 times smaller E)
    assert any("ran to its search bound" in r or "scales the study's torque by 0.0" in r for r in verdict.reasons)
    assert expected in verdict.slip and expected in verdict.summary()
    # corrected, the data fit at the true E within the noise
    assert verdict.slip_E_MPa == pytest.approx(TRUE_E_MPA, rel=0.01)
    assert verdict.slip_residual_fraction == pytest.approx(NOISE, rel=0.3)


def test_a_curve_shape_the_spring_cannot_make_is_refused(coarse, tpu_study):
    # the printable spring stiffens 3.1 times from 0 to -15 deg, the TPU study's spring 1.4 times:
    # its curve (elastic roots, so quick) is no E of the TPU study, whatever the scale
    other = load_study(STUDIES / "elbow_tpu_printable.toml").replace_analysis(root_model="elastic", elements=20)
    data = static_data(other, seed=12)
    result = calibrate(coarse, data, ["E_MPa"])
    verdict = result.verdict
    assert not verdict.passed and verdict.slip is None
    assert result.residual_fraction > 0.05
    assert any("misses the data" in r or "shape the study's spring cannot make" in r for r in verdict.reasons)


def test_a_linear_spring_is_a_shape_the_stiffening_spring_cannot_make(coarse, model_data):
    # the same peak torque on a straight line: residual about 3 % of the peak, 3+ times the 1 % scatter
    angle = model_data.angle_rad
    slope = model_data.torque_Nmm @ angle / (angle @ angle)
    rng = np.random.default_rng(13)
    line = slope * angle
    data = Measurement(angle, line + rng.normal(0.0, NOISE * np.abs(line).max(), angle.size), source="line.csv")
    verdict = calibrate(coarse, data, ["E_MPa"]).verdict
    assert not verdict.passed
    assert any("shape the study's spring cannot make" in r for r in verdict.reasons), verdict.reasons


def test_data_at_one_angle_leave_E_undetermined_with_infinite_uncertainty(coarse):
    # at 0 deg the torque is zero for every E: 30 rows there determine nothing
    rng = np.random.default_rng(14)
    data = Measurement(np.zeros(30), rng.normal(0.0, 10.0, 30), source="zero.csv")
    result = calibrate(coarse, data, ["E_MPa"])
    (E,) = result.parameters
    assert E.standard_error == math.inf and not E.determined
    assert E.to_dict()["standard_error"] is None
    assert not result.verdict.passed
    assert "E_MPa is not determined by the data (infinite uncertainty): every point is at +0 deg" in result.verdict.reasons


def test_E_and_H_at_one_angle_pin_only_their_combination(coarse):
    # 20 rows at 5 deg: one torque for two parameters; each alone is undetermined (infinite), the
    # combination E*H^n (n near 3, bending) is determined to about the noise over sqrt(20)
    model = truth(coarse, E_MPa=TRUE_E_MPA, thickness_mm=TRUE_H_MM)
    angle = np.full(20, math.radians(5.0))
    clean = static_model(model)(angle)
    rng = np.random.default_rng(15)
    data = Measurement(angle, clean + rng.normal(0.0, 0.01 * abs(clean[0]), 20), source="five.csv")
    result = calibrate(coarse, data, ["E_MPa", "thickness_mm"])
    assert all(p.standard_error == math.inf for p in result.parameters)
    assert abs(result.correlation[0, 1]) == 1.0
    combination = result.combination
    assert 2.5 < combination["exponent"] < 3.0
    assert 0 < combination["relative_standard_error"] < 0.01
    pinned = TRUE_E_MPA * TRUE_H_MM ** combination["exponent"]
    assert combination["value"] == pytest.approx(pinned, rel=4 * combination["relative_standard_error"])
    assert not result.verdict.passed and "not determined separately" in result.verdict.reasons[0]


def test_calibrate_refuses_a_slipped_log_in_one_line_and_writes_no_study(capsys, tmp_path):
    study = load_study(TPU)
    data = static_data(truth(study, E_MPa=TRUE_E_MPA), seed=16, points=41)
    rig = tmp_path / "rig_Nm.csv"
    rig.write_text(measurement_csv(dataclasses.replace(data, torque_Nmm=data.torque_Nmm / 1000)))
    out = tmp_path / "cal.toml"
    code, text, err = run(capsys, "calibrate", TPU, "--measured", str(rig), "--out", str(out),
                          "--json", str(tmp_path / "cal.json"))
    assert code == 1 and not out.exists()
    (line,) = error_lines(err)
    assert line.startswith("error: calibration refused: the torque looks logged in N*m, not N*mm (x 1000)")
    assert "VERDICT: FAIL" in text and "AT BOUND" in text and "written to" not in text
    document = json.loads((tmp_path / "cal.json").read_text())
    assert document["verdict"]["passed"] is False and document["output"] is None
    assert document["verdict"]["slip_factor"] == 1000.0
    code, text, err = run(capsys, "calibrate", TPU, "--measured", str(rig), "--out", str(out), "--force")
    assert code == 0 and out.exists()
    assert "warning: calibration refused but written (--force)" in err
    assert "REFUSED by the fit check" in out.read_text().splitlines()[0]
