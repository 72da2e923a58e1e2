"""The FMU in fmpy reproduces the Rust CLI's case study (Sec. 4), with and
without the dynamics, and handles a stop time off the step grid and the pilot's
command fed as an input signal."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import CLI_COLUMNS, DYN_COLUMNS, SCHEMES, TAU_COLUMNS


def simulate(unzipdir, scheme, dynamics, output=None, **kw):
    return simulate_fmu(
        str(unzipdir),
        start_values={"scheme": scheme, "dynamics": dynamics},
        output=output or list(CLI_COLUMNS),
        **kw,
    )


@pytest.mark.parametrize("scheme", SCHEMES)
def test_kinematics_only_reproduces_the_cli_case_study(unzipdir, cli_results, scheme):
    res = simulate(unzipdir, scheme, False, output_interval=0.01)
    cli = cli_results(scheme)
    # Common time points: every 10th CLI row (1 ms steps, 10 ms communication).
    ref = cli[::10]
    assert len(res) == len(ref) == 1201
    np.testing.assert_allclose(res["time"], ref["time"], rtol=0, atol=1e-12)
    for fmu_name, cli_name in CLI_COLUMNS.items():
        err = np.max(np.abs(res[fmu_name] - ref[cli_name]))
        assert err <= 1e-9, f"{scheme}: {fmu_name} differs from the CLI's {cli_name} by {err:g}"


@pytest.mark.parametrize("scheme", SCHEMES)
def test_dynamic_loop_reproduces_the_cli_closed_loop(unzipdir, cli_results, scheme):
    names = list(DYN_COLUMNS) + list(TAU_COLUMNS) + ["error.arm.q[2]"]
    res = simulate(unzipdir, scheme, True, output=names, output_interval=0.01)
    cli = cli_results(scheme, dynamics=True)
    # The CLI records 12000 steps from t = 0 to 11.999 s.
    ref = cli[::10]
    assert len(ref) == 1200
    fmu = res[:1200]
    np.testing.assert_allclose(fmu["time"], ref["time"], rtol=0, atol=1e-12)
    for fmu_name, cli_name in DYN_COLUMNS.items():
        err = np.max(np.abs(fmu[fmu_name] - ref[cli_name]))
        assert err <= 1e-9, f"{scheme}: {fmu_name} differs from the CLI's {cli_name} by {err:g}"
    last_step = cli[9::10]
    for fmu_name, cli_name in TAU_COLUMNS.items():
        err = np.max(np.abs(res[fmu_name][1:] - last_step[cli_name]))
        assert err <= 1e-9 * (1 + np.max(np.abs(last_step[cli_name]))), f"{scheme}: {fmu_name} by {err:g}"
    np.testing.assert_allclose(fmu["error.arm.q[2]"], ref["q2"] - ref["q2_act"], rtol=0, atol=1e-12)


def test_default_experiment_of_the_model_description_runs(unzipdir, md):
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 12.0, 0.01)
    default = simulate_fmu(str(unzipdir))  # dexterous-strict, with the dynamics
    assert default["time"][-1] == 12.0
    for n in default.dtype.names:
        assert np.all(np.isfinite(default[n])), n
    # The paper's setting (the default before dexterous-strict): Eq. 19 as
    # printed in the dynamic loop. Its reference chatters and saturates the
    # thrusters; the trajectory is not tracked (see the demo's figures).
    res = simulate_fmu(str(unzipdir), start_values={"scheme": "dexterous"})  # fmpy picks its own output interval
    assert res["time"][-1] == 12.0
    for n in res.dtype.names:
        assert np.all(np.isfinite(res[n])), n
    assert np.max(np.abs(res["tau_x"])) >= 2900.0
    kin = simulate_fmu(str(unzipdir), start_values={"dynamics": False, "scheme": "dexterous"})
    assert np.max(kin["ee.error"]) < 1e-6


def test_stop_time_off_the_step_grid_is_reached_exactly(unzipdir, cli_results):
    scheme = "robust-task-priority"
    stop = 1.2345
    res = simulate(unzipdir, scheme, False, stop_time=stop, output_interval=0.01)
    assert res["time"][-1] == stop
    cli = cli_results(scheme)
    # Every point but the last is on the 1 ms grid and equals the CLI.
    for fmu_name, cli_name in CLI_COLUMNS.items():
        np.testing.assert_allclose(res[fmu_name][:-1], cli[cli_name][: 10 * (len(res) - 1) : 10], rtol=0, atol=1e-9)
    # The last one is a shortened internal step: between the CLI's 1.234 and
    # 1.235 s rows, where the motion is smooth.
    i = 1234
    assert cli["time"][i] == pytest.approx(1.234) and cli["time"][i + 1] == pytest.approx(1.235)
    for fmu_name in ["vehicle.x", "arm.q[1]", "arm.q[2]", "arm.q[3]", "ee.x", "ee.y", "rho"]:
        c = CLI_COLUMNS[fmu_name]
        interp = 0.5 * (cli[c][i] + cli[c][i + 1])
        assert abs(res[fmu_name][-1] - interp) < 1e-6, fmu_name
    assert res["ee.error"][-1] < 1e-6


def pilot_signal():
    """Hold for 1 s, then move the end-effector 0.6 m left and 0.3 m up in 3 s
    on a smooth (zero end velocity) profile, then hold: position and velocity
    columns agree, sampled at the communication points."""
    x0, y0 = 3.0, 3.0**0.5
    dx, dy, t1, T = -0.6, 0.3, 1.0, 3.0
    t = np.round(np.arange(0.0, 6.0 + 1e-9, 0.01), 10)
    tau = np.clip((t - t1) / T, 0.0, 1.0)
    s = tau * tau * (3 - 2 * tau)
    ds = 6 * tau * (1 - tau) / T
    sig = np.zeros(len(t), dtype=[(n, np.float64) for n in ("time", "cmd.x", "cmd.y", "cmd.vx", "cmd.vy")])
    sig["time"], sig["cmd.x"], sig["cmd.y"] = t, x0 + dx * s, y0 + dy * s
    sig["cmd.vx"], sig["cmd.vy"] = dx * ds, dy * ds
    return sig, (x0 + dx, y0 + dy)


@pytest.mark.parametrize("dynamics, bound", [(False, 1e-3), (True, 1e-2)])
def test_pilot_command_moves_the_end_effector_where_it_says(unzipdir, dynamics, bound):
    signal, goal = pilot_signal()
    res = simulate_fmu(
        str(unzipdir),
        start_values={"external_reference": True, "dynamics": dynamics, "scheme": "dexterous-strict"},
        input=signal,
        stop_time=6.0,
        output_interval=0.01,
        output=["ee.x", "ee.y", "ee.x_ref", "ee.y_ref", "ee.error", "vehicle.x", "vehicle.y"],
    )
    t = res["time"]
    # The reference is the command: fmpy reads the outputs after a step,
    # before it sets the next command, so the reference there is the last
    # command extrapolated over the step (off by a h^2 / 2 = 2e-5 m at most).
    np.testing.assert_allclose(res["ee.x_ref"], np.interp(t, signal["time"], signal["cmd.x"]), atol=5e-5)
    np.testing.assert_allclose(res["ee.y_ref"], np.interp(t, signal["time"], signal["cmd.y"]), atol=5e-5)
    # Tracked closely while it moves (the plant within millimetres: the
    # command's velocity steps every 10 ms), and reached at the end.
    assert np.max(res["ee.error"]) < bound
    assert res["ee.x"][-1] == pytest.approx(goal[0], abs=1e-6)
    assert res["ee.y"][-1] == pytest.approx(goal[1], abs=1e-6)
    # Before the pilot moves, nothing moves.
    still = t < 1.0
    assert np.max(np.abs(res["ee.x"][still] - 3.0)) < 1e-9


def test_without_external_reference_the_command_is_ignored(unzipdir):
    signal, _ = pilot_signal()
    a = simulate_fmu(str(unzipdir), input=signal, stop_time=3.0, output_interval=0.01, output=["ee.x"])
    b = simulate_fmu(str(unzipdir), stop_time=3.0, output_interval=0.01, output=["ee.x"])
    np.testing.assert_array_equal(a["ee.x"], b["ee.x"])
