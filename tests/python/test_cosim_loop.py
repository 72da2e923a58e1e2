"""The controller FMU and the plant FMU composed in masters that nobody in
this project wrote, against the monolithic loop with the same semantics.

* libcosim (the master of record) loads fmu/urvm_loop_osp/OspSystemStructure.xml
  as `urvm fmu` wrote it (every parameter an initial value, the controller's
  inputs connected to the plant's outputs of the same name and vice versa).
  Its fixed-step algorithm steps both FMUs side by side and transfers the
  outputs after every step, so the controller's tick at t_k sees the plant at
  t_k and the plant applies that command over [t_k+1, t_k+2] (tau = 0 over the
  first step: the controller's outputs before its first tick). That is
  `urvm simulate --dynamics --sampled H --delay 1`, which the composed run
  must equal to 1e-9.
* fmpy's SSP master (fmpy.ssp.simulation.simulate_ssp) on fmu/urvm_loop.ssp
  steps the components the same way but starts every connector at 0 and never
  transfers the outputs after initialization: the controller's first tick sees
  a plant at the origin with every joint at 0. With exactly that start forced
  in libcosim (every connected input overridden to 0 over the first step), the
  two masters agree; without it the runs differ from the first tick on.
* The scheme, a String parameter (libcosim ignores Enumerations), is set in
  libcosim: two schemes give two different runs, each its monolithic twin.
"""

from __future__ import annotations

import sys
import numpy as np
import pytest

from fmu_host import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
from cosim_masters import (  # noqa: E402
    fmpy_ssp,
    monolithic,
    monolithic_columns,
    on_common_times,
    plant_outputs,
    run_osp,
    tau_outputs,
)

URVM = ROOT / "target" / "release" / "urvm"
FMU_DIR = ROOT / "fmu"
OSP = FMU_DIR / "urvm_loop_osp" / "OspSystemStructure.xml"
SSP = FMU_DIR / "urvm_loop.ssp"
N_LINKS = 3
STOP = 12.0
PLANT = plant_outputs(N_LINKS)
TAU = tau_outputs(N_LINKS)
CONTROLLER = TAU + ["rho", "ee.x_ref", "ee.y_ref"]


@pytest.fixture(scope="module")
def structure(fmu_path):
    # `urvm fmu` (run by scripts/test.sh, or by the fmu_path fixture) writes
    # the component FMUs and the structure files beside fmu/urvm.fmu.
    for f in (OSP, SSP, FMU_DIR / "urvm_controller.fmu", FMU_DIR / "urvm_plant.fmu"):
        assert f.exists(), f"{f} missing: run ./target/release/urvm fmu"
    return OSP


def composed(structure, work, h, **kw):
    return run_osp(structure, h, STOP, {"plant": PLANT, "controller": CONTROLLER}, work / f"osp-{h:g}", **kw)


def max_state_difference(run, mono) -> tuple[float, str]:
    a, b = on_common_times(run, mono)
    assert len(a) >= round(STOP / 0.01) - 1, len(a)
    worst, name = 0.0, ""
    for fmu_name, col in monolithic_columns(N_LINKS).items():
        d = float(np.max(np.abs(a[fmu_name] - b[col])))
        if d > worst or not name:
            worst, name = d, fmu_name
    return worst, name


def ee_error(plant_run, mono) -> np.ndarray:
    a, b = on_common_times(plant_run, mono)
    return np.hypot(a["ee.x"] - b["xe_ref"], a["ee.y"] - b["ye_ref"])


@pytest.mark.parametrize("h", [1e-3, 1e-2])
def test_libcosim_composed_loop_equals_the_monolithic_sampled_loop(structure, tmp_path, h):
    run = composed(structure, tmp_path, h)
    mono = monolithic(URVM, h, tmp_path / "mono.csv")
    worst, name = max_state_difference(run["plant"], mono)
    print(f"\nh = {h:g} s: max |composed - monolithic| = {worst:.3g} ({name})")
    assert worst <= 1e-9, f"h = {h}: {name} differs from the monolithic loop by {worst:g}"
    # The actuator command too: the controller's output after the tick at t_k
    # is what the monolithic loop applies from t_k+1 on.
    a, b = on_common_times(run["controller"], mono)
    for i, name in enumerate(TAU):
        col = ["tau_x", "tau_y", "tau_yaw"][i] if i < 3 else f"tau{i - 2}"
        d = np.max(np.abs(a[name][:-1] - b[col][:-1]))
        assert d <= 1e-9 * (1 + np.max(np.abs(b[col]))), f"{name}: {d:g}"


