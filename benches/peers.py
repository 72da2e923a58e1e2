"""Peers measured on this machine for BENCHMARKS.md, on the reference system's
arm (robots/bluerov2_heavy_alpha5.urdf, base_link to tool, read by
benches/numpy_spatial.py and handed to each library joint by joint, the way
its URDF parser builds it), at the joint configurations of
`examples/spatial_mobility`, beside that example's own timings; each peer's
rho (from its own Jacobian) is held to the Rust rho of the same rows:

* KDL: ChainFkSolverPos_recursive and ChainJntToJacSolver
  (benches/peers/kdl_bench.cpp; the Debian package liborocos-kdl-dev);
* Pinocchio: forwardKinematics + updateFramePlacement and
  computeFrameJacobian (benches/peers/pinocchio_bench.cpp), with
  `--pinocchio PREFIX`, PREFIX the cmeel prefix of a `pip install pin` (its
  include/ and lib/; a throwaway venv will do, it is not a requirement of the
  project).

With `--pinocchio PREFIX` the floating-base dynamics are measured too:
Pinocchio's rnea, crba and aba on the whole BlueROV2 Heavy + Alpha 5
(JointModelFreeFlyer root; benches/peers/pinocchio_dynamics_bench.cpp) at the
states that `examples/spatial_dynamics_states` writes with urvm's results,
which Pinocchio's are held to, beside urvm's criterion medians of
`cargo bench --bench spatial_dynamics` (target/criterion/spatial_dynamics).
With UPDATE_PINOCCHIO_DATA=1 it rewrites tests/data/pinocchio_floating_base.txt,
Pinocchio's results at 16 of those states, which tests/spatial_dynamics.rs
holds urvm to without Pinocchio.

With `--pinocchio PREFIX` the planar model's mass matrix is measured too:
Pinocchio's crba on the planar URVM at 3, 6, 12, 18 and 24 links (a
JointModelPlanar root and one JointModelRZ per link, rigid bodies;
benches/peers/pinocchio_planar_bench.cpp) at the configurations that
`examples/planar_mass_matrix_states` writes with urvm's composite-rigid-body M,
which Pinocchio's is held to, beside that example's own timings of urvm's
CRBA and of the Jacobian-assembled M, in the same run and by the same
protocol. With UPDATE_PINOCCHIO_DATA=1 it rewrites
tests/data/pinocchio_planar_mass_matrix.txt, Pinocchio's M at 2
configurations per system, which tests/planar_crba_pinocchio.rs holds urvm
to without Pinocchio.

Run from the repository root after `cargo build --release --examples`:

    .venv/bin/python benches/peers.py [--pinocchio PREFIX]

A peer whose headers are missing is reported as skipped.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy_spatial as ns  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, "benches", "peers", "kdl_bench.cpp")
EXE = os.path.join(ROOT, "target", "release", "kdl_bench")
PIN_SRC = os.path.join(ROOT, "benches", "peers", "pinocchio_bench.cpp")
PIN_EXE = os.path.join(ROOT, "target", "release", "pinocchio_bench")
PIN_DYN_SRC = os.path.join(ROOT, "benches", "peers", "pinocchio_dynamics_bench.cpp")
PIN_DYN_EXE = os.path.join(ROOT, "target", "release", "pinocchio_dynamics_bench")
PIN_PLANAR_SRC = os.path.join(ROOT, "benches", "peers", "pinocchio_planar_bench.cpp")
PIN_PLANAR_EXE = os.path.join(ROOT, "target", "release", "pinocchio_planar_bench")
#: The planar systems' numbers of links (examples/planar_mass_matrix_states).
PLANAR_LINKS = (3, 6, 12, 18, 24)
#: Pinocchio's results against urvm's at the same states (relative to the
#: largest entry): rounding of two O(n) recursions, a few eps.
DYN_TOL = 1e-12
#: What Pinocchio's CMake config hands its users (INTERFACE_COMPILE_DEFINITIONS).
PIN_DEFS = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
            "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]


def stale(exe, src):
    deps = [src, os.path.join(os.path.dirname(src), "bench_common.hpp")]
    return not os.path.exists(exe) or os.path.getmtime(exe) < max(os.path.getmtime(d) for d in deps)


def chain_lines():
    raw = ns.Chain().raw
    lines = [str(len(raw))]
    for ty, xyz, rpy, axis in raw:
        kind = 1 if ty in ("revolute", "continuous") else 0
        if ty not in ("revolute", "continuous", "fixed"):
            raise ValueError(f"joint type {ty} not handled")
        a = axis if axis is not None else [0.0, 0.0, 1.0]
        lines.append(" ".join([str(kind)] + [repr(float(v)) for v in [*xyz, *rpy, *a]]))
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pinocchio", metavar="PREFIX", help="cmeel prefix of a pip-installed `pin`")
    a = ap.parse_args()
    peers = []
    if os.path.exists("/usr/include/kdl/chain.hpp"):
        if stale(EXE, SRC):
            subprocess.run(["g++", "-O2", "-DNDEBUG", "-std=c++17", "-I/usr/include/eigen3", SRC,
                            "-lorocos-kdl", "-o", EXE], check=True)
        peers.append(("kdl", [EXE]))
    else:
        print("KDL: skipped (apt-get install liborocos-kdl-dev)")
    if a.pinocchio and os.path.exists(os.path.join(a.pinocchio, "include", "pinocchio")):
        if stale(PIN_EXE, PIN_SRC):
            lib = os.path.join(a.pinocchio, "lib")
            subprocess.run(["g++", "-O2", "-DNDEBUG", "-std=c++17", *PIN_DEFS,
                            "-I" + os.path.join(a.pinocchio, "include"), "-I/usr/include/eigen3", PIN_SRC,
                            "-L" + lib, "-Wl,-rpath," + lib, "-lpinocchio_default", "-o", PIN_EXE], check=True)
        peers.append(("pinocchio", [PIN_EXE]))
    else:
        print("Pinocchio: skipped (give --pinocchio PREFIX)")
    rust_exe = os.path.join(ROOT, "target", "release", "examples", "spatial_mobility")
    outs = []
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "states.csv")
        outs.append(subprocess.run([rust_exe, "--out", path], check=True, capture_output=True,
                                   text=True).stdout)
        for _, cmd in peers:
            outs.append(subprocess.run([*cmd, path], input=chain_lines(), check=True, capture_output=True,
                                       text=True).stdout)
    t = {}
    for line in "".join(outs).splitlines():
        who, key, val = line.split()
        t[(who, key)] = float(val)
    good = True
    for who, _ in peers:
        err = t[(who, "rho_vs_rust_eps_kappa2")]
        good &= err <= ns.TOL
        print(f"{who}: rho from its Jacobian vs Rust {err:.1f} eps kappa^2 "
              f"({'within' if err <= ns.TOL else 'NOT within'} {ns.TOL:g})")
    get = lambda who, key: f"{t[(who, key)]:.0f} ns" if (who, key) in t else ""  # noqa: E731
    print()
    print("| quantity (reference arm, 4 joints; medians of batches of 100) | KDL | Pinocchio | urvm |")
    print("|---|---|---|---|")
    print(f"| forward kinematics (tool frame) | {get('kdl', 'fk_ns')} | {get('pinocchio', 'fk_ns')} | |")
    print(f"| Jacobian alone (KDL's solver runs its own FK) | {get('kdl', 'jac_ns')} | | |")
    print(f"| forward kinematics + Jacobian (urvm: the whole 6 x 10 system J) | {get('kdl', 'fk_jac_ns')} | "
          f"{get('pinocchio', 'fk_jac_ns')} | {get('spatial', 'fk_jacobian_ns')} |")
    print(f"| + rho and its gradient (urvm only) | | | {get('spatial', 'fk_jacobian_rho_grad_ns')} |")
    if a.pinocchio and os.path.exists(os.path.join(a.pinocchio, "include", "pinocchio")):
        good &= dynamics(a.pinocchio)
        good &= planar(a.pinocchio)
    if not good:
        sys.exit(1)


def criterion_median(group, func):
    path = os.path.join(ROOT, "target", "criterion", group, func, "new", "estimates.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)["median"]["point_estimate"]


def build_pinocchio(prefix, src, exe):
    """Compile `src` against the cmeel prefix's Pinocchio into `exe` if stale."""
    if stale(exe, src):
        lib = os.path.join(prefix, "lib")
        os.makedirs(os.path.dirname(exe), exist_ok=True)
        subprocess.run(["g++", "-O2", "-DNDEBUG", "-std=c++17", *PIN_DEFS,
                        "-I" + os.path.join(prefix, "include"), "-I/usr/include/eigen3", src,
                        "-L" + lib, "-Wl,-rpath," + lib, "-lpinocchio_default", "-o", exe], check=True)


