#!/usr/bin/env python3
"""The paper's Sec. 4 case study run THROUGH THE FMU in fmpy.

For robust-task-priority (Eq. 16), dexterous (Eq. 19 as printed) and
dexterous-strict, simulate fmu/urvm.fmu over its default experiment (0-12 s,
10 ms communication steps over the 1 ms internal step; the loop of Fig. 3 with
the computed-torque controller and the URVM plant), write
out/<scheme>.csv and the figures

    out/fig4_<scheme>.png   state histories (Fig. 4): vehicle and joints, with rates
    out/fig5_manoeuvres.png stick figures every second, the schemes side by side (Fig. 5)
    out/fig6_rho.png        mobility index against time with rho_bar (Fig. 6)
    out/fig7_actuators.png  thrusts, yaw moment, joint torques and tracking error (Eq. 22)

and print a summary table. With the Rust CLI at hand (target/release/urvm), the
FMU's results are also compared with `urvm simulate` at the common time points.

    .venv/bin/python scripts/case_study.py [--fmu fmu/urvm.fmu] [--out out]
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import tempfile
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import read_model_description, simulate_fmu  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCHEMES = ["robust-task-priority", "dexterous", "dexterous-strict"]
LABEL = {
    "robust-task-priority": "robust task priority (Eq. 16)",
    "dexterous": "dexterous (Eq. 19 as printed)",
    "dexterous-strict": "dexterous-strict",
}
COLOR = {"robust-task-priority": "tab:red", "dexterous": "tab:blue", "dexterous-strict": "tab:green"}
STEP = 0.01

# FMU outputs -> columns of `urvm simulate --dynamics --out` (plant: *_act).
DYN_COLUMNS = {
    "vehicle.x": "xv_act", "vehicle.y": "yv_act", "vehicle.yaw": "qv_act",
    "arm.q[1]": "q1_act", "arm.q[2]": "q2_act", "arm.q[3]": "q3_act",
    "vehicle.dx": "dxv_act", "arm.dq[3]": "dq3_act",
    "vehicle.x_ref": "xv", "arm.q_ref[2]": "q2", "vehicle.dx_ref": "dxv", "arm.dq_ref[1]": "dq1",
    "ee.x": "xe_act", "ee.y": "ye_act", "ee.error": "ee_err_act", "rho": "rho", "gamma": "gamma",
}
# FMU outputs -> columns of `urvm simulate --out` (kinematics only).
CLI_COLUMNS = {
    "vehicle.x": "xv", "vehicle.y": "yv", "vehicle.yaw": "qv",
    "arm.q[1]": "q1", "arm.q[2]": "q2", "arm.q[3]": "q3",
    "vehicle.dx_ref": "dxv", "vehicle.dy_ref": "dyv", "vehicle.dyaw_ref": "dqv",
    "arm.dq_ref[1]": "dq1", "arm.dq_ref[2]": "dq2", "arm.dq_ref[3]": "dq3",
    "ee.x": "xe", "ee.y": "ye", "ee.x_ref": "xe_ref", "ee.y_ref": "ye_ref",
    "ee.error": "ee_err", "rho": "rho", "k": "k", "gamma": "gamma", "sigma_min": "sigma_min",
}


def simulate(fmu: str, md, scheme: str, dynamics: bool):
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    t0 = time.perf_counter()
    res = simulate_fmu(fmu, start_values={"scheme": scheme, "dynamics": dynamics},
                       output_interval=STEP, output=outputs)
    return res, time.perf_counter() - t0


def write_csv(res, path: pathlib.Path):
    names = res.dtype.names
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for row in res:
            f.write(",".join(repr(float(x)) for x in row) + "\n")


def parameters(md) -> dict:
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"}


# ---------------------------------------------------------------- figures


def fig4(res, scheme: str, path: pathlib.Path):
    t = res["time"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for name, lab in [("vehicle.x", "$x_v$ (m)"), ("vehicle.y", "$y_v$ (m)"), ("vehicle.yaw", r"$\psi$ (rad)")]:
        ax[0, 0].plot(t, res[name], label=lab)
    for name, lab in [("vehicle.dx", r"$\dot x_v$ (m/s)"), ("vehicle.dy", r"$\dot y_v$ (m/s)"), ("vehicle.dyaw", r"$\dot\psi$ (rad/s)")]:
        ax[1, 0].plot(t, res[name], label=lab)
    for i in (1, 2, 3):
        ax[0, 1].plot(t, res[f"arm.q[{i}]"], label=f"$q_{i}$")
        ax[1, 1].plot(t, res[f"arm.dq[{i}]"], label=rf"$\dot q_{i}$")
    ax[0, 0].set_title("URV")
    ax[0, 1].set_title("manipulator")
    ax[0, 0].set_ylabel("position (m, rad)")
    ax[1, 0].set_ylabel("rate (m/s, rad/s)")
    ax[0, 1].set_ylabel("joint angle (rad)")
    ax[1, 1].set_ylabel("joint rate (rad/s)")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=9)
    for a in ax[1]:
        a.set_xlabel("time (s)")
    fig.suptitle(f"State histories of the URVM (plant), {LABEL[scheme]}, through the FMU")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def chain(q, r, links):
    """Vehicle centre, first joint, joints, end-effector (world frame)."""
    x, y, th = q[0], q[1], q[2]
    pts = [(x, y)]
    x, y = x + r * np.cos(th), y + r * np.sin(th)
    pts.append((x, y))
    for qi, li in zip(q[3:], links):
        th += qi
        x, y = x + li * np.cos(th), y + li * np.sin(th)
        pts.append((x, y))
    return np.array(pts)


def vehicle_outline(q, r):
    """The hull drawn as a rectangle 2r long and r wide, the arm's base on its front face."""
    c, s = np.cos(q[2]), np.sin(q[2])
    body = np.array([[-r, -r / 2], [r, -r / 2], [r, r / 2], [-r, r / 2], [-r, -r / 2]])
    return np.array([[q[0] + c * bx - s * by, q[1] + s * bx + c * by] for bx, by in body])


