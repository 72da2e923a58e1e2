"""The controller and plant FMUs (`urvm_controller.fmu`, `urvm_plant.fmu`) and
the system structure files of `urvm fmu`, for arms of 1, 3 and 6 links: fmpy's
validation and fmutool's check of all three FMUs, names that wire by name, the
GUID following the structure, the state machine, bad inputs, FMU states bit
for bit, reset, many instances, the plant's free motion, and the controller
and plant stepped side by side by a tiny master here reproducing the
monolithic `urvm simulate --sampled H --delay 1`."""

from __future__ import annotations

import ctypes
import math
import pathlib
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.ssp.ssd import read_ssd
from fmpy.validation import validate_fmu

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from fmu_host import ROOT, Host  # noqa: E402

URVM = ROOT / "target" / "release" / "urvm"
ERROR = 3
ARMS = {1: "1.5", 3: "1,1,1", 6: "0.6,0.6,0.5,0.5,0.4,0.4"}
COMPONENTS = ["urvm_controller", "urvm_plant"]
FMUS = ["urvm"] + COMPONENTS
OSP_NS = {"osp": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}


@pytest.fixture(scope="session")
def bundles(tmp_path_factory):
    """`urvm fmu --links ... --out-dir DIR` for each arm of ARMS (built once)."""
    cache = {}

    def get(n: int, links: str | None = None) -> pathlib.Path:
        links = links or ARMS[n]
        if links not in cache:
            d = tmp_path_factory.mktemp(f"fmu{n}")
            subprocess.run([str(URVM), "fmu", "--links", links, "--out-dir", str(d)], check=True, cwd=ROOT,
                           capture_output=True)
            cache[links] = d
        return cache[links]

    return get


@pytest.fixture(scope="session")
def unzipped(bundles, tmp_path_factory):
    cache = {}

    def get(n: int, fmu: str) -> pathlib.Path:
        key = (n, fmu)
        if key not in cache:
            d = tmp_path_factory.mktemp(f"{fmu}{n}")
            extract(str(bundles(n) / f"{fmu}.fmu"), str(d))
            cache[key] = d
        return cache[key]

    return get


class Component(Host):
    """A Host that also sets String parameters (by name)."""

    def set(self, name, value):
        if self.var[name].type == "String":
            self.slave.setString([self.vr[name]], [str(value)])
        else:
            super().set(name, value)

    def values(self, names):
        return self.get(names)


def names_of(md, causality, ty=None):
    return [v.name for v in md.modelVariables if v.causality == causality and ty in (None, v.type)]


def state_names(n):
    q = ["vehicle.x", "vehicle.y", "vehicle.yaw"] + [f"arm.q[{i}]" for i in range(1, n + 1)]
    v = ["vehicle.dx", "vehicle.dy", "vehicle.dyaw"] + [f"arm.dq[{i}]" for i in range(1, n + 1)]
    tau = ["tau_x", "tau_y", "tau_yaw"] + [f"tau[{i}]" for i in range(1, n + 1)]
    return q, v, tau


# --- packaging and validation ------------------------------------------------------------


@pytest.mark.parametrize("n", sorted(ARMS))
@pytest.mark.parametrize("fmu", FMUS)
def test_every_fmu_passes_fmpy_validation_and_fmutool_check(bundles, n, fmu):
    path = bundles(n) / f"{fmu}.fmu"
    assert validate_fmu(str(path)) == []
    fmutool = pathlib.Path(sys.executable).parent / "fmutool"
    p = subprocess.run([str(fmutool), "-input", str(path), "-check"], capture_output=True, text=True)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "compliant with FMI-2.0" in out, out
    assert "No semantic error" in out, out
    assert "ERROR" not in out, out
    with zipfile.ZipFile(path) as z:
        assert f"binaries/linux64/{fmu}.so" in z.namelist()
        s = z.read("resources/structure.txt").decode()
        assert f"model = {fmu}" in s


