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
        while True:
            if not self.execution.step():
                raise RuntimeError(f"libcosim step failed: {self.execution.status()}")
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