def fig5(results: dict, par: dict, path: pathlib.Path):
    r = par["geometry.r"]
    links = [par[f"geometry.l[{i}]"] for i in (1, 2, 3)]
    fig, axes = plt.subplots(1, len(results), figsize=(5.0 * len(results) + 1.2, 5.6), sharex=True, sharey=True,
                             layout="constrained")
    cmap = plt.get_cmap("viridis")
    for ax, (scheme, res) in zip(np.atleast_1d(axes), results.items()):
        t = res["time"]
        frames = [int(round(k / STEP)) for k in range(0, int(t[-1]) + 1)]
        for j, i in enumerate(frames):
            q = [res[n][i] for n in ["vehicle.x", "vehicle.y", "vehicle.yaw", "arm.q[1]", "arm.q[2]", "arm.q[3]"]]
            col = cmap(j / max(len(frames) - 1, 1))
            hull = vehicle_outline(q, r)
            ax.plot(hull[:, 0], hull[:, 1], color=col, lw=1.0)
            p = chain(q, r, links)
            ax.plot(p[1:, 0], p[1:, 1], "-o", color=col, lw=1.6, ms=3)
            ax.plot(p[0, 0], p[0, 1], "+", color=col, ms=6)
        ax.plot(res["ee.x_ref"], res["ee.y_ref"], "k--", lw=1, label="end-effector reference")
        ax.plot(res["ee.x"], res["ee.y"], color="tab:orange", lw=1.2, alpha=0.8, label="end-effector")
        ax.set_title(LABEL[scheme])
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x (m)")
        i_min = int(np.argmin(res["rho"]))
        moved = np.hypot(res["vehicle.x"][-1] - res["vehicle.x"][0], res["vehicle.y"][-1] - res["vehicle.y"][0])
        ax.text(0.03, 0.97, f"min rho {res['rho'][i_min]:.3f} at {t[i_min]:.2f} s\nvehicle moved {moved:.2f} m",
                transform=ax.transAxes, fontsize=9, va="top",
                bbox=dict(boxstyle="round", facecolor="white", alpha=0.9, edgecolor="0.7"))
    np.atleast_1d(axes)[0].set_ylabel("y (m)")
    np.atleast_1d(axes)[-1].legend(loc="lower right", fontsize=8)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, results[next(iter(results))]["time"][-1]))
    fig.colorbar(sm, ax=axes, label="time (s), a figure every second", shrink=0.8)
    fig.suptitle("URVM manoeuvres (Fig. 5): vehicle hull (+ its centre) and arm every second, through the FMU")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig6(results: dict, par: dict, path: pathlib.Path):
    rho_bar = par["resolver.rho_bar"]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for scheme, res in results.items():
        ax.plot(res["time"], res["rho"], color=COLOR[scheme], label=LABEL[scheme])
    ax.axhline(rho_bar, color="k", ls="--", lw=1, label=r"$\bar\rho$ = %g" % rho_bar)
    ax.axhline(rho_bar / 2, color="k", ls=":", lw=1, label=r"$\bar\rho/2$ (k = 1 below)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(r"mobility index $\rho$ (Eq. 17)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=9)
    ax.set_title("Mobility index (Fig. 6), through the FMU")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig7(results: dict, path: pathlib.Path):
    n = len(results)
    fig, ax = plt.subplots(4, n, figsize=(5.0 * n, 10), sharex=True, layout="constrained")
    for j, (scheme, res) in enumerate(results.items()):
        t = res["time"]
        ax[0, j].plot(t, res["tau_x"], label=r"$F_x$")
        ax[0, j].plot(t, res["tau_y"], label=r"$F_y$")
        ax[1, j].plot(t, res["tau_yaw"], color="tab:green", label=r"$N$")
        for i in (1, 2, 3):
            ax[2, j].plot(t, res[f"tau[{i}]"], label=rf"$\tau_{i}$")
        err = np.max(np.abs(np.stack([res[f"error.{n_}"] for n_ in
                                      ["vehicle.x", "vehicle.y", "vehicle.yaw", "arm.q[1]", "arm.q[2]", "arm.q[3]"]])), axis=0)
        ax[3, j].semilogy(t, np.maximum(err, 1e-16), color="k", lw=1, label=r"max$_i |q_{d,i} - q_i|$")
        ax[3, j].semilogy(t, np.maximum(res["ee.error"], 1e-16), color="tab:orange", lw=1, label="end-effector error (m)")
        ax[0, j].set_title(LABEL[scheme])
        ax[3, j].set_xlabel("time (s)")
        for a in ax[:, j]:
            a.grid(alpha=0.3)
    ax[0, 0].set_ylabel("thrust, world frame (N)")
    ax[1, 0].set_ylabel("yaw moment (N m)")
    ax[2, 0].set_ylabel("joint torque (N m)")
    ax[3, 0].set_ylabel("tracking error (m, rad)")
    for i in range(4):
        ax[i, -1].legend(loc="upper right", fontsize=8)
    fig.suptitle("Actuator commands (computed torque, Eq. 22) and tracking, through the FMU")
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ---------------------------------------------------------------- numbers


