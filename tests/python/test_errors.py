"""Wrong GUIDs, wrong call orders, NaN inputs and out-of-range parameters give an
error status and a log message, and the process (and the instance) lives on."""

import math

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions

from fmu_host import Host, Log, make_callbacks, resource_uri

ERROR = 3
DISCARD = 2


def raw_instantiate(unzipdir, md, name=b"raw", kind=1, guid=None, callbacks=None):
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir), modelIdentifier="urvm", instanceName="raw")
    log = Log()
    cb = callbacks if callbacks is not None else make_callbacks(log)
    c = s.fmi2Instantiate(name, kind, (guid or md.guid).encode(), resource_uri(unzipdir), cb, 0, 0)
    return s, c, log, cb


def test_wrong_guid_is_refused_with_a_message(unzipdir, md):
    with pytest.raises(Exception, match="Failed to instantiate"):
        Host(unzipdir, guid="{00000000-1111-2222-3333-444444444444}")
    s, c, log, _ = raw_instantiate(unzipdir, md, guid="{wrong}")
    assert c is None
    assert "wrong GUID {wrong}" in log.last_error()
    assert md.guid in log.last_error()


def test_model_exchange_and_empty_names_are_refused(unzipdir, md):
    s, c, log, _ = raw_instantiate(unzipdir, md, kind=0)
    assert c is None and "Co-Simulation only" in log.last_error()
    s, c, log, _ = raw_instantiate(unzipdir, md, name=b"")
    assert c is None and "instanceName" in log.last_error()
    s, c, log, _ = raw_instantiate(unzipdir, md, name=None)
    assert c is None and "instanceName" in log.last_error()


def test_a_missing_logger_is_refused_on_stderr(unzipdir, md, capfd):
    cb = fmi2CallbackFunctions()  # every callback NULL
    s, c, _, _ = raw_instantiate(unzipdir, md, callbacks=cb)
    assert c is None
    assert "no logger" in capfd.readouterr().err


def expect_error(host, call, fragment):
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == ERROR
    assert fragment in host.log.last_error(), host.log.text()


def test_wrong_call_order_is_an_illegal_call_sequence(unzipdir):
    h = Host(unzipdir)
    s = h.slave
    expect_error(h, lambda: s.doStep(0.0, 0.01), "Illegal call sequence: fmi2DoStep is not allowed in state Instantiated")
    expect_error(h, lambda: s.getReal([h.vr["rho"]]), "Illegal call sequence: fmi2GetReal")
    expect_error(h, lambda: s.exitInitializationMode(), "Illegal call sequence: fmi2ExitInitializationMode")
    expect_error(h, lambda: s.terminate(), "Illegal call sequence: fmi2Terminate")
    h.start()
    expect_error(h, lambda: s.setupExperiment(startTime=0.0), "Illegal call sequence: fmi2SetupExperiment")
    expect_error(h, lambda: s.enterInitializationMode(), "Illegal call sequence: fmi2EnterInitializationMode")
    expect_error(h, lambda: s.fmi2CancelStep(s.component), "Illegal call sequence: fmi2CancelStep")
    expect_error(h, lambda: s.doStep(0.5, 0.01), "is not the FMU's time")
    expect_error(h, lambda: s.doStep(0.0, -0.01), "communicationStepSize must be finite and > 0")
    expect_error(h, lambda: s.doStep(0.0, 20.0), "past the stop time")
    # Still fine.
    h.step(0.01)
    s.terminate()
    expect_error(h, lambda: s.doStep(0.01, 0.01), "not allowed in state Terminated")
    assert math.isfinite(h.get(["rho"])[0])  # reading after terminate is legal
    s.freeInstance()


