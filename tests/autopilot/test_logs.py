"""Control log: binary records round-trip, events, rotation, truncated files, bad files."""
import math
import os

import pytest

from autopilot.logs import ControlLog, Event, LogFormatError, log_files, read_log


def test_roundtrip_rows_and_events(tmp_path):
    log = ControlLog(str(tmp_path), ("t_s", "u_m_s", "diag_X_u_hat"))
    for k in range(100):
        log.write((k * 0.02, 1.0 + k, math.nan if k % 2 else 3.5))
    log.event(Event(1.0, "failsafe", "rc: no valid RC frame -> HOLD"))
    log.close()
    data = read_log(log.path)
    assert data.fields == ("t_s", "u_m_s", "diag_X_u_hat")
    assert len(data.rows) == 100 and data.column("u_m_s")[-1] == 100.0
    assert math.isnan(data.column("diag_X_u_hat")[1]) and data.column("diag_X_u_hat")[0] == 3.5
    assert data.events == [Event(1.0, "failsafe", "rc: no valid RC frame -> HOLD")]
    assert not data.truncated


def test_rotation_keeps_max_files_and_each_file_reads_alone(tmp_path):
    log = ControlLog(str(tmp_path), ("t_s", "x"), max_bytes=10_000, max_files=3)
    for k in range(3000):          # 3000 rows * 19 bytes = 57 kB -> 6 files, 3 kept
        log.write((float(k), 2.0 * k))
    log.close()
    files = log_files(str(tmp_path))
    assert len(files) == 3
    assert [os.path.basename(f) for f in files] == ["control-0004.usvlog", "control-0005.usvlog",
                                        "control-0006.usvlog"]
    pieces = [read_log(f) for f in files]
    assert all(p.fields == ("t_s", "x") and p.rows for p in pieces)
    whole = read_log(files)
    assert whole.rows[-1] == (2999.0, 5998.0)
    t = whole.column("t_s")
    assert t == sorted(t) and all(b - a == 1.0 for a, b in zip(t, t[1:]))


def test_new_run_starts_a_new_file(tmp_path):
    first = ControlLog(str(tmp_path), ("t_s",))
    first.close()
    second = ControlLog(str(tmp_path), ("t_s",))
    second.close()
    assert first.path != second.path and len(log_files(str(tmp_path))) == 2


def test_truncated_file_reads_up_to_last_complete_record(tmp_path):
    log = ControlLog(str(tmp_path), ("t_s", "x"))
    for k in range(10):
        log.write((float(k), 0.0))
    log.close()
    with open(log.path, "rb+") as f:
        size = f.seek(0, 2)
        f.truncate(size - 5)
    data = read_log(log.path)
    assert data.truncated and len(data.rows) == 9


def test_not_a_log(tmp_path):
    path = tmp_path / "x.usvlog"
    path.write_bytes(b"hello world")
    with pytest.raises(LogFormatError, match="bad magic"):
        read_log(str(path))