def example(name):
    """The built example `name` (release preferred), or None."""
    paths = [os.path.join(ROOT, "target", d, "examples", name) for d in ("release", "debug")]
    return next((p for p in paths if os.path.exists(p)), None)


def golden_args(name):
    """`--golden tests/data/NAME` when UPDATE_PINOCCHIO_DATA=1, else nothing."""
    if os.environ.get("UPDATE_PINOCCHIO_DATA") == "1":
        return ["--golden", os.path.join(ROOT, "tests", "data", name)]
    return []


def dynamics(prefix):
    """Pinocchio's floating-base rnea/crba/aba against urvm's; False if they disagree."""
    build_pinocchio(prefix, PIN_DYN_SRC, PIN_DYN_EXE)
    dump = example("spatial_dynamics_states")
    if dump is None:
        print("dynamics: skipped (cargo build --examples first)")
        return True
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "dynamics.txt")
        subprocess.run([dump, "--out", path], check=True)
        golden = golden_args("pinocchio_floating_base.txt")
        out = subprocess.run([PIN_DYN_EXE, path, *golden], check=True, capture_output=True, text=True).stdout
    t = {}
    for line in out.splitlines():
        _, key, val = line.split()
        t[key] = float(val)
    good = all(t[f"{k}_rel_err"] <= DYN_TOL for k in ("rnea", "crba", "aba"))
    print()
    print("pinocchio vs urvm at the same states (relative): "
          + ", ".join(f"{k} {t[k + '_rel_err']:.1e}" for k in ("rnea", "crba", "aba"))
          + f" ({'within' if good else 'NOT within'} {DYN_TOL:g})")
    print()
    print("| floating-base dynamics (BlueROV2 Heavy + Alpha 5, nv = 10) | Pinocchio | urvm |")
    print("|---|---|---|")
    for k in ("rnea", "crba", "aba"):
        u = criterion_median("spatial_dynamics", k)
        print(f"| {k} | {t[k + '_ns']:.0f} ns | {'' if u is None else f'{u:.0f} ns'} |")
    return good