@pytest.mark.parametrize("n", sorted(ARMS))
def test_the_components_wire_by_name_with_units_and_descriptions(bundles, n):
    c = read_model_description(str(bundles(n) / "urvm_controller.fmu"))
    p = read_model_description(str(bundles(n) / "urvm_plant.fmu"))
    q, v, tau = state_names(n)
    cv = {x.name: x for x in c.modelVariables}
    pv = {x.name: x for x in p.modelVariables}
    for name in q + v:
        assert pv[name].causality == "output" and cv[name].causality == "input", name
        assert pv[name].unit == cv[name].unit, name
    for name in tau:
        assert cv[name].causality == "output" and pv[name].causality == "input", name
        assert cv[name].unit == pv[name].unit, name
    # Nothing else wires by name: the other inputs are the pilot's and the environment's.
    assert set(names_of(c, "input")) & set(names_of(p, "output")) == set(q + v)
    assert set(names_of(p, "input")) & set(names_of(c, "output")) == set(tau)
    for md in (c, p):
        for x in md.modelVariables:
            assert x.description, x.name
            assert x.type != "Real" or x.unit, x.name
    # No output depends directly on an input: no algebraic loop between them.
    for md in (c, p):
        assert all(not u.dependencies for u in md.outputs)
    assert c.coSimulation.modelIdentifier == "urvm_controller"
    assert next(x for x in c.modelVariables if x.name == "scheme").type == "String"


def test_the_guid_follows_the_structure(bundles):
    guids = {}
    for links in ["1.5", "1,1,1", "1,1,0.5", "0.6,0.6,0.5,0.5,0.4,0.4"]:
        d = bundles(len(links.split(",")), links)
        for f in FMUS:
            guids[(links, f)] = read_model_description(str(d / f"{f}.fmu")).guid
    assert len(set(guids.values())) == len(guids)
    # The same structure gives the same GUID.
    again = read_model_description(str(bundles(3) / "urvm_plant.fmu")).guid
    assert again == guids[("1,1,1", "urvm_plant")]


def test_a_host_with_a_foreign_guid_is_refused(unzipped, bundles):
    other = read_model_description(str(bundles(6) / "urvm_controller.fmu")).guid
    with pytest.raises(Exception, match="Failed to instantiate"):
        Component(unzipped(3, "urvm_controller"), guid=other)


# --- system structure files -------------------------------------------------------------


@pytest.mark.parametrize("n", sorted(ARMS))
def test_the_ssp_validates_and_connects_every_state_and_command(bundles, n):
    ssp = bundles(n) / "urvm_loop.ssp"
    ssd = read_ssd(str(ssp), validate=True)  # against the SSP 1.0 schema
    comps = {e.name: e for e in ssd.system.elements}
    assert {c: comps[c].source for c in comps} == {
        "controller": "resources/urvm_controller.fmu",
        "plant": "resources/urvm_plant.fmu",
    }
    with zipfile.ZipFile(ssp) as z:
        inside = set(z.namelist())
        for c in comps.values():
            assert c.source in inside
            # The packed FMUs are those of the folder.
            assert z.read(c.source) == (bundles(n) / pathlib.Path(c.source).name).read_bytes()
    q, v, tau = state_names(n)
    conns = {(k.startElement, k.startConnector, k.endElement, k.endConnector) for k in ssd.system.connections}
    expected = {("plant", x, "controller", x) for x in q + v} | {("controller", x, "plant", x) for x in tau}
    assert conns == expected
    # Every input connector is connected (fmpy's master needs it).
    for c in comps.values():
        for k in c.connectors:
            if k.kind == "input":
                assert any(e[2] == c.name and e[3] == k.name for e in conns), k.name
    params = {p.name: (p.type, p.value) for p in ssd.system.parameterBindings[0].parameterValues[0].parameters}
    assert params["controller.scheme"] == ("String", "dexterous-strict")
    assert params["plant.dt"] == ("Real", "0.001")
    assert float(params["plant.q0.arm.q[1]"][1]) == pytest.approx(math.pi / 3, abs=1e-15)