def test_libcosim_at_10_ms_is_stable_and_tracks(structure, tmp_path):
    run = composed(structure, tmp_path, 1e-2)
    mono = monolithic(URVM, 1e-3, tmp_path / "mono_1ms.csv")
    err = ee_error(run["plant"], mono)
    print(f"\n10 ms: end-effector error max {err.max():.3g} m, final {err[-1]:.3g} m")
    for name in PLANT:
        assert np.all(np.isfinite(run["plant"][name])), name
    # Stable: the error stays bounded and dies out in the 2 s hold.
    # (2.8e-4 m at most with dexterous-strict; the 1 ms loop: 3e-5 m.)
    assert err.max() < 1e-3, err.max()
    assert err[-1] < 1e-6, err[-1]


def test_the_scheme_is_set_in_libcosim(structure, tmp_path):
    """Two schemes, set through libcosim's initial value of the String
    parameter `scheme`, give different runs, each equal to the monolithic
    loop with that scheme."""
    runs = {}
    for scheme in ("robust-task-priority", "dexterous-strict"):
        work = tmp_path / scheme
        runs[scheme] = composed(structure, work, 1e-2, initial={"controller": {"scheme": scheme}})
        mono = monolithic(URVM, 1e-2, tmp_path / f"{scheme}.csv", scheme=scheme)
        worst, name = max_state_difference(runs[scheme]["plant"], mono)
        assert worst <= 1e-9, f"{scheme}: {name} differs from the monolithic loop by {worst:g}"
    a, b = runs.values()
    # Eq. 16 stretches the arm out (rho -> 0), dexterous-strict keeps it up.
    assert np.min(a["controller"]["rho"]) < 0.05 < 1.0 < np.min(b["controller"]["rho"][1:])


@pytest.mark.parametrize("h", [1e-3, 1e-2])
def test_fmpy_ssp_master_equals_libcosim_with_its_zero_start(structure, tmp_path, h):
    # (fmpy_ssp shifts fmpy's time column to the end of each step; fmpy's
    # accumulated time takes one step past 12 s at 1 ms.)
    res = fmpy_ssp(SSP, h, STOP)
    lc = composed(structure, tmp_path, h, zero_start=True)
    plain = composed(structure, tmp_path, h)
    n = len(lc["plant"])
    assert len(res) in (n, n + 1), (len(res), n)
    np.testing.assert_allclose(res["time"][:n], lc["plant"]["time"], rtol=0, atol=1e-9)
    worst = max(float(np.max(np.abs(res[f"plant.{v}"][:n] - lc["plant"][v][:n]))) for v in PLANT)
    moved = max(float(np.max(np.abs(plain["plant"][v][:n] - lc["plant"][v][:n]))) for v in PLANT)
    print(f"\nh = {h:g} s: fmpy SSP vs libcosim with the zero start {worst:.3g}; the zero start moves the run by {moved:.3g}")
    assert worst <= 1e-9, worst
    assert moved > 1e-6, "the zero start should matter"


# Arms other than the paper's: `urvm fmu --links` builds the components and the
# OSP structure for them; libcosim composes them as for 3 links, at 1 ms. (At
# 10 ms the sampled loop of this 6-link arm is itself not well behaved: after
# about 4.5 s the joint rates reach tens of rad/s in the monolithic run as in
# the composed one, and the two, equal to 3e-10 until 4 s, part there.)
ARMS = {1: "1.5", 6: "0.6,0.6,0.5,0.5,0.4,0.4"}


@pytest.mark.parametrize("n", sorted(ARMS))
def test_libcosim_composes_the_components_of_any_arm(tmp_path, n):
    import subprocess

    links, h = ARMS[n], 1e-3
    out = tmp_path / "fmu"
    subprocess.run([str(URVM), "fmu", "--links", links, "--out-dir", str(out)], check=True, cwd=ROOT,
                   capture_output=True)
    osp = out / "urvm_loop_osp" / "OspSystemStructure.xml"
    plant = plant_outputs(n)
    run = run_osp(osp, h, STOP, {"plant": plant, "controller": tau_outputs(n)}, tmp_path / "osp")
    mono_csv = tmp_path / "mono.csv"
    subprocess.run([str(URVM), "simulate", "--dynamics", "--links", links, "--sampled", repr(h), "--delay", "1",
                    "--out", str(mono_csv), "--quiet"], check=True, cwd=ROOT)
    mono = np.genfromtxt(mono_csv, delimiter=",", names=True)
    a, b = on_common_times(run["plant"], mono)
    assert len(a) >= round(STOP / h) - 1, len(a)
    worst = max(float(np.max(np.abs(a[v] - b[c]))) for v, c in monolithic_columns(n).items())
    print(f"\nn = {n}, h = {h:g} s: max |libcosim - monolithic| = {worst:.3g}")
    assert worst <= 1e-9, worst
    for v in plant:
        assert np.all(np.isfinite(run["plant"][v])), v
