"""Running FMUs in co-simulation masters that nobody in this project wrote:
libcosim (the Open Simulation Platform's engine, through libcosimpy, whose wheel
ships the engine's binary) and fmpy's SSP master. Used by
tests/python/test_cosim*.py and scripts/cosim.py.

libcosim's semantics (src/cosim/algorithm/fixed_step_algorithm.cpp and
slave_simulator.cpp of libcosim, read for this module):

* Initialization: start values (the FMU's, then the initial values given to
  the execution) are set while Instantiated; fmi2SetupExperiment and
  fmi2EnterInitializationMode; then N rounds (N = number of FMUs) of "set
  inputs, get outputs" with a transfer of every connection after each round,
  so outputs after initialization reach the connected inputs; then
  fmi2ExitInitializationMode and one more transfer.
* Each step of the fixed-step algorithm: every FMU is stepped from t_k to
  t_k + h in parallel with the inputs it was last given (fmi2Set* then
  fmi2DoStep), then every connection is transferred (outputs at t_k + h to the
  inputs of the next step). Hence a connection seen by a component during
  [t_k, t_k + h] carries the other component's output at t_k: two components
  in a loop see each other one communication step late.
* Only Real, Integer, Boolean and String variables exist for it: an FMI 2.0
  Enumeration is ignored with a warning ("FMI 2.0 Enumeration variable type not
  supported"), so it can neither be set nor observed.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import numpy as np

NS = 1_000_000_000  # libcosim's time unit: nanoseconds


def _libcosim():
    # Imported on use, so that a module that only needs fmpy loads without it.
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    return CosimExecution, CosimLocalSlave, CosimObserver, CosimVariableType, log_output_level, CosimLogLevel


@dataclass
class Slave:
    """One FMU instance of a libcosim execution: its index and variables by name
    (reference, type name)."""

    index: int
    variables: dict[str, tuple[int, str]] = field(default_factory=dict)
    causality: dict[str, str] = field(default_factory=dict)


class Libcosim:
    """A libcosim execution built in code (FMUs, connections by variable name,
    initial values) or loaded from an OspSystemStructure.xml, stepped at its
    base step, with the chosen outputs recorded after every step."""

    def __init__(self, step: float | None = None, osp: pathlib.Path | None = None, log_level: str = "ERROR"):
        CosimExecution, _, _, _, log_output_level, CosimLogLevel = _libcosim()
        log_output_level(getattr(CosimLogLevel, log_level))
        if osp is not None:
            self.execution = CosimExecution.from_osp_config_file(str(osp))
        else:
            if step is None:
                raise ValueError("give the communication step or an OspSystemStructure.xml")
            self.execution = CosimExecution.from_step_size(round(step * NS))
        self._local = []  # keep the local slaves alive as long as the execution
        self._first_step_done = None  # called once after the first step
        self.slaves: dict[str, Slave] = {}
        for info in self.execution.slave_infos():
            self._register(info.name.decode(), info.index)

    def _register(self, name: str, index: int) -> Slave:
        from libcosimpy.CosimEnums import CosimVariableCausality

        _, _, _, CosimVariableType, _, _ = _libcosim()
        s = Slave(index)
        for v in self.execution.slave_variables(index):
            s.variables[v.name.decode()] = (v.reference, CosimVariableType(v.type).name)
            s.causality[v.name.decode()] = CosimVariableCausality(v.causality).name
        self.slaves[name] = s
        return s

    def add(self, name: str, fmu: pathlib.Path) -> Slave:
        _, CosimLocalSlave, _, _, _, _ = _libcosim()
        local = CosimLocalSlave(fmu_path=str(fmu), instance_name=name)
        self._local.append(local)
        index = self.execution.add_local_slave(local)
        if index < 0:
            raise RuntimeError(f"libcosim refused {fmu}")
        return self._register(name, index)

    def variable(self, slave: str, name: str) -> tuple[int, int, str]:
        s = self.slaves[slave]
        if name not in s.variables:
            raise KeyError(f"libcosim has no variable {name!r} on {slave!r} (an Enumeration is ignored by libcosim)")
        ref, kind = s.variables[name]
        return s.index, ref, kind

    def connect(self, src: str, out: str, dst: str, inp: str) -> None:
        si, sr, kind = self.variable(src, out)
        di, dr, kind2 = self.variable(dst, inp)
        assert kind == kind2, (out, kind, inp, kind2)
        connect = getattr(self.execution, f"connect_{kind.lower()}_variables")
        if connect(si, sr, di, dr) < 0:
            raise RuntimeError(f"libcosim refused the connection {src}.{out} -> {dst}.{inp}")

    def connect_by_name(self, a: str, b: str) -> list[str]:
        """Connect every output of `a` to the input of `b` with the same name and
        vice versa (how hosts that wire by name compose the two FMUs); returns
        the names connected."""
        done = []
        for src, dst in ((a, b), (b, a)):
            theirs = self.slaves[dst].causality
            for name, c in self.slaves[src].causality.items():
                if c == "OUTPUT" and theirs.get(name) == "INPUT":
                    self.connect(src, name, dst, name)
                    done.append(f"{src}.{name}")
        return done

    def initial(self, slave: str, name: str, value) -> None:
        index, ref, kind = self.variable(slave, name)
        setter = {
            "REAL": self.execution.real_initial_value,
            "INTEGER": self.execution.integer_initial_value,
            "BOOLEAN": self.execution.boolean_initial_value,
            "STRING": self.execution.string_initial_value,
        }[kind]
        if not setter(index, ref, value):
            raise RuntimeError(f"libcosim refused the initial value {slave}.{name} = {value!r}")

    def run(self, stop: float, outputs: dict[str, list[str]]) -> dict[str, np.ndarray]:
        """Step to `stop`; per slave, a structured array with `time` and the Real
        or Boolean `outputs` after every step (from t = h on: libcosim
        initializes on its first step, so t = 0 is not observable)."""
        _, _, CosimObserver, _, _, _ = _libcosim()
        observer = CosimObserver.create_last_value()
        self.execution.add_observer(observer)
        plan = {}
        for slave, names in outputs.items():
            refs = [self.variable(slave, n) for n in names]
            kinds = {k for _, _, k in refs}
            assert kinds <= {"REAL", "BOOLEAN"}, kinds
            plan[slave] = (
                self.slaves[slave].index,
                [(j, r) for j, (_, r, k) in enumerate(refs) if k == "REAL"],
                [(j, r) for j, (_, r, k) in enumerate(refs) if k == "BOOLEAN"],
            )
        rows = {s: [] for s in outputs}
        times = []
        stop_ns = round(stop * NS)
        first = True
        while True:
            if not self.execution.step():
                raise RuntimeError(f"libcosim step failed: {self.execution.status()}")
            if first and self._first_step_done is not None:
                self._first_step_done()
            first = False
            now = self.execution.status().current_time
            times.append(now / NS)
            for slave, (index, reals, bools) in plan.items():
                row = [0.0] * len(outputs[slave])
                if reals:
                    for (j, _), v in zip(reals, observer.last_real_values(index, [r for _, r in reals])):
                        row[j] = v
                if bools:
                    for (j, _), v in zip(bools, observer.last_boolean_values(index, [r for _, r in bools])):
                        row[j] = float(v)
                rows[slave].append(row)
            if now >= stop_ns:
                break
        result = {}
        for slave, names in outputs.items():
            dtype = [("time", float)] + [(n, float) for n in names]
            result[slave] = np.array([(t, *r) for t, r in zip(times, rows[slave])], dtype=dtype)
        return result


def final_values(result: np.ndarray) -> dict[str, float]:
    return {n: float(result[n][-1]) for n in result.dtype.names}


OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"


def osp_at_step(osp: pathlib.Path, h: float, out_dir: pathlib.Path, stop: float | None = None) -> pathlib.Path:
    """A copy of the OspSystemStructure.xml `osp` in `out_dir` with the base step
    and every simulator's step set to `h` (and the end time to `stop`), its FMU
    sources made absolute file URIs so that the copy loads from anywhere."""
    import xml.etree.ElementTree as ET

    ET.register_namespace("", OSP_NS)
    tree = ET.parse(osp)
    root = tree.getroot()
    q = lambda tag: f"{{{OSP_NS}}}{tag}"  # noqa: E731
    root.find(q("BaseStepSize")).text = repr(h)
    if stop is not None and root.find(q("EndTime")) is not None:
        root.find(q("EndTime")).text = repr(stop)
    for sim in root.iter(q("Simulator")):
        if sim.get("stepSize") is not None:
            sim.set("stepSize", repr(h))
        src = pathlib.Path(sim.get("source"))
        if not src.is_absolute():
            src = (osp.parent / src).resolve()
        sim.set("source", src.as_uri())
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "OspSystemStructure.xml"
    tree.write(path, xml_declaration=True, encoding="UTF-8")
    return path


def osp_connections(osp: pathlib.Path) -> list[tuple[str, str, str, str]]:
    """The `VariableConnection`s of an OspSystemStructure.xml as
    (simulator, variable, simulator, variable), in file order."""
    import xml.etree.ElementTree as ET

    root = ET.parse(osp).getroot()
    out = []
    for c in root.iter(f"{{{OSP_NS}}}VariableConnection"):
        a, b = c.findall(f"{{{OSP_NS}}}Variable")
        out.append((a.get("simulator"), a.get("name"), b.get("simulator"), b.get("name")))
    return out


def run_osp(
    osp: pathlib.Path,
    h: float,
    stop: float,
    outputs: dict[str, list[str]],
    work: pathlib.Path,
    zero_start: bool = False,
    initial: dict[str, dict] | None = None,
) -> dict[str, np.ndarray]:
    """The system of the OspSystemStructure.xml `osp` (its initial values, its
    connections) in libcosim at communication step `h` until `stop`.

    `zero_start`: every connected input is forced to 0 over the first step
    (libcosim's override manipulator, released after it), which is what fmpy's
    SSP master does (it starts every connector at 0 and never transfers the
    outputs after initialization), so that the two masters can be compared
    exactly. `initial`: {simulator: {variable: value}} over the file's initial
    values."""
    cosim = Libcosim(osp=osp_at_step(osp, h, work, stop))
    for sim, values in (initial or {}).items():
        for name, value in values.items():
            cosim.initial(sim, name, value)
    manipulator = None
    inputs = []
    if zero_start:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimManipulator import CosimManipulator

        manipulator = CosimManipulator.create_override()
        cosim.execution.add_manipulator(manipulator)
        for a, va, b, vb in osp_connections(osp):
            for sim, var in ((a, va), (b, vb)):
                if cosim.slaves[sim].causality[var] == "INPUT":
                    inputs.append(cosim.variable(sim, var))
        for index, ref, kind in inputs:
            assert kind == "REAL", kind
            manipulator.slave_real_values(index, [ref], [0.0])
        cosim._first_step_done = lambda: [
            manipulator.reset_variables(index, CosimVariableType.REAL, [ref]) for index, ref, _ in inputs
        ]
    return cosim.run(stop, outputs)


def plant_outputs(n_links: int) -> list[str]:
    """The plant FMU's state outputs (the controller FMU's inputs) and its
    end-effector, for an `n_links` arm."""
    arm = [f"arm.q[{i}]" for i in range(1, n_links + 1)]
    rates = [f"arm.dq[{i}]" for i in range(1, n_links + 1)]
    return ["vehicle.x", "vehicle.y", "vehicle.yaw", *arm, "vehicle.dx", "vehicle.dy", "vehicle.dyaw", *rates, "ee.x", "ee.y"]


def tau_outputs(n_links: int) -> list[str]:
    return ["tau_x", "tau_y", "tau_yaw", *[f"tau[{i}]" for i in range(1, n_links + 1)]]


def monolithic_columns(n_links: int) -> dict[str, str]:
    """Plant FMU output -> column of `urvm simulate --dynamics --out` (the
    plant's state is the `*_act` columns)."""
    cols = {"vehicle.x": "xv_act", "vehicle.y": "yv_act", "vehicle.yaw": "qv_act"}
    cols.update({f"arm.q[{i}]": f"q{i}_act" for i in range(1, n_links + 1)})
    cols.update({"vehicle.dx": "dxv_act", "vehicle.dy": "dyv_act", "vehicle.dyaw": "dqv_act"})
    cols.update({f"arm.dq[{i}]": f"dq{i}_act" for i in range(1, n_links + 1)})
    cols.update({"ee.x": "xe_act", "ee.y": "ye_act"})
    return cols


def monolithic(urvm: pathlib.Path, h: float, out: pathlib.Path, scheme: str | None = None, delay: int = 1) -> np.ndarray:
    """`urvm simulate --dynamics --sampled h --delay 1`: the monolithic loop with
    the composed loop's semantics (one controller tick per h on the plant state
    sampled there, its command applied over the next h, tau = 0 over the first;
    the plant integrated by RK4 at dt sub-steps)."""
    import subprocess

    cmd = [str(urvm), "simulate", "--dynamics", "--sampled", repr(h), "--delay", str(delay), "--out", str(out), "--quiet"]
    if scheme is not None:
        cmd += ["--scheme", scheme]
    subprocess.run(cmd, check=True)
    return np.genfromtxt(out, delimiter=",", names=True)


def on_common_times(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """The rows of `a` and `b` (structured arrays with a `time` column) at the
    times that both have."""
    ia = np.round(a["time"] / tol).astype(np.int64)
    ib = np.round(b["time"] / tol).astype(np.int64)
    common, xa, xb = np.intersect1d(ia, ib, return_indices=True)
    return a[xa], b[xb]


def fmpy_ssp(ssp: pathlib.Path, h: float, stop: float) -> np.ndarray:
    """The SSP `ssp` in fmpy's SSP master (fmpy.ssp.simulation.simulate_ssp) at
    communication step `h`, with the SSD's own parameter set.

    fmpy 0.3's master, read for this: every connector starts at 0.0 and the
    outputs after initialization are never transferred (the first step's
    inputs are all 0); then, per step, each component gets its inputs, is
    stepped, and its outputs are read, and the connections are applied after
    all components stepped (Jacobi, as libcosim). Its time accumulates
    (`t += h`, so at 1 ms it takes one step past 12 s), and each row holds
    the outputs after the step under the step's START time: the returned
    `time` column is shifted by `h` to the time the values belong to. It
    sets Real, Integer and Boolean variables only (a String raises
    "Unsupported type"): String parameters stay at their start values, and
    simulate_ssp applies only the parameter set it is given."""
    from types import SimpleNamespace

    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(ssp))
    sets = [v for b in ssd.system.parameterBindings for v in b.parameterValues]
    parameters = SimpleNamespace(parameters=[p for s in sets for p in s.parameters if p.type != "String"])
    res = simulate_ssp(str(ssp), stop_time=stop, step_size=h, parameter_set=parameters).copy()
    res["time"] = res["time"] + h
    return res
