"""issue 12, point 7: a force bias of a device fixed in the cell (``load_bias``, base frame) and
link compliance (``link``: upper arm and forearm as elastic beams) — found first on random
sizes and seeds, their physics, and what they can be confused with."""

import json
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from robopp.loop import fit_model, predict
from robopp.robot.kinematics import _arm_frames, fk
from robopp.robot.profile import load_profile
from robopp.stiffness import ArmModel, build_data, calibrate, parse_measurements, simulate_measurements
from robopp.stiffness.effects import (Coupling, JointCompliance, LinkCompliance, LoadBias, SensorBias,
                                      link_frames)

NOISE = 1e-5
NOISE_3D = np.sqrt(3.0) * NOISE


@pytest.mark.parametrize("effects", [("load_bias",), ("link",), ("load_bias", "backlash")], ids="+".join)
def test_found_first_on_19_of_20_random_seeds_and_the_error_falls_to_the_noise(mh80, arm, effects):
    good, ratios = 0, []
    for seed in range(20):
        sim = simulate_measurements(mh80, effects=effects, noise=NOISE, seed=seed, configs=30,
                                    force_range=(300.0, 1000.0), random_sizes=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report = calibrate(sim.measurements, arm, mh80.stiffness, seed=seed).report
        ratios.append(report.rms_after / NOISE_3D)
        good += (report.effects_added[:1] != () and report.effects_added[0] in effects
                 and set(effects) <= set(report.effects_added) and report.rms_after <= 1.5 * NOISE_3D)
    assert good >= 19, f"{good}/20; after / noise: {np.round(ratios, 2)}"


def test_load_bias_is_the_device_force_minus_a_base_frame_bias_and_is_recovered(mh80, arm):
    truth = np.array([-30.0, 20.0, 45.0])
    sim = simulate_measurements(mh80, effects=("load_bias",), noise=0.0, seed=5, configs=12,
                                truth={"load_bias": truth})
    exact = simulate_measurements(mh80, noise=0.0, seed=5, configs=12)
    np.testing.assert_allclose(exact.measurements.wrench[:, :3] - sim.measurements.wrench[:, :3],
                               np.broadcast_to(truth, (sim.measurements.n, 3)), atol=1e-9)
    np.testing.assert_allclose(sim.measurements.deflection, exact.measurements.deflection, atol=1e-15)
    data = build_data(sim.measurements, arm, sigma_translation=1e-5, sigma_rotation=5e-5)
    prior = 1 / mh80.stiffness
    fit = fit_model([JointCompliance(prior), LoadBias(prior)], data)
    np.testing.assert_allclose(fit.block("load_bias"), truth, rtol=1e-4)
    # a sensor bias (flange frame) does not fit it: the tool turns between the poses
    wrong = fit_model([JointCompliance(prior), SensorBias(prior)], data)
    assert wrong.rms_train > 100 * fit.rms_train + 1e-7


def test_load_and_sensor_bias_are_one_term_when_the_tool_never_turns(mh80, arm):
    # one flange orientation throughout: R b is a constant base-frame force, so the two biases
    # are the same term (LoadBias's identifiability statement)
    rng = np.random.default_rng(3)
    theta = np.zeros((24, 6))
    theta[:, 1] = np.radians(rng.uniform(0, 40, 24))
    theta[:, 2] = np.radians(rng.uniform(40, 80, 24))
    theta[:, 4] = np.radians(150.0) - theta[:, 1] - theta[:, 2]    # OPW: R = Ry(θ2 + θ3 + θ5), held
    q = mh80.kinematics.q_from_theta(theta)
    R = arm.flange_rotation(q)
    assert np.allclose(R, R[0], atol=1e-9)
    sim = simulate_measurements(mh80, noise=0.0, seed=1, configs=24)
    meas = sim.measurements.take(np.arange(24))
    meas = type(meas)(q=q, wrench=meas.wrench, deflection=meas.deflection, has_moment=True, has_rotation=True,
                      t=meas.t, set_label=None, line=meas.line, source="fixed-tool")
    data = build_data(meas, arm, sigma_translation=1e-5, sigma_rotation=5e-5)
    prior = 1 / mh80.stiffness
    c = np.full(6, 1e-6)
    params = {"joint": c, "sensor_bias": np.zeros(3), "load_bias": np.zeros(3)}
    sensor = SensorBias(prior).evaluate(data, params, np.zeros(len(data.y)), {})[1]["sensor_bias"]
    load = LoadBias(prior).evaluate(data, params, np.zeros(len(data.y)), {})[1]["load_bias"]
    np.testing.assert_allclose(sensor, load @ R[0], rtol=1e-9, atol=1e-12 * np.abs(load).max())


def test_link_frames_are_the_arm_s_own_read_from_its_jacobian():
    for robot, tcp in (("mh80", [0.05, 0.02, 0.2]), ("lrmate200ic", [0.0, 0.0, 0.1])):
        profile = load_profile(robot)
        kin = profile.kinematics
        q = np.random.default_rng(0).uniform(-1.2, 1.2, (7, 6))
        ends, R, length = link_frames(ArmModel.from_profile(profile, np.array(tcp)).jacobian(q))
        p2, p3, pc, R0c, _, _ = _arm_frames(kin, kin.theta_from_q(q))
        T = fk(kin, q)
        p_tcp = T[:, :3, 3] + T[:, :3, :3] @ np.array(tcp)
        np.testing.assert_allclose(ends[:, 0], p_tcp - p3, atol=1e-12)
        np.testing.assert_allclose(ends[:, 1], p_tcp - pc, atol=1e-12)
        np.testing.assert_allclose(length[:, 0], kin.c2, rtol=1e-12)
        np.testing.assert_allclose(length[:, 1], np.hypot(kin.c3, kin.a2), rtol=1e-12)
        np.testing.assert_allclose(np.einsum("nlij,nlik->nljk", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
        np.testing.assert_allclose(np.abs(np.einsum("ni,ni->n", R[:, 0, :, 1], R0c[:, :, 1])), 1.0, atol=1e-12)


def test_a_link_bends_as_a_cantilever_under_a_force_at_its_end():
    # the upper arm's sideways mode, a force along the J2 axis through the J3 axis point: F L^3/3EI
    # sideways and F L^2/2EI about the link's z; no other deflection
    B = LinkCompliance.basis("bend", 2, 0.87)
    e, force = 2e-7, 500.0                              # e = L / EI [rad/(N·m)]
    d = e * B @ np.array([0.0, force, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(d, [0.0, e * force * 0.87 ** 2 / 3, 0.0, 0.0, 0.0, e * force * 0.87 / 2])
    # and a moment turns the end by e M, moving it by e M L / 2
    d = e * LinkCompliance.basis("bend", 1, 1.0) @ np.array([0.0, 0.0, 0.0, 0.0, 300.0, 0.0])
    np.testing.assert_allclose(d, [0.0, 0.0, -e * 150.0, 0.0, e * 300.0, 0.0])
    np.testing.assert_allclose(LinkCompliance.basis("torsion", 0, 1.0), np.diag([0, 0, 0, 1.0, 0, 0]))


def test_the_upper_arm_s_in_plane_bending_is_joint_compliance_and_coupling(mh80, arm):
    # why the library leaves it out: its deflection lies in the span of the J2, J3 columns and
    # their coupling, at every pose and load
    sim = simulate_measurements(mh80, noise=0.0, seed=2, configs=20)
    data = build_data(sim.measurements, arm, sigma_translation=1e-5, sigma_rotation=5e-5)
    link = LinkCompliance(1 / mh80.stiffness)
    Je, length = link.spring_jacobians(data)
    from robopp.stiffness.compliance import compliance_deflection

    in_plane = compliance_deflection(Je[:, 0], link.basis("bend", 1, length[0]), data.wrench).reshape(-1)
    span = np.column_stack([JointCompliance().columns(data).reshape(-1, 6), Coupling().columns(data).reshape(-1, 5)])
    coef, *_ = np.linalg.lstsq(span, in_plane, rcond=None)
    assert np.linalg.norm(span @ coef - in_plane) < 1e-9 * np.linalg.norm(in_plane)
    # the modes the library keeps are not in that span
    kept = link.columns(data).reshape(-1, 5)
    for j in range(5):
        coef, *_ = np.linalg.lstsq(span, kept[:, j], rcond=None)
        assert np.linalg.norm(span @ coef - kept[:, j]) > 0.05 * np.linalg.norm(kept[:, j]), link.param_names[j]


def test_link_parameters_are_recovered_and_the_joints_stay_right(mh80, arm):
    sim = simulate_measurements(mh80, effects=("link",), noise=0.0, seed=4, configs=25, random_sizes=True)
    data = build_data(sim.measurements, arm, sigma_translation=1e-5, sigma_rotation=5e-5)
    model = [JointCompliance(1 / mh80.stiffness), LinkCompliance(1 / mh80.stiffness)]
    fit = fit_model(model, data)
    np.testing.assert_allclose(fit.block("link"), sim.effects["link"], rtol=1e-6)
    np.testing.assert_allclose(1 / fit.block("joint"), mh80.stiffness, rtol=1e-6)
    assert np.allclose(predict(model, data, fit.params), data.y, atol=1e-12)


def test_simulate_stiffness_writes_load_bias_and_link_data_that_calibrate_reads(tmp_path, mh80):
    from robopp.cli import RobotppGroup
    from robopp.cli.calibrate import calibrate as calibrate_command
    from robopp.cli.simulate import simulate

    main = RobotppGroup()
    main.add_command(calibrate_command)
    main.add_command(simulate)
    out = tmp_path / "m.csv"
    result = CliRunner().invoke(main, ["simulate", "stiffness", "--robot", "mh80", "--effect", "load_bias,link",
                                       "--configs", "12", "--seed", "3", "--random-sizes", "-o", str(out)])
    assert result.exit_code == 0, result.output
    text = out.read_text()
    assert "load-cell bias (base frame)" in text and "link compliance" in text
    meas = parse_measurements(text, mh80)
    assert meas.n == 36 and meas.has_rotation
    report = tmp_path / "r.json"
    result = CliRunner().invoke(main, ["calibrate", str(out), "--robot", "mh80", "--report", str(report)])
    assert result.exit_code == 0, result.output
    assert "(3-D)" in result.output and "per axis after" in result.output and "rotation (3-D)" in result.output
    payload = json.loads(report.read_text())
    assert payload["rms_rot_after_mrad"] is not None and payload["rms_definition"]
