#!/usr/bin/env python3
"""The case study as a co-simulation: urvm_controller.fmu in front of
urvm_plant.fmu, composed by libcosim (the Open Simulation Platform's engine)
from fmu/urvm_loop_osp/OspSystemStructure.xml, at communication steps of 1 ms
and 10 ms, against the monolithic loop with the same semantics
(`urvm simulate --dynamics --sampled H --delay 1`: one controller tick per H on
the plant state sampled there, its command applied over the next H) and the
continuous loop of Fig. 3 (`urvm simulate --dynamics`: the controller at every
RK4 stage). Writes

    out/cosim_<H>ms.csv   the composed run (plant state, end-effector, commands)
    out/fig8_cosim.png    end-effector error (libcosim, fmpy's SSP master, the continuous
                          loop) and the composed-vs-monolithic difference

and prints the agreement table.

    .venv/bin/python scripts/cosim.py [--fmu-dir fmu] [--out out] [--urvm target/release/urvm]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from cosim_masters import (  # noqa: E402
    fmpy_ssp,
    monolithic,
    monolithic_columns,
    on_common_times,
    plant_outputs,
    run_osp,
    tau_outputs,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
STEPS = (1e-3, 1e-2)
STOP = 12.0
N_LINKS = 3
COLOR = {1e-3: "tab:blue", 1e-2: "tab:orange"}


def write_csv(res: np.ndarray, path: pathlib.Path) -> None:
    with open(path, "w") as f:
        f.write(",".join(res.dtype.names) + "\n")
        for row in res:
            f.write(",".join(repr(float(x)) for x in row) + "\n")


def merged(run: dict[str, np.ndarray]) -> np.ndarray:
    """The plant's and the controller's recorded outputs in one table."""
    p, c = run["plant"], run["controller"]
    names = list(p.dtype.names) + [n for n in c.dtype.names if n != "time"]
    out = np.zeros(len(p), dtype=[(n, float) for n in names])
    for n in p.dtype.names:
        out[n] = p[n]
    for n in c.dtype.names:
        if n != "time":
            out[n] = c[n]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu-dir", default=str(ROOT / "fmu"))
    ap.add_argument("--out", default=str(ROOT / "out"))
    ap.add_argument("--urvm", default=str(ROOT / "target" / "release" / "urvm"))
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    osp = pathlib.Path(a.fmu_dir) / "urvm_loop_osp" / "OspSystemStructure.xml"
    urvm = pathlib.Path(a.urvm)
    plant = plant_outputs(N_LINKS)
    controller = tau_outputs(N_LINKS) + ["rho", "ee.x_ref", "ee.y_ref"]
    cols = monolithic_columns(N_LINKS)

    rows = []
    curves = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        continuous = monolithic_continuous(urvm, tmp / "continuous.csv")
        for h in STEPS:
            t0 = time.perf_counter()
            run = run_osp(osp, h, STOP, {"plant": plant, "controller": controller}, tmp / f"osp{h:g}")
            wall = time.perf_counter() - t0
            write_csv(merged(run), out / f"cosim_{round(h * 1e3)}ms.csv")
            mono = monolithic(urvm, h, tmp / f"mono{h:g}.csv")
            a_, b_ = on_common_times(run["plant"], mono)
            diff = np.max([np.abs(a_[f] - b_[c]) for f, c in cols.items()], axis=0)
            ee = np.hypot(a_["ee.x"] - b_["xe_ref"], a_["ee.y"] - b_["ye_ref"])
            mono_ee = np.hypot(b_["xe_act"] - b_["xe_ref"], b_["ye_act"] - b_["ye_ref"])
            curves[h] = (a_["time"], diff, ee)
            rows.append((h, float(diff.max()), float(ee.max()), float(ee[-1]), float(mono_ee.max()), wall))
        # fmpy's SSP master on fmu/urvm_loop.ssp: the same stepping, but every
        # connector starts at 0, so the controller's first tick sees the arm
        # stretched out at the origin.
        ssp = {}
        for h in STEPS:
            res = fmpy_ssp(pathlib.Path(a.fmu_dir) / "urvm_loop.ssp", h, STOP)
            res = res[res["time"] <= STOP + 1e-9]
            named = np.zeros(len(res), dtype=[("time", float), ("ee.x", float), ("ee.y", float)])
            named["time"], named["ee.x"], named["ee.y"] = res["time"], res["plant.ee.x"], res["plant.ee.y"]
            a_, b_ = on_common_times(named, continuous)
            ssp[h] = (a_["time"], np.hypot(a_["ee.x"] - b_["xe_ref"], a_["ee.y"] - b_["ye_ref"]))
    c_ee = np.hypot(continuous["xe_act"] - continuous["xe_ref"], continuous["ye_act"] - continuous["ye_ref"])

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    for h, (t, diff, ee) in curves.items():
        ax[0].semilogy(t, np.maximum(ee, 1e-16), color=COLOR[h], label=f"libcosim, H = {h * 1e3:g} ms")
        ax[1].semilogy(t, np.maximum(diff, 1e-18), color=COLOR[h], label=f"H = {h * 1e3:g} ms")
    for h, (t, ee) in ssp.items():
        ax[0].semilogy(t, np.maximum(ee, 1e-16), color=COLOR[h], ls=":",
                       label=f"fmpy SSP (connectors start at 0), H = {h * 1e3:g} ms")
    ax[0].semilogy(continuous["time"], np.maximum(c_ee, 1e-16), color="k", lw=0.8,
                   label="continuous loop (controller at every RK4 stage)")
    ax[0].set_title("end-effector error |p_e - p_e,d| of the composed loop")
    ax[0].set_ylabel("m")
    ax[1].set_title("composed (libcosim) - monolithic (--sampled H --delay 1)")
    ax[1].set_ylabel("max over the plant state (m, rad, m/s, rad/s)")
    for x in ax:
        x.set_xlabel("time (s)")
        x.grid(alpha=0.3, which="both")
        x.legend(loc="lower left" if x is ax[0] else "best", fontsize=8)
    fig.suptitle("urvm_controller.fmu + urvm_plant.fmu in libcosim (dexterous-strict, case study)")
    fig.tight_layout()
    fig.savefig(out / "fig8_cosim.png", dpi=110)
    plt.close(fig)

    print("controller FMU + plant FMU composed in libcosim vs the monolithic sampled loop (case study, 0-12 s)")
    print("| communication step | max abs composed - monolithic (plant state) | max end-effector error (m) "
          "| final end-effector error (m) | monolithic max end-effector error (m) | libcosim wall time (s) |")
    print("|---|---|---|---|---|---|")
    for h, d, e, ef, me, w in rows:
        print(f"| {h * 1e3:g} ms | {d:.1e} | {e:.2e} | {ef:.1e} | {me:.2e} | {w:.2f} |")
    for h, (t, ee) in ssp.items():
        print(f"fmpy SSP master, H = {h * 1e3:g} ms (every connector starts at 0): "
              f"max end-effector error {ee.max():.2e} m, final {ee[-1]:.1e} m")
    print(f"continuous loop (controller at every RK4 stage): max end-effector error {c_ee.max():.1e} m")
    print(f"wrote {out / 'fig8_cosim.png'}, " + ", ".join(str(out / f'cosim_{round(h * 1e3)}ms.csv') for h in STEPS))
    return 0


def monolithic_continuous(urvm: pathlib.Path, path: pathlib.Path) -> np.ndarray:
    import subprocess

    subprocess.run([str(urvm), "simulate", "--dynamics", "--out", str(path), "--quiet"], check=True)
    return np.genfromtxt(path, delimiter=",", names=True)


if __name__ == "__main__":
    sys.exit(main())
