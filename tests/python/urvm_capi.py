"""A URVM plant written in plain Python, for driving the controller FMU with a
plant that is not our plant FMU: the state is integrated here (classical RK4 in
numpy, at its own sub-step), and only the right-hand side of Eq. 21,
`q'' = M^-1 (tau - C q' - D q' - G)`, comes from liburvm's C API
(`urvm_dynamics_forward`, through ctypes on target/release/liburvm.so).

The ctypes structs mirror include/urvm.h (a layout change makes the library
refuse the call with URVM_STATUS_VERSION_MISMATCH, which raises here)."""

from __future__ import annotations

import ctypes as C
import pathlib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
LIB = ROOT / "target" / "release" / "liburvm.so"
MAX_LINKS = 32

D = C.c_double
P = C.POINTER(D)


class ModelParams(C.Structure):
    _fields_ = [("struct_size", C.c_uint32), ("n_links", C.c_uint32), ("r", D), ("links", D * MAX_LINKS)]


class VehicleParams(C.Structure):
    _fields_ = [
        ("mass", D),
        ("yaw_inertia", D),
        ("added_mass", (D * 3) * 3),
        ("linear_drag", D * 3),
        ("quadratic_drag", D * 3),
        ("displaced_volume", D),
        ("center_of_buoyancy", D * 2),
    ]


class LinkParams(C.Structure):
    _fields_ = [
        (n, D)
        for n in (
            "mass",
            "center_of_mass",
            "inertia",
            "diameter",
            "added_mass_coefficient",
            "axial_added_mass",
            "drag_coefficient",
            "linear_drag",
            "skin_friction_coefficient",
            "displaced_volume",
            "center_of_buoyancy",
        )
    ]


class DynamicsParams(C.Structure):
    _fields_ = [
        ("struct_size", C.c_uint32),
        ("n_links", C.c_uint32),
        ("fluid_density", D),
        ("gravity", D * 3),
        ("vehicle", VehicleParams),
        ("links", LinkParams * MAX_LINKS),
        ("limit_surge_force", D),
        ("limit_sway_force", D),
        ("limit_yaw_moment", D),
        ("limit_joint_torque", D * MAX_LINKS),
    ]


class Disturbances(C.Structure):
    _fields_ = [("struct_size", C.c_uint32), ("current", D * 2), ("vehicle_wrench", D * 3)]


def _lib() -> C.CDLL:
    lib = C.CDLL(str(LIB))
    lib.urvm_last_error_message.restype = C.c_char_p
    vp = C.c_void_p
    lib.urvm_model_params_default.argtypes = [C.POINTER(ModelParams)]
    lib.urvm_model_create.argtypes = [C.POINTER(ModelParams), C.POINTER(vp)]
    lib.urvm_model_free.argtypes = [vp]
    lib.urvm_model_initial_state.argtypes = [vp, P, C.c_size_t]
    lib.urvm_dynamics_params_default.argtypes = [C.POINTER(DynamicsParams), vp]
    lib.urvm_dynamics_create.argtypes = [vp, C.POINTER(DynamicsParams), C.POINTER(vp)]
    lib.urvm_dynamics_free.argtypes = [vp]
    lib.urvm_dynamics_forward.argtypes = [
        vp, P, C.c_size_t, P, C.c_size_t, P, C.c_size_t, C.POINTER(Disturbances), P, C.c_size_t
    ]
    return lib


class PythonPlant:
    """The URVM of the case study (default geometry and dynamics of liburvm),
    integrated in Python: `step(tau, h)` advances the state by `h` with `tau`
    held, in RK4 sub-steps of at most `dt`."""

    def __init__(self, links=(1.0, 1.0, 1.0), r=1.0, dt=1e-3, current=(0.0, 0.0)):
        self.lib = lib = _lib()
        mp = ModelParams(struct_size=C.sizeof(ModelParams))
        self._ok(lib.urvm_model_params_default(C.byref(mp)))
        mp.n_links = len(links)
        mp.r = r
        for i, l in enumerate(links):
            mp.links[i] = l
        self.model = C.c_void_p()
        self._ok(lib.urvm_model_create(C.byref(mp), C.byref(self.model)))
        self.params = DynamicsParams(struct_size=C.sizeof(DynamicsParams))
        self._ok(lib.urvm_dynamics_params_default(C.byref(self.params), self.model))
        self.dynamics = C.c_void_p()
        self._ok(lib.urvm_dynamics_create(self.model, C.byref(self.params), C.byref(self.dynamics)))
        self.n = 3 + len(links)
        self.dist = Disturbances(struct_size=C.sizeof(Disturbances))
        self.dist.current[0], self.dist.current[1] = current
        self.q = np.zeros(self.n)
        self._ok(lib.urvm_model_initial_state(self.model, self._p(self.q), self.n))
        self.qd = np.zeros(self.n)
        self.dt = dt
        self._qdd = np.zeros(self.n)

    def _ok(self, status: int) -> None:
        if status != 0:
            raise RuntimeError(f"liburvm: status {status}: {self.lib.urvm_last_error_message().decode()}")

    @staticmethod
    def _p(a: np.ndarray):
        return a.ctypes.data_as(P)

    def acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        q, qd, tau = (np.ascontiguousarray(x, dtype=float) for x in (q, qd, tau))
        out = np.zeros(self.n)
        self._ok(
            self.lib.urvm_dynamics_forward(
                self.dynamics, self._p(q), self.n, self._p(qd), self.n, self._p(tau), self.n,
                C.byref(self.dist), self._p(out), self.n,
            )
        )
        return out

    def step(self, tau, h: float) -> None:
        tau = np.asarray(tau, dtype=float)
        n_sub = max(1, int(np.ceil(h / self.dt - 1e-9)))
        dt = h / n_sub
        q, v = self.q, self.qd
        for _ in range(n_sub):
            a1 = self.acceleration(q, v, tau)
            q2, v2 = q + 0.5 * dt * v, v + 0.5 * dt * a1
            a2 = self.acceleration(q2, v2, tau)
            q3, v3 = q + 0.5 * dt * v2, v + 0.5 * dt * a2
            a3 = self.acceleration(q3, v3, tau)
            q4, v4 = q + dt * v3, v + dt * a3
            a4 = self.acceleration(q4, v4, tau)
            q = q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.q, self.qd = q, v

    def close(self) -> None:
        self.lib.urvm_dynamics_free(self.dynamics)
        self.lib.urvm_model_free(self.model)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