@pytest.mark.parametrize("n", sorted(ARMS))
def test_the_osp_structure_names_the_fmus_beside_it_and_wires_outputs_to_inputs(bundles, n):
    d = bundles(n) / "urvm_loop_osp"
    root = ET.parse(d / "OspSystemStructure.xml").getroot()
    assert root.get("version") == "0.1"
    assert float(root.find("osp:BaseStepSize", OSP_NS).text) == 1e-3
    mds = {}
    for s in root.findall("osp:Simulators/osp:Simulator", OSP_NS):
        src = d / s.get("source")
        assert src.is_file()
        md = read_model_description(str(src))
        mds[s.get("name")] = {x.name: x for x in md.modelVariables}
        for iv in s.findall("osp:InitialValues/osp:InitialValue", OSP_NS):
            var = mds[s.get("name")][iv.get("variable")]
            assert var.causality == "parameter"
            assert iv[0].tag.endswith(var.type)
    assert set(mds) == {"controller", "plant"}
    scheme = root.find(".//osp:Simulator[@name='controller']//osp:InitialValue[@variable='scheme']/osp:String", OSP_NS)
    assert scheme.get("value") == "dexterous-strict"
    pairs = []
    for c in root.findall("osp:Connections/osp:VariableConnection", OSP_NS):
        a, b = c.findall("osp:Variable", OSP_NS)
        assert a.get("name") == b.get("name")
        assert mds[a.get("simulator")][a.get("name")].causality == "output"
        assert mds[b.get("simulator")][b.get("name")].causality == "input"
        pairs.append((a.get("simulator"), a.get("name")))
    q, v, tau = state_names(n)
    assert sorted(pairs) == sorted([("plant", x) for x in q + v] + [("controller", x) for x in tau])


# --- the FMI suite on the components ---------------------------------------------------


def expect_error(host, call, fragment):
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == ERROR
    assert fragment in host.log.last_error(), host.log.text()


@pytest.mark.parametrize("fmu", COMPONENTS)
def test_wrong_call_order_and_bad_values_are_refused_and_the_instance_goes_on(unzipped, fmu):
    h = Component(unzipped(3, fmu), fmu)
    s = h.slave
    first_output = names_of(h.md, "output", "Real")[0]
    first_input = names_of(h.md, "input")[0]
    expect_error(h, lambda: s.doStep(0.0, 0.001), "Illegal call sequence")
    expect_error(h, lambda: s.getReal([h.vr[first_output]]), "Illegal call sequence")
    expect_error(h, lambda: h.set("geometry.r", -1.0), "below its minimum")
    expect_error(h, lambda: h.set("geometry.l[2]", math.nan), "must be finite")
    expect_error(h, lambda: h.set(first_output, 1.0), "is an output")
    if fmu == "urvm_controller":
        expect_error(h, lambda: h.set("scheme", "fastest"), "must be one of")
        expect_error(h, lambda: h.set("control.Kc", -1.0), "below its minimum")
    else:
        expect_error(h, lambda: h.set("dt", 0.0), "below its minimum")
        expect_error(h, lambda: h.set("plant.vehicle.mass", -5.0), "below its minimum")
    h.start(stop=1.0)
    expect_error(h, lambda: h.set(first_input, math.nan), "must be finite")
    expect_error(h, lambda: h.set("geometry.r", 2.0), "fixed parameter")
    expect_error(h, lambda: s.doStep(0.5, 0.001), "is not the FMU's time")
    expect_error(h, lambda: s.doStep(0.0, -0.001), "communicationStepSize must be finite and > 0")
    expect_error(h, lambda: s.doStep(0.0, 2.0), "past the stop time")
    rows = h.run(20, 0.001, names_of(h.md, "output", "Real"))
    assert np.isfinite(rows).all()
    h.free()


def test_a_model_the_parameters_make_inconsistent_is_refused_at_initialization(unzipped):
    h = Component(unzipped(3, "urvm_plant"), "p")
    # Not positive semi-definite: refused by the model's own check, with a message.
    h.set("plant.vehicle.added_mass[1,2]", 1e6)
    h.slave.setupExperiment(startTime=0.0)
    h.slave.enterInitializationMode()
    with pytest.raises(FMICallException):
        h.slave.exitInitializationMode()
    assert "positive semi-definite" in h.log.last_error(), h.log.text()
    h.slave.freeInstance()