def planar(prefix):
    """Pinocchio's crba on the planar URVM against urvm's M, timed side by side;
    False if they disagree."""
    build_pinocchio(prefix, PIN_PLANAR_SRC, PIN_PLANAR_EXE)
    dump = example("planar_mass_matrix_states")
    if dump is None:
        print("planar: skipped (cargo build --examples first)")
        return True
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "planar.txt")
        out = subprocess.run([dump, "--out", path], check=True, capture_output=True, text=True).stdout
        golden = golden_args("pinocchio_planar_mass_matrix.txt")
        out += subprocess.run([PIN_PLANAR_EXE, path, *golden], check=True, capture_output=True,
                              text=True).stdout
    t = {}
    for line in out.splitlines():
        who, key, val = line.split()
        t[(who, key)] = float(val)
    errs = [t[("pinocchio", f"planar_crba_rel_err_{n}")] for n in PLANAR_LINKS]
    errs_assembled = [t[("planar", f"assembled_rel_err_{n}")] for n in PLANAR_LINKS]
    good = max(errs) <= DYN_TOL and max(errs_assembled) <= DYN_TOL
    print()
    print(f"planar M, pinocchio crba vs urvm crba (relative): max {max(errs):.1e}; urvm crba vs the "
          f"Jacobian-assembled M: max {max(errs_assembled):.1e} ({'within' if good else 'NOT within'} {DYN_TOL:g})")
    print()
    print("| planar URVM, n links (n_dof) | Pinocchio crba, LOCAL | Pinocchio crba, WORLD | urvm CRBA "
          "| urvm M from the Jacobians | urvm CRBA / Pinocchio's faster |")
    print("|---|---|---|---|---|---|")
    for n in PLANAR_LINKS:
        loc = t[("pinocchio", f"planar_crba_local_ns_{n}")]
        world = t[("pinocchio", f"planar_crba_world_ns_{n}")]
        crba = t[("planar", f"crba_ns_{n}")]
        assembled = t[("planar", f"assembled_ns_{n}")]
        print(f"| {n} ({n + 3}) | {loc:.0f} ns | {world:.0f} ns | {crba:.0f} ns | {assembled:.0f} ns "
              f"| {crba / min(loc, world):.2f} |")
    return good


if __name__ == "__main__":
    main()
