"""A boat runs for hours: telemetry keeps going past the uint32 microsecond wrap (71.6 min).
Found by benchmarks/soak.py: SERVO_OUTPUT_RAW's time_usec (uint32) overflowed after 71.6
simulated minutes, the link raised every tick and the task failsafe held the boat in HOLD."""
from ground.dialect import mavlink2 as mav

WRAP_S = 2 ** 32 / 1e6          # 4294.97 s


def test_servo_output_raw_after_the_uint32_microsecond_wrap(rig):
    rig.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, 100000)
    rig.advance(WRAP_S + 10.0)
    rig.drain()
    for _ in range(5):
        rig.step()                                 # the stream: main raised here
    streamed = rig.wait_for("SERVO_OUTPUT_RAW", advance_s=0.02)
    uptime_us = int((rig.clock.now() - rig.link._t0_s) * 1e6)
    assert abs(streamed.time_usec - uptime_us % 2 ** 32) <= 1_000_000   # wrapped, not raised
    assert rig.command(mav.MAV_CMD_REQUEST_MESSAGE,
                       mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW).result == mav.MAV_RESULT_ACCEPTED
