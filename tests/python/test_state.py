"""FMU states: saved, serialized, restored into another instance, bit for bit;
stale and foreign blobs refused; instances side by side independent."""

import struct

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

from conftest import SCHEMES
from fmu_host import Host

H = 0.01


def test_state_serialized_and_restored_in_a_second_instance_continues_bit_for_bit(unzipdir):
    a = Host(unzipdir, "a").start()
    a.run(500, H)  # to 5 s, through the rho < rho_bar episode's start
    state = a.slave.getFMUstate()
    blob = a.slave.serializeFMUstate(state)
    assert bytes(blob[:8]) == b"URVMFMU\0"
    ra = a.run(300, H)

    b = Host(unzipdir, "b").start()
    state_b = b.slave.deSerializeFMUstate(blob)
    b.slave.setFMUstate(state_b)
    b.time = 5.0
    rb = b.run(300, H)
    assert np.array_equal(ra, rb)

    # Rewind the first instance with the unserialized state: the same again.
    a.slave.setFMUstate(state)
    a.time = 5.0
    assert np.array_equal(a.run(300, H), ra)

    # A state restored into an instance that was only instantiated.
    c = Host(unzipdir, "c")
    c.slave.setFMUstate(c.slave.deSerializeFMUstate(blob))
    c.time = 5.0
    assert np.array_equal(c.run(300, H), ra)

    for h, s in [(a, state), (b, state_b)]:
        h.slave.freeFMUstate(s)
    for h in (a, b, c):
        h.free()


def test_state_carries_parameters_and_reference_mode(unzipdir):
    a = Host(unzipdir, "a").start({"scheme": "robust-task-priority", "resolver.rho_bar": 1.1})
    a.run(100, H)
    blob = a.slave.serializeFMUstate(a.slave.getFMUstate())
    b = Host(unzipdir, "b").start()  # dexterous, rho_bar 1.3
    b.slave.setFMUstate(b.slave.deSerializeFMUstate(blob))
    assert b.get_string("scheme") == "robust-task-priority"
    assert b.get(["resolver.rho_bar"])[0] == 1.1
    b.time = a.time
    assert np.array_equal(a.run(100, H), b.run(100, H))


def corrupt(blob, offset, value):
    b = bytearray(blob)
    b[offset : offset + len(value)] = value
    return bytes(b)


@pytest.mark.parametrize(
    "what, edit, message",
    [
        ("stale format version", lambda b: corrupt(b, 8, struct.pack("<H", 1)), "format version 1"),
        ("another FMU's GUID", lambda b: corrupt(b, 24, b"\x00" * 8), "another FMU"),
        ("truncated", lambda b: b[:-9], "bytes, expected"),
        ("flipped bit", lambda b: corrupt(b, 100, bytes([b[100] ^ 1])), "checksum"),
        ("not a state", lambda b: b"PK\x03\x04" + bytes(200), "not a serialized urvm FMU state"),
    ],
)
def test_stale_or_foreign_blobs_are_refused_and_the_instance_lives_on(unzipdir, what, edit, message):
    a = Host(unzipdir, "a").start()
    a.run(10, H)
    blob = bytes(a.slave.serializeFMUstate(a.slave.getFMUstate()))
    b = Host(unzipdir, "b").start()
    with pytest.raises(FMICallException) as e:
        b.slave.deSerializeFMUstate(edit(blob))
    assert e.value.status == 3  # fmi2Error
    assert message in b.log.last_error(), (what, b.log.text())
    # Nothing changed: b goes on from its own state.
    b.run(10, H)
    assert b.time == pytest.approx(0.1)


def test_two_instances_side_by_side_are_independent(unzipdir):
    solo = {
        s: simulate_fmu(str(unzipdir), start_values={"scheme": s}, stop_time=6.0, output_interval=H, output=["rho", "vehicle.x", "arm.q[2]"])
        for s in ("robust-task-priority", "dexterous")
    }
    a = Host(unzipdir, "a").start({"scheme": "robust-task-priority"}, stop=6.0)
    b = Host(unzipdir, "b").start({"scheme": "dexterous"}, stop=6.0)
    ra, rb = [], []
    names = ["rho", "vehicle.x", "arm.q[2]"]
    for k in range(600):
        a.slave.doStep(k * H, H)
        b.slave.doStep(k * H, H)
        ra.append(a.get(names))
        rb.append(b.get(names))
    for rows, s in [(ra, "robust-task-priority"), (rb, "dexterous")]:
        rows = np.array(rows)
        for j, n in enumerate(names):
            np.testing.assert_array_equal(rows[:, j], solo[s][n][1:], err_msg=f"{s} {n}")
    a.free()
    b.free()