class Pair:
    """A controller and a plant stepped side by side, as a co-simulation master
    that exchanges values between steps does (Jacobi): both step from t_k on
    the other's outputs at t_k."""

    def __init__(self, unzipped, n, tag="", controller_values=None, plant_values=None, stop=12.0):
        self.n = n
        self.c = Component(unzipped(n, "urvm_controller"), f"controller{tag}")
        self.p = Component(unzipped(n, "urvm_plant"), f"plant{tag}")
        self.c.start(controller_values or {}, stop=stop)
        self.p.start(plant_values or {}, stop=stop)
        q, v, tau = state_names(n)
        self.state = q + v
        self.tau = tau
        self.cs = [self.c.vr[x] for x in self.state]
        self.ps = [self.p.vr[x] for x in self.state]
        self.ct = [self.c.vr[x] for x in tau]
        self.pt = [self.p.vr[x] for x in tau]

    def step(self, h):
        y = self.p.slave.getReal(self.ps)
        u = self.c.slave.getReal(self.ct)
        self.c.slave.setReal(self.cs, y)
        self.p.slave.setReal(self.pt, u)
        self.c.step(h)
        self.p.step(h)

    def run(self, steps, h, names=("vehicle.x", "arm.q[1]", "ee.x", "ee.y")):
        rows = []
        for _ in range(steps):
            self.step(h)
            rows.append(np.concatenate([self.p.get(list(names)), self.c.get(["tau_x", "rho"])]))
        return np.array(rows)

    def free(self):
        self.c.free()
        self.p.free()


def test_fmu_states_round_trip_bit_for_bit_in_the_same_and_in_new_instances(unzipped):
    a = Pair(unzipped, 3, "a")
    a.run(500, 1e-3)
    # The host's clock as it was (the controller's sample time is the
    # difference of the communication points, to the last bit).
    t_saved = a.c.time
    states = [x.slave.getFMUstate() for x in (a.c, a.p)]
    blobs = [bytes(x.slave.serializeFMUstate(s)) for x, s in zip((a.c, a.p), states)]
    ra = a.run(300, 1e-3)
    for x, s in zip((a.c, a.p), states):
        x.slave.setFMUstate(s)
        x.time = t_saved
    assert np.array_equal(a.run(300, 1e-3), ra)
    b = Pair(unzipped, 3, "b")
    for x, blob in zip((b.c, b.p), blobs):
        x.slave.setFMUstate(x.slave.deSerializeFMUstate(blob))
        x.time = t_saved
    assert np.array_equal(b.run(300, 1e-3), ra)
    # A controller state does not restore into a plant.
    with pytest.raises(FMICallException):
        b.p.slave.deSerializeFMUstate(blobs[0])
    for x, s in zip((a.c, a.p), states):
        x.slave.freeFMUstate(s)
    a.free()
    b.free()


def test_reset_then_rerun_is_the_first_run_and_instances_are_independent(unzipped):
    a = Pair(unzipped, 3, "a", {"scheme": "robust-task-priority"})
    first = a.run(300, 1e-3)
    for x, vals in ((a.c, {"scheme": "robust-task-priority"}), (a.p, {})):
        x.slave.reset()
        x.start(vals)
    assert np.array_equal(a.run(300, 1e-3), first)
    # Twenty pairs stepped interleaved give each the run it gives alone.
    pairs = [Pair(unzipped, 3, f"m{i}", {"resolver.rho_bar": 1.2 + 0.01 * i}) for i in range(20)]
    rows = [[] for _ in pairs]
    for _ in range(100):
        for r, p in zip(rows, pairs):
            p.step(1e-3)
            r.append(p.p.get(["ee.x", "vehicle.x"]))
    alone = Pair(unzipped, 3, "alone", {"resolver.rho_bar": 1.2 + 0.01 * 7})
    assert np.array_equal(alone.run(100, 1e-3, ("ee.x", "vehicle.x"))[:, :2], np.array(rows[7]))
    for p in pairs + [a, alone]:
        p.free()


# --- the plant --------------------------------------------------------------------------


def no_drag(n):
    d = {}
    for i in range(1, 4):
        d[f"plant.vehicle.linear_drag[{i}]"] = 0.0
        d[f"plant.vehicle.quadratic_drag[{i}]"] = 0.0
    for i in range(1, n + 1):
        for f in ("drag_coefficient", "linear_drag", "skin_friction_coefficient"):
            d[f"plant.link[{i}].{f}"] = 0.0
    return d


