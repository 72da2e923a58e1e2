"""libcosim, the Open Simulation Platform's co-simulation engine (through
libcosimpy), runs fmu/urvm.fmu as fmpy does: for one FMU both masters make the
same fmi2DoStep calls, so every output agrees bit for bit. Parameters given to
libcosim as initial values reach the FMU, the scheme among them: libcosim
ignores FMI 2.0 Enumerations, so `scheme` is a String parameter."""

import sys

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_host import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
from cosim_masters import Libcosim  # noqa: E402

H = 0.01
STOP = 12.0


def real_outputs(md):
    return [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def both(fmu_path, md, start_values):
    outputs = real_outputs(md)
    cosim = Libcosim(step=H)
    cosim.add("urvm", fmu_path)
    for name, value in start_values.items():
        cosim.initial("urvm", name, value)
    lc = cosim.run(STOP, {"urvm": outputs})["urvm"]
    fm = simulate_fmu(str(fmu_path), start_values=start_values, output=outputs, output_interval=H)
    return outputs, lc, fm


@pytest.mark.parametrize("dynamics", [True, False])
def test_libcosim_reproduces_fmpy_bit_for_bit(fmu_path, md, dynamics):
    outputs, lc, fm = both(fmu_path, md, {"dynamics": dynamics})
    # fmpy records t = 0 too; libcosim from its first step on.
    assert len(lc) == len(fm) - 1 == round(STOP / H)
    np.testing.assert_allclose(lc["time"], fm["time"][1:], rtol=0, atol=1e-12)
    for name in outputs:
        diff = np.max(np.abs(lc[name] - fm[name][1:]))
        assert diff == 0.0, f"{name}: libcosim and fmpy differ by {diff:g}"


def test_initial_values_set_in_libcosim_reach_the_fmu(fmu_path, md):
    start = {"resolver.lambda": 4.0, "resolver.rho_bar": 1.2, "control.saturate": False}
    outputs, lc, fm = both(fmu_path, md, start)
    for name in outputs:
        assert np.array_equal(lc[name], fm[name][1:]), name
    # ... and they matter: the default run differs.
    default = simulate_fmu(str(fmu_path), output=["rho"], output_interval=H)
    assert np.max(np.abs(default["rho"][1:] - lc["rho"])) > 1e-3


def test_the_scheme_is_set_in_libcosim(fmu_path, md):
    rho = {}
    for scheme in ("robust-task-priority", "dexterous-strict"):
        outputs, lc, fm = both(fmu_path, md, {"scheme": scheme})
        for name in outputs:
            assert np.array_equal(lc[name], fm[name][1:]), f"{scheme}: {name}"
        rho[scheme] = lc["rho"]
    # Eq. 16 stretches the arm out (rho -> 0.007); dexterous-strict keeps rho > 1.1.
    assert rho["robust-task-priority"].min() < 0.05
    assert rho["dexterous-strict"].min() > 1.1
