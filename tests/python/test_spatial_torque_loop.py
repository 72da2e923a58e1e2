"""The spatial compositions that `urvm fmu --robot robots/bluerov2_heavy_alpha5.urdf
--tip tool` writes beside the FMUs, in libcosim (the Open Simulation Platform's
engine, through libcosimpy), loaded from their OspSystemStructure.xml as
written, at the spatial case study's 10 ms communication step:

* urvm_spatial_torque_loop_osp/: urvm_spatial_torque_controller.fmu (resolver,
  spatial computed torque, thrust allocation) and urvm_spatial_plant.fmu wired
  by name (the plant's pose, joints, twist and joint rates into the
  controller; the controller's thrust[k] and arm.tau[i] into the plant). The
  composed run must equal to 1e-9 the same two FMUs stepped by hand in fmpy
  with the delay libcosim's fixed-step algorithm has (each sees the other's
  outputs of the previous communication point; the plant's initial outputs
  reach the controller, the controller's zero outputs the plant). That loop is
  in turn held bit for bit to the monolithic sampled loop on the Rust types
  alone (SpatialController + SpatialPlant, no FMI) by
  tests/spatial_torque_loop.rs, so the chain libcosim = by hand = monolithic
  is closed; the tool reaches the pilot's command.
* urvm_spatial_velocity_loop_osp/: the kinematic controller and the plant
  with joint_mode = velocity (set by the file): the plant's joints follow the
  controller's reference joints.

Also fmpy's validation and fmutool's check of the torque-level controller,
and its FMU states round-tripping bit for bit in fmpy.
"""

from __future__ import annotations

import pathlib
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import extract
from fmpy.validation import validate_fmu

from fmu_host import ROOT, Host

sys.path.insert(0, str(ROOT / "scripts"))
from cosim_masters import osp_connections, run_osp  # noqa: E402

URVM = ROOT / "target" / "release" / "urvm"
URDF = ROOT / "robots" / "bluerov2_heavy_alpha5.urdf"
HYDRO = ROOT / "robots" / "bluerov2_heavy_alpha5.hydro.xml"
FMU_DIR = ROOT / "fmu"
KINEMATIC = FMU_DIR / "urvm_spatial_controller.fmu"
TORQUE = FMU_DIR / "urvm_spatial_torque_controller.fmu"
PLANT = FMU_DIR / "urvm_spatial_plant.fmu"
TORQUE_OSP = FMU_DIR / "urvm_spatial_torque_loop_osp" / "OspSystemStructure.xml"
VELOCITY_OSP = FMU_DIR / "urvm_spatial_velocity_loop_osp" / "OspSystemStructure.xml"
POSE = ["x", "y", "z", "qw", "qx", "qy", "qz"]
NU = ["u", "v", "w", "p", "q", "r"]
JOINTS = 4
THRUSTERS = 8
H, STOP = 0.01, 3.0
STATE = (
    [f"vehicle.{n}" for n in POSE]
    + [f"arm.q[{i}]" for i in range(1, JOINTS + 1)]
    + [f"nu.{n}" for n in NU]
    + [f"arm.dq[{i}]" for i in range(1, JOINTS + 1)]
)
COMMAND = [f"thrust[{k}]" for k in range(1, THRUSTERS + 1)] + [f"arm.tau[{i}]" for i in range(1, JOINTS + 1)]
# The allocation of the master comparison: the common scale, whose thrusts are a
# continuous function of the wrench. The box optimum's least-weighted-norm
# refinement can stop at a thruster's bound instead of the optimum: on this loop
# a perturbation of 1e-13 between the two masters' plant states moves four
# thrusts by 7.19 N along a redundant direction (same wrench; thrust norms^2
# 1875 vs 1668), so it cannot serve a 1e-9 comparison until that is mended.
CONTINUOUS = {"allocation": "common-scale"}
# The pilot's command relative to the tool's start (m, NED).
OFFSET = {"cmd.x": 0.15, "cmd.y": 0.1, "cmd.z": 0.1}