def summary(res) -> dict:
    t = res["time"]
    disp = np.hypot(res["vehicle.x"] - res["vehicle.x"][0], res["vehicle.y"] - res["vehicle.y"][0])
    i1 = int(np.argmin(np.abs(t - 1.0)))
    i_min = int(np.argmin(res["rho"]))
    arm = np.max(np.abs(np.stack([res[f"arm.dq[{i}]"] for i in (1, 2, 3)])))
    track = np.max(np.abs(np.stack([res[f"error.{n}"] for n in
                                    ["vehicle.x", "vehicle.y", "vehicle.yaw", "arm.q[1]", "arm.q[2]", "arm.q[3]"]])))
    thrust = np.max(np.hypot(res["tau_x"], res["tau_y"]))
    torque = np.max(np.abs(np.stack([res[f"tau[{i}]"] for i in (1, 2, 3)])))
    return {
        "min rho": f"{res['rho'][i_min]:.4f} at {t[i_min]:.2f} s",
        "max ee error (m)": f"{np.max(res['ee.error']):.2e}",
        "vehicle disp. 1 s (m)": f"{disp[i1]:.2e}",
        "vehicle disp. end (m)": f"{disp[-1]:.4f}",
        "max yaw (rad)": f"{np.max(np.abs(res['vehicle.yaw'] - res['vehicle.yaw'][0])):.1e}",
        "max arm speed (rad/s)": f"{arm:.4f}",
        "max tracking error": f"{track:.1e}",
        "peak thrust (N)": f"{thrust:.0f}",
        "peak joint torque (N m)": f"{torque:.0f}",
    }


