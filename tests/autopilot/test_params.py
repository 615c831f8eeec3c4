"""Parameter registry: types, bounds, .parm format (MAVProxy-compatible), atomic persistence."""
import random
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from pymavlink import mavparm

from autopilot.errors import ParameterError
from autopilot.params import ParamSpec, default_registry


def test_defaults_bounds_and_types():
    reg = default_registry()
    assert reg.get("FS_TIMEOUT") == 1.5
    assert reg.get("LOOP_RATE_HZ") == 50.0 and isinstance(reg.get("LOOP_RATE_HZ"), float)
    assert all(len(name) <= 16 and name == name.upper() for name in reg.names())
    assert reg.index(reg.names()[3]) == 3 and len(reg) == len(reg.names())


@pytest.mark.parametrize("name,value,fragment", [
    ("FS_TIMEOUT", 99.0, "0..30"),
    ("LOOP_RATE_HZ", 50.5, "not an integer"),
    ("FS_ACTION", 1, "one of 0, 2, 5"),
    ("CRUISE_SPEED", float("nan"), "not finite"),
    ("ARMING_CHECK", 2, "0..1"),
])
def test_set_out_of_bounds_keeps_old_value(name, value, fragment):
    reg = default_registry()
    old = reg.get(name)
    with pytest.raises(ParameterError, match=name) as err:
        reg.set(name, value)
    assert fragment in str(err.value)
    assert reg.get(name) == old


def test_unknown_name_and_listener():
    reg = default_registry()
    seen = []
    reg.on_change(lambda n, v: seen.append((n, v)))
    with pytest.raises(ParameterError, match="NOPE"):
        reg.set("NOPE", 1)
    assert reg.set("CRUISE_SPEED", 1.25) == 1.25
    assert seen == [("CRUISE_SPEED", 1.25)]


def test_spec_rejects_bad_definitions():
    with pytest.raises(ValueError):
        ParamSpec("lower", 0, 0, 1)
    with pytest.raises(ValueError):
        ParamSpec("A_NAME_LONGER_THAN_16", 0, 0, 1)
    with pytest.raises(ParameterError):
        ParamSpec("BAD_DEFAULT", 5, 0, 1)


def test_parm_roundtrip_and_mavproxy_compat(tmp_path):
    reg = default_registry()
    reg.set("CRUISE_SPEED", 1.2345678901)
    reg.set("FS_ACTION", 5)
    path = tmp_path / "vehicle.parm"
    reg.save_parm(path)
    # MAVProxy's own parser reads our file ...
    mp = mavparm.MAVParmDict()
    mp.load(str(path))
    assert mp["CRUISE_SPEED"] == pytest.approx(1.2345678901)
    assert mp["FS_ACTION"] == 5
    # ... and we read MAVProxy's own `param save` output (%-16.16s %f)
    mp["CRUISE_SPEED"] = 2.5
    mp["FS_TIMEOUT"] = 3.0
    saved = tmp_path / "mavproxy.parm"
    mp.save(str(saved))
    fresh = default_registry()
    assert fresh.load_parm(saved) == len(fresh)
    assert fresh.get("CRUISE_SPEED") == 2.5 and fresh.get("FS_TIMEOUT") == 3.0


def test_load_comments_commas_hex(tmp_path):
    path = tmp_path / "p.parm"
    path.write_text("# header\nCRUISE_SPEED,1.5  # trailing\n\nMODE_CH 0x6\n")
    reg = default_registry()
    assert reg.load_parm(path) == 2
    assert reg.get("CRUISE_SPEED") == 1.5 and reg.get("MODE_CH") == 6


@pytest.mark.parametrize("text,fragment", [
    ("CRUISE_SPEED 1.5\nFS_TIMEOUT 1000\n", ":2: parameter FS_TIMEOUT"),
    ("CRUISE_SPEED 1.5\nBOGUS 1\n", ":2: unknown parameter 'BOGUS'"),
    ("CRUISE_SPEED\n", ":1: expected 'NAME VALUE'"),
    ("CRUISE_SPEED abc\n", "not a number"),
])
def test_bad_file_changes_nothing(tmp_path, text, fragment):
    path = tmp_path / "p.parm"
    path.write_text(text)
    reg = default_registry()
    with pytest.raises(ParameterError) as err:
        reg.load_parm(path)
    assert fragment in str(err.value)
    assert reg.get("CRUISE_SPEED") == 1.0


WRITER = textwrap.dedent("""
    import sys
    from autopilot.params import default_registry
    path = sys.argv[1]
    regs = []
    for speed in (0.5, 2.5):
        reg = default_registry()
        reg.set("CRUISE_SPEED", speed)
        regs.append(reg)
    regs[0].save_parm(path)
    print("ready", flush=True)
    i = 0
    while True:
        regs[i % 2].save_parm(path)
        i += 1
""")


def test_file_survives_sigkill_during_writes(tmp_path):
    path = tmp_path / "vehicle.parm"
    expected = []
    for speed in (0.5, 2.5):
        reg = default_registry()
        reg.set("CRUISE_SPEED", speed)
        expected.append(reg.format_parm())
    rng = random.Random(5)
    for _ in range(8):
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)],
                                stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.0, 0.05))   # kill at a random moment of the write loop
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        assert path.read_text() in expected
        default_registry().load_parm(path)