def test_nan_inputs_and_out_of_range_parameters_are_refused_and_the_instance_goes_on(unzipdir):
    h = Host(unzipdir)
    s = h.slave
    expect_error(h, lambda: h.set("geometry.r", -1.0), "`geometry.r` = -1 is below its minimum 0")
    expect_error(h, lambda: h.set("geometry.l[2]", math.nan), "must be finite")
    expect_error(h, lambda: h.set("resolver.Winv[3]", 0.0), "below its minimum")
    expect_error(h, lambda: h.set("trajectory.n_waypoints", 20), "above its maximum 8")
    expect_error(h, lambda: h.set("scheme", "dexterous-lax"), "must be one of min-norm, projected-gradient, task-priority, robust-task-priority, dexterous, dexterous-strict")
    expect_error(h, lambda: h.set("dt", math.inf), "must be finite")
    expect_error(h, lambda: h.set("rho", 1.0), "is an output")
    expect_error(h, lambda: s.setReal([h.vr["scheme"]], [1.0]), "is of type String")
    expect_error(h, lambda: s.setReal([12345], [1.0]), "unknown value reference 12345")
    h.start({"external_reference": True, "dynamics": False})
    expect_error(h, lambda: h.set("cmd.x", math.nan), "`cmd.x` must be finite")
    expect_error(h, lambda: h.set("cmd.vy", -math.inf), "`cmd.vy` must be finite")
    expect_error(h, lambda: h.set("geometry.r", 2.0), "fixed parameter")
    expect_error(h, lambda: h.set("resolver.rho_bar", math.nan), "must be finite")
    # Nothing was set: the instance steps on with its previous values.
    rows = h.run(50, 0.01, ["ee.x", "ee.y", "ee.error", "geometry.r", "resolver.rho_bar"])
    assert all(math.isfinite(x) for x in rows.ravel())
    assert rows[-1, 2] < 1e-9 and rows[-1, 3] == 1.0 and rows[-1, 4] == 1.3
    # Legal changes at a communication point: an input and a tunable parameter.
    h.set("cmd.x", 2.9)
    h.set("resolver.rho_bar", 1.2)
    h.run(300, 0.01)
    assert h.get(["ee.x"])[0] == pytest.approx(2.9, abs=1e-6)
    h.free()


def test_debug_logging_accepts_declared_categories_only(unzipdir, md):
    h = Host(unzipdir)
    declared = [c.name for c in md.logCategories]
    assert declared == ["logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logCalls"]
    h.slave.setDebugLogging(True, declared)
    expect_error(h, lambda: h.slave.setDebugLogging(True, ["logEverything"]), "unknown log category `logEverything`")
    h.start()
    h.step(0.01)
    calls = [r.message for r in h.log.records if r.category == "logCalls"]
    assert any(m.startswith("fmi2DoStep(currentCommunicationPoint=0") for m in calls)
    events = [r.message for r in h.log.records if r.category == "logEvents"]
    assert any("initialized: scheme dexterous" in m for m in events)
    h.slave.setDebugLogging(False, [])
    n = len(h.log.records)
    h.step(0.01)
    assert len(h.log.records) == n  # all off, and no error to report
    h.free()


def test_messages_are_passed_verbatim_not_as_printf_formats(unzipdir, md):
    # A '%' in the instance name and in a message must come out as is.
    s, c, log, cb = raw_instantiate(unzipdir, md, name=b"100%s %n %d")
    assert c is not None
    s.component = c
    s.callbacks = cb
    with pytest.raises(FMICallException):
        s.doStep(0.0, 0.01)
    assert log.records[-1].instance == "100%s %n %d"
    assert "Illegal call sequence" in log.last_error()
    s.fmi2FreeInstance(c)


def test_unsupported_functions_say_so(unzipdir):
    h = Host(unzipdir).start()
    s = h.slave
    expect_error(
        h,
        lambda: s.getDirectionalDerivative([h.vr["rho"]], [h.vr["cmd.x"]], [1.0]),
        "fmi2GetDirectionalDerivative: not supported",
    )
    expect_error(h, lambda: s.setRealInputDerivatives([h.vr["cmd.x"]], [1], [0.1]), "not supported")
    expect_error(h, lambda: s.getRealOutputDerivatives([h.vr["rho"]], [1]), "not supported")
    assert s.getRealStatus(2) == 0.0  # fmi2LastSuccessfulTime
    h.step(0.25)
    assert s.getRealStatus(2) == pytest.approx(0.25)
    assert s.getBooleanStatus(3) is False  # fmi2Terminated
    with pytest.raises(FMICallException) as e:
        s.getStatus(0)  # fmi2DoStepStatus: no asynchronous step
    assert e.value.status == DISCARD
    h.free()
