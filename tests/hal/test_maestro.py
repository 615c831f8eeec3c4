"""Pololu Maestro Set Target: encoding, forward-only mapping, off pulse, SITL decoder."""
from __future__ import annotations

import pytest

from hal.interfaces import MotorCommand
from hal.maestro import (MaestroDecoder, MaestroMotorOutput, MaestroParseError, PulseLimits,
                         encode_set_target, parse_set_target)
from hal.serialio import pipe_pair


def written_pulses(dev):
    return {t.channel: t.pulse_us for _, t in MaestroDecoder(dev).poll()}


def test_set_target_bytes_are_the_compact_protocol():
    assert encode_set_target(0, 1500) == bytes((0x84, 0, 6000 & 0x7F, 6000 >> 7))
    assert encode_set_target(5, 1900.25) == bytes((0x84, 5, 7601 & 0x7F, 7601 >> 7))
    assert parse_set_target(encode_set_target(3, 1234.75)).pulse_us == 1234.75


def test_forward_only_mapping_idle_to_max():
    host, dev = pipe_pair()
    out = MaestroMotorOutput(host, port_channel=2, stbd_channel=4, idle_us=1150)
    out.write(MotorCommand(0.0, 1.0), armed=True)
    assert written_pulses(dev) == {2: 1150.0, 4: 1900.0}
    out.write(MotorCommand(0.5, 0.25), armed=True)
    assert written_pulses(dev) == {2: 1525.0, 4: 1337.5}
    assert out.last_pulses_us == (1525, 1338)


def test_disarmed_sends_off_pulse_whatever_the_command():
    host, dev = pipe_pair()
    out = MaestroMotorOutput(host, off_us=950)
    out.write(MotorCommand(1.0, 1.0), armed=False)
    assert written_pulses(dev) == {0: 950.0, 1: 950.0}
    assert out.last_pulses_us == (950, 950)


def test_per_motor_limits():
    host, dev = pipe_pair()
    out = MaestroMotorOutput(host, stbd_limits=PulseLimits(1000, 1120, 1130, 1880))
    out.write(MotorCommand(1.0, 1.0), armed=True)
    assert written_pulses(dev) == {0: 1900.0, 1: 1880.0}


def test_decoder_reads_commands_back_and_pulses_below_min_are_off():
    lim = PulseLimits()
    for cmd in (0.0, 0.3, 1.0):
        assert lim.command(lim.pulse_us(cmd)) == pytest.approx(cmd)
    assert lim.command(lim.off_us) == 0.0
    assert lim.command(2500) == 1.0


@pytest.mark.parametrize("kwargs", [dict(min_us=900, off_us=1000), dict(idle_us=1950),
                                    dict(max_us=3000), dict(port_channel=1, stbd_channel=1),
                                    dict(stbd_channel=30)])
def test_bad_configuration_is_a_clear_value_error(kwargs):
    with pytest.raises(ValueError):
        MaestroMotorOutput(pipe_pair()[0], **kwargs)


def test_decoder_skips_bad_bytes_and_counts_bad_commands():
    good = [encode_set_target(ch, 1000 + 50 * ch) for ch in range(8)]
    log = (good[0] + b"\x01\x02" + good[1] + b"\x84\x01\x85" + good[2] + b"\x84\x30\x00\x10"
           + good[3] + b"\x84\x00" + b"".join(good[4:]))
    decoder = MaestroDecoder()
    targets = [t for _, t in decoder.feed(log)]
    assert [t.channel for t in targets] == list(range(8))
    assert decoder.stats.frames_bad == 3            # high bit in data, channel 48, truncated
    with pytest.raises(MaestroParseError):
        parse_set_target(b"\x84\x00\x80\x00")


def test_aux_servo_numbers_are_channels_plus_one_and_jets_are_refused():
    from hal.maestro import MaestroAuxOutput
    from hal.serialio import pipe_pair
    driver, device = pipe_pair()
    aux = MaestroAuxOutput(driver, jet_channels=(0, 1), relay_channels=(10,), relay_off_us=1000,
                           relay_on_us=2000)
    aux.set_servo(9, 1900)
    aux.set_relay(0, True)
    frames = [t for _raw, t in MaestroDecoder(device).poll()]
    assert [(f.channel, f.pulse_us) for f in frames] == [(8, 1900.0), (10, 2000.0)]
    for servo, pulse, message in ((1, 1500, "drives a jet"), (2, 1500, "drives a jet"),
                                  (11, 1500, "is a relay"), (25, 1500, "servos 1..24"),
                                  (9, 3000, "outside 500..2500")):
        with pytest.raises(ValueError, match=message):
            aux.set_servo(servo, pulse)
    with pytest.raises(ValueError, match="1 relays configured"):
        aux.set_relay(1, True)
    assert aux.last_pulses_us == {8: 1900, 10: 2000}
    with pytest.raises(ValueError, match="a jet's channel"):
        MaestroAuxOutput(driver, relay_channels=(1,))