@pytest.mark.parametrize("n", sorted(ARMS))
def test_the_plant_at_zero_tau_moves_freely_conserving_energy_and_momentum(unzipped, n):
    q, v, tau = state_names(n)
    start = {f"qd0.{x}": 0.3 * (-1) ** i for i, x in enumerate(v)}
    p = Component(unzipped(n, "urvm_plant"), "free").start({**no_drag(n), **start}, stop=5.0)
    e0, px0, py0 = p.get(["energy.kinetic", "momentum.x", "momentum.y"])
    rows = p.run(500, 0.01, ["energy.kinetic", "momentum.x", "momentum.y"] + q)
    assert e0 > 100.0
    # RK4 at 1 ms: energy and momentum to ~1e-10 relative over 5 s of free motion.
    assert np.max(np.abs(rows[:, 0] - e0)) < 1e-9 * e0
    assert np.max(np.abs(rows[:, 1] - px0)) < 1e-9 * abs(px0) + 1e-9
    assert np.max(np.abs(rows[:, 2] - py0)) < 1e-9 * abs(py0) + 1e-9
    assert np.ptp(rows[:, 3]) > 0.1  # it did move
    p.free()
    # With drag the same motion loses energy monotonically.
    d = Component(unzipped(n, "urvm_plant"), "drag").start(start, stop=5.0)
    e = d.run(500, 0.01, ["energy.kinetic"])[:, 0]
    assert np.all(np.diff(e) < 0) and e[-1] < 0.5 * e0
    d.free()


def test_the_plant_lands_on_communication_points_off_its_grid(unzipped):
    q, v, tau = state_names(3)
    start = {f"qd0.{x}": 0.2 for x in v}
    a = Component(unzipped(3, "urvm_plant"), "a").start(start, stop=1.0)
    b = Component(unzipped(3, "urvm_plant"), "b").start(start, stop=1.0)
    for h in [0.0125, 0.0005, 0.002, 0.1]:
        a.step(h)
    b.step(0.115)
    # The same sub-steps of 1 ms up to 0.0125 and a 0.5 ms one, then whole
    # steps again: equal to rounding.
    np.testing.assert_allclose(a.get(q + v), b.get(q + v), rtol=0, atol=1e-12)
    assert a.slave.getRealStatus(2) == pytest.approx(0.115)
    a.free()
    b.free()


# --- the composed loop vs the monolithic sampled mode -----------------------------------


def cli_sampled(n, h, out):
    cmd = [str(URVM), "simulate", "--dynamics", "--scheme", "dexterous-strict", "--links", ARMS[n],
           "--sampled", str(h), "--delay", "1", "--out", str(out), "--quiet"]
    subprocess.run(cmd, check=True, cwd=ROOT)
    return np.genfromtxt(out, delimiter=",", names=True)


@pytest.mark.parametrize("n", sorted(ARMS))
def test_controller_and_plant_stepped_side_by_side_are_the_monolithic_sampled_loop(unzipped, tmp_path, n):
    h = 1e-3
    ref = cli_sampled(n, h, tmp_path / "sampled.csv")
    # The CLI's rows are the states at t = k h, k = 0 .. 11999 (12 s).
    steps = len(ref) - 1 if n == 3 else 3000
    assert ref["time"][steps] == pytest.approx(steps * h, abs=1e-12)
    pair = Pair(unzipped, n, "loop", stop=12.0)
    q, v, tau = state_names(n)
    cli_q = ["xv_act", "yv_act", "qv_act"] + [f"q{i}_act" for i in range(1, n + 1)]
    cli_v = ["dxv_act", "dyv_act", "dqv_act"] + [f"dq{i}_act" for i in range(1, n + 1)]
    worst = 0.0
    for k in range(1, steps + 1):
        pair.step(h)
        if k % 10 == 0 or k == steps:
            got = pair.p.get(q + v)
            want = np.array([ref[c][k] for c in cli_q + cli_v])
            worst = max(worst, float(np.max(np.abs(got - want))))
    print(f"n = {n}: largest |FMU pair - urvm simulate --sampled {h} --delay 1| over {steps} steps: {worst:.3e}")
    assert worst < 1e-9
    pair.free()