def table(rows: list[tuple[str, dict]]) -> str:
    keys = list(rows[0][1])
    head = ["scheme"] + keys
    body = [[s] + [d[k] for k in keys] for s, d in rows]
    w = [max(len(str(x)) for x in col) for col in zip(head, *body)]
    line = lambda cells: "| " + " | ".join(str(c).ljust(n) for c, n in zip(cells, w)) + " |"  # noqa: E731
    return "\n".join([line(head), "|" + "|".join("-" * (n + 2) for n in w) + "|"] + [line(b) for b in body])


def agreement(urvm: pathlib.Path, scheme: str, dynamics: bool, res) -> float:
    """Largest difference from `urvm simulate [--dynamics]` at the common times."""
    with tempfile.TemporaryDirectory() as d:
        out = pathlib.Path(d) / "cli.csv"
        cmd = [str(urvm), "simulate", "--scheme", scheme, "--out", str(out), "--quiet"]
        subprocess.run(cmd + (["--dynamics"] if dynamics else []), check=True)
        cli = np.genfromtxt(out, delimiter=",", names=True)
    stride = int(round(STEP / (cli["time"][1] - cli["time"][0])))
    ref = cli[::stride]
    n = min(len(ref), len(res))
    cols = DYN_COLUMNS if dynamics else CLI_COLUMNS
    return max(float(np.max(np.abs(res[f][:n] - ref[c][:n]))) for f, c in cols.items())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=str(ROOT / "fmu" / "urvm.fmu"))
    ap.add_argument("--out", default=str(ROOT / "out"))
    ap.add_argument("--urvm", default=str(ROOT / "target" / "release" / "urvm"), help="Rust CLI for the agreement check ('' to skip)")
    ap.add_argument("--kinematic", action="store_true", help="kinematic loop only (dynamics = false)")
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    md = read_model_description(a.fmu)
    par = parameters(md)
    dynamics = not a.kinematic
    results, walls = {}, {}
    for s in SCHEMES:
        results[s], walls[s] = simulate(a.fmu, md, s, dynamics)
        write_csv(results[s], out / f"{s}.csv")
        fig4(results[s], s, out / f"fig4_{s}.png")
    fig5(results, par, out / "fig5_manoeuvres.png")
    fig6(results, par, out / "fig6_rho.png")
    if dynamics:
        fig7(results, out / "fig7_actuators.png")

    de = md.defaultExperiment
    print(f"urvm FMU {md.guid}: {pathlib.Path(a.fmu).stat().st_size} bytes, "
          f"{de.startTime}-{de.stopTime} s in {STEP} s communication steps (internal dt {par['dt']} s), "
          + ("resolver + computed torque + URVM plant (Fig. 3)" if dynamics else "kinematic loop only"))
    rows = []
    urvm = pathlib.Path(a.urvm) if a.urvm else None
    for s in SCHEMES:
        d = summary(results[s])
        d["fmpy wall time (s)"] = f"{walls[s]:.2f}"
        if urvm and urvm.exists():
            d["max FMU-CLI diff"] = f"{agreement(urvm, s, dynamics, results[s]):.1e}"
        rows.append((s, d))
    print(table(rows))
    print(f"total fmpy wall time {sum(walls.values()):.2f} s for {len(SCHEMES)} schemes")
    print("wrote " + ", ".join(str(p.relative_to(out.parent) if p.is_relative_to(out.parent) else p)
                                for p in sorted(out.glob("*.csv")) + sorted(out.glob("*.png"))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