@pytest.fixture(scope="module")
def fmus() -> None:
    files = (KINEMATIC, TORQUE, PLANT, TORQUE_OSP, VELOCITY_OSP)
    if not all(f.exists() for f in files):
        subprocess.run(
            [str(URVM), "fmu", "--robot", str(URDF), "--tip", "tool", "--out", str(KINEMATIC)],
            check=True,
            cwd=ROOT,
            capture_output=True,
        )
    for f in files:
        assert f.exists(), f


@pytest.fixture(scope="module")
def command(fmus, tmp_path_factory) -> dict[str, float]:
    """The pilot's command: OFFSET from the start values of cmd.* (the tool at
    the plant's start: vehicle at the origin, level, joints mid-range)."""
    d = tmp_path_factory.mktemp("torque_md")
    extract(str(TORQUE), str(d))
    h = Host(d)
    try:
        return {n: float(h.var[n].start) + dx for n, dx in OFFSET.items()}
    finally:
        h.free()


def test_fmpy_validation_and_fmutool_check_pass(fmus):
    assert validate_fmu(str(TORQUE)) == []
    fmutool = pathlib.Path(sys.executable).parent / "fmutool"
    p = subprocess.run([str(fmutool), "-input", str(TORQUE), "-check"], capture_output=True, text=True)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "compliant with FMI-2.0" in out, out
    assert "ERROR" not in out, out
    with zipfile.ZipFile(TORQUE) as z:
        assert "binaries/linux64/urvm_spatial_torque_controller.so" in z.namelist()
        assert z.read("resources/bluerov2_heavy_alpha5.urdf") == URDF.read_bytes()
        assert z.read("resources/bluerov2_heavy_alpha5.hydro.xml") == HYDRO.read_bytes()


def test_the_ssp_files_carry_the_fmus_and_the_plants_modes(fmus):
    """Each SSP holds its SSD and the two FMUs as packed; the velocity loop's
    parameter set (and its OSP file) puts the plant's joints on the servos."""
    import xml.etree.ElementTree as ET

    ssv = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
    for name, controller, joint_mode in (
        ("urvm_spatial_torque_loop", TORQUE, "torque"),
        ("urvm_spatial_velocity_loop", KINEMATIC, "velocity"),
    ):
        with zipfile.ZipFile(FMU_DIR / f"{name}.ssp") as z:
            assert z.read(f"resources/{controller.name}") == controller.read_bytes()
            assert z.read("resources/urvm_spatial_plant.fmu") == PLANT.read_bytes()
            root = ET.fromstring(z.read("SystemStructure.ssd"))
        params = {p.get("name"): p for p in root.iter(f"{ssv}Parameter")}
        assert params["plant.joint_mode"].find(f"{ssv}String").get("value") == joint_mode
        osp = (FMU_DIR / f"{name}_osp" / "OspSystemStructure.xml").read_text()
        assert f'<InitialValue variable="joint_mode"><String value="{joint_mode}"/>' in osp


def by_hand(command, tmp_path) -> np.ndarray:
    """The two FMUs stepped side by side in fmpy, the outputs exchanged after
    each step (libcosim's order); the plant's state after each step."""
    dirs = []
    for f in (TORQUE, PLANT):
        d = tmp_path / f.stem
        extract(str(f), str(d))
        dirs.append(d)
    c, p = Host(dirs[0]).start(command), Host(dirs[1]).start()
    try:
        rows = []
        state, cmd = p.get(STATE), c.get(COMMAND)
        for k in range(round(STOP / H)):
            for n, v in zip(STATE, state):
                c.set(n, v)
            for n, v in zip(COMMAND, cmd):
                p.set(n, v)
            t = k * H
            c.slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            p.slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            state, cmd = p.get(STATE), c.get(COMMAND)
            rows.append(np.concatenate([state, cmd]))
        return np.array(rows)
    finally:
        c.free()
        p.free()


