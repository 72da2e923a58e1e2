"""fmi2Reset and a rerun give the first run; a thousand instantiate/free cycles
do not grow the process's memory."""

import numpy as np

from fmu_host import Host, Log, make_callbacks, resource_uri, rss_kib


def test_reset_then_rerun_is_the_first_run(unzipdir):
    h = Host(unzipdir).start({"scheme": "robust-task-priority", "resolver.rho_bar": 1.2})
    first = h.run(300, 0.01)
    h.slave.reset()
    h.start({"scheme": "robust-task-priority", "resolver.rho_bar": 1.2})
    assert np.array_equal(h.run(300, 0.01), first)
    # Reset from the Terminated state, then the defaults.
    h.slave.terminate()
    h.slave.reset()
    h.start()
    # Back to the start values.
    assert h.get_string("scheme") == "dexterous-strict"
    assert h.get(["resolver.rho_bar"])[0] == 1.3
    default = Host(unzipdir, "d").start()
    assert np.array_equal(h.run(100, 0.01), default.run(100, 0.01))
    h.free()
    default.free()


def test_a_thousand_instantiate_free_cycles_do_not_grow_memory(unzipdir, md):
    h = Host(unzipdir, "keep")  # keeps the library loaded
    s = h.slave
    log = Log()
    cb = make_callbacks(log)
    guid = md.guid.encode()

    def cycle():
        c = s.fmi2Instantiate(b"cycle", 1, guid, resource_uri(unzipdir), cb, 0, 0)
        assert c is not None
        s.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        s.fmi2EnterInitializationMode(c)
        s.fmi2ExitInitializationMode(c)
        assert s.fmi2DoStep(c, 0.0, 0.01, 1) == 0
        s.fmi2Terminate(c)
        return c

    # What 200 live instances take, to know what a leak would look like.
    for _ in range(100):
        s.fmi2FreeInstance(cycle())
    before = rss_kib()
    live = [cycle() for _ in range(200)]
    per_instance = max(rss_kib() - before, 1) / 200
    for c in live:
        s.fmi2FreeInstance(c)

    before = rss_kib()
    for _ in range(1000):
        s.fmi2FreeInstance(cycle())
    growth = rss_kib() - before
    print(f"RSS growth over 1000 cycles: {growth} KiB; one live instance: {per_instance:.1f} KiB")
    assert log.errors() == []
    # A leak of every instance would grow ~1000 * per_instance KiB.
    assert growth < max(256, 0.1 * 1000 * per_instance), (growth, per_instance)
    h.free()
