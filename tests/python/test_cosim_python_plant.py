"""The controller FMU in front of a plant that is not ours: the URVM written in
plain Python (tests/python/urvm_capi.py: RK4 in numpy over Eq. 21's right-hand
side from liburvm's C API), driven through fmpy's low-level FMU2Slave by a
master loop written here. Nothing about urvm_plant.fmu is assumed: the
controller only sees numbers on its inputs.

The loop has libcosim's semantics (step both side by side, exchange after the
step: the command of the tick at t_k acts over [t_k+1, t_k+2]), so it must
also land where the composed libcosim run lands."""

from __future__ import annotations

import shutil
import sys

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmu_host import ROOT
from urvm_capi import PythonPlant

sys.path.insert(0, str(ROOT / "scripts"))
from cosim_masters import monolithic, plant_outputs, run_osp, tau_outputs  # noqa: E402

CONTROLLER = ROOT / "fmu" / "urvm_controller.fmu"
OSP = ROOT / "fmu" / "urvm_loop_osp" / "OspSystemStructure.xml"
URVM = ROOT / "target" / "release" / "urvm"
N_LINKS = 3
STATE = plant_outputs(N_LINKS)[: 2 * (3 + N_LINKS)]  # q then q', the controller's inputs
TAU = tau_outputs(N_LINKS)
STOP = 12.0


def end_effector(q: np.ndarray, r=1.0, links=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Planar forward kinematics (Sec. 4, Fig. 2), written out here."""
    x, y, psi = q[:3]
    px, py = x + r * np.cos(psi), y + r * np.sin(psi)
    angle = psi
    for qi, li in zip(q[3:], links):
        angle += qi
        px, py = px + li * np.cos(angle), py + li * np.sin(angle)
    return np.array([px, py])


def python_plant_loop(h: float, tmp_path):
    md = read_model_description(str(CONTROLLER))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(CONTROLLER), str(tmp_path / "controller"))
    ctrl = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzip,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="controller",
    )
    ctrl.instantiate()
    ctrl.setupExperiment(startTime=0.0)
    ctrl.enterInitializationMode()
    ctrl.exitInitializationMode()
    state_vr = [vr[n] for n in STATE]
    tau_vr = [vr[n] for n in TAU]
    ref_vr = [vr["ee.x_ref"], vr["ee.y_ref"]]
    rows = []
    with PythonPlant() as plant:
        tau = np.zeros(plant.n)  # the controller's outputs before its first tick
        steps = round(STOP / h)
        for k in range(steps):
            t = k * h
            ctrl.setReal(state_vr, list(plant.q) + list(plant.qd))
            ctrl.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            plant.step(tau, h)
            tau = np.array(ctrl.getReal(tau_vr))
            ref = ctrl.getReal(ref_vr)
            rows.append((t + h, *plant.q, *plant.qd, *end_effector(plant.q), *ref))
    ctrl.terminate()
    ctrl.freeInstance()
    shutil.rmtree(unzip, ignore_errors=True)
    names = ["time", *STATE, "ee.x", "ee.y", "ee.x_ref", "ee.y_ref"]
    return np.array(rows, dtype=[(n, float) for n in names])


@pytest.fixture(scope="module")
def fmus(fmu_path):
    assert CONTROLLER.exists() and OSP.exists(), "run ./target/release/urvm fmu"


def test_controller_fmu_drives_a_python_plant_and_the_loop_converges(fmus, tmp_path):
    h = 1e-2
    res = python_plant_loop(h, tmp_path)
    mono = monolithic(URVM, 1e-3, tmp_path / "ref.csv")
    # The pilot's command, at the same times (the controller samples the
    # trajectory at its tick; compare with the trajectory itself).
    t_ref = np.round(mono["time"] / 1e-9).astype(np.int64)
    idx = np.searchsorted(t_ref, np.round(res["time"] / 1e-9).astype(np.int64))
    ok = idx < len(mono)
    err = np.hypot(res["ee.x"][ok] - mono["xe_ref"][idx[ok]], res["ee.y"][ok] - mono["ye_ref"][idx[ok]])
    print(f"\nPython plant, 10 ms: end-effector error max {err.max():.3g} m, final {err[-1]:.3g} m")
    assert np.all(np.isfinite(err))
    assert err.max() < 1e-3
    assert err[-1] < 1e-6
    # At rest at the end of the 2 s hold.
    assert np.max(np.abs([res[n][-1] for n in STATE[3 + N_LINKS:]])) < 1e-2


def test_python_plant_loop_lands_where_the_composed_libcosim_run_lands(fmus, tmp_path):
    h = 1e-2
    res = python_plant_loop(h, tmp_path)
    lc = run_osp(OSP, h, STOP, {"plant": STATE}, tmp_path / "osp")["plant"]
    assert len(lc) == len(res)
    diff = max(float(np.max(np.abs(res[n] - lc[n]))) for n in STATE)
    print(f"\nPython plant vs urvm_plant.fmu in libcosim, 10 ms: max state difference {diff:.3g}")
    # Two RK4 implementations of the same dynamics: round-off apart.
    assert diff < 1e-8, diff