def test_libcosim_torque_loop_from_the_osp_file_equals_the_loop_by_hand(fmus, command, tmp_path):
    wired = {(a, va, b, vb) for a, va, b, vb in osp_connections(TORQUE_OSP)}
    want = {("plant", n, "controller", n) for n in STATE} | {("controller", n, "plant", n) for n in COMMAND}
    assert wired == want, sorted(wired ^ want)
    extra = ["tool.x", "tool.y", "tool.z"]
    diag = ["tool_error", "thrusters_saturated", "wrench_error"]
    out = run_osp(
        TORQUE_OSP,
        H,
        STOP,
        {"plant": STATE + extra, "controller": COMMAND + diag},
        tmp_path / "osp",
        initial={"controller": {**command, **CONTINUOUS}},
    )
    lp, lc = out["plant"], out["controller"]
    assert len(lp) == round(STOP / H)
    for a in (lp, lc):
        for n in a.dtype.names:
            assert np.all(np.isfinite(a[n])), n
    mine = by_hand({**command, **CONTINUOUS}, tmp_path)
    theirs = np.column_stack([lp[n] for n in STATE] + [lc[n] for n in COMMAND])
    diff = float(np.max(np.abs(mine - theirs)))
    print(f"\nmax |libcosim - by hand| over {len(lp)} steps of {H} s: {diff:.3g}")
    assert diff <= 1e-9, diff
    # The loop acts: the tool goes to the command (0.206 m away at the start)
    # and the thrusters work.
    tool = np.column_stack([lp[n] for n in extra])
    target = np.array([command[n] for n in ("cmd.x", "cmd.y", "cmd.z")])
    start_err = float(np.linalg.norm(tool[0] - target))
    end_err = float(np.linalg.norm(tool[-1] - target))
    print(f"tool error: {start_err:.4g} m after the first step, {end_err:.3g} m at {STOP} s")
    assert end_err < 0.1 * start_err, (start_err, end_err)
    assert abs(lc["tool_error"][-1] - np.linalg.norm(tool[-2] - target)) < 1e-9
    assert np.max(np.abs(np.column_stack([lc[n] for n in COMMAND[:THRUSTERS]]))) > 0.1


def test_libcosim_velocity_loop_from_the_osp_file_moves_the_arm_with_the_reference(fmus, tmp_path):
    joints = [f"arm.q[{i}]" for i in range(1, JOINTS + 1)]
    qref = [f"arm.q_ref[{i}]" for i in range(1, JOINTS + 1)]
    rates = [f"arm.dq_ref[{i}]" for i in range(1, JOINTS + 1)]
    out = run_osp(
        VELOCITY_OSP,
        H,
        STOP,
        {"plant": joints + ["vehicle.z"], "controller": qref + rates},
        tmp_path / "osp",
        initial={"controller": {"cmd.vx": 0.05, "cmd.vz": -0.02}},
    )
    lp, lc = out["plant"], out["controller"]
    plant_q = np.column_stack([lp[n] for n in joints])
    ref_q = np.column_stack([lc[n] for n in qref])
    # joint_mode = velocity comes from the file: the ideal servos integrate
    # the joint-rate references as the controller integrates x_d.
    assert np.max(np.abs(plant_q - ref_q)) <= 1e-12, np.max(np.abs(plant_q - ref_q))
    assert np.max(np.abs(lc["arm.dq_ref[1]"])) > 1e-4
    assert np.max(np.abs(plant_q[-1] - plant_q[0])) > 1e-3


def test_fmu_states_round_trip_bit_for_bit(fmus, command, tmp_path):
    d = tmp_path / "torque"
    extract(str(TORQUE), str(d))
    h = Host(d).start(command)
    try:
        h.set("nu.u", 0.05)
        h.set("vehicle.z", 0.02)
        h.assert_states_round_trip(10, 10, H, COMMAND + ["tool_error", "rho"])
    finally:
        h.free()
