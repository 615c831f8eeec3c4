"""Each UDP endpoint owns its port: a second link told to listen where another already listens
is refused with the reason, and a link's own (ephemeral) port is never shared, so what a ground
station sends it cannot be delivered to another socket. A restarted link gets its port back."""
import socket

import pytest

from autopilot.errors import ConfigError
from ground.dialect import GCS_COMPONENT_ID, GCS_SYSTEM_ID
from ground.transport import Channel, parse_endpoint


def channel(text: str) -> Channel:
    return Channel(parse_endpoint(text), GCS_SYSTEM_ID, GCS_COMPONENT_ID)


def test_a_second_listener_on_a_port_in_use_is_refused_naming_it():
    first = channel("udpin:127.0.0.1:0")
    port = first.transport.local_port
    try:
        with pytest.raises(ConfigError, match=rf"endpoint udpin:127.0.0.1:{port}: cannot listen"):
            channel(f"udpin:127.0.0.1:{port}")
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.sendto(b"still mine", ("127.0.0.1", port))
        probe.close()
        assert [data for data, _ in first.transport.read()] == [b"still mine"]
    finally:
        first.close()


def test_a_restarted_listener_gets_its_port_back_at_once():
    first = channel("udpin:127.0.0.1:0")
    port = first.transport.local_port
    first.close()
    again = channel(f"udpin:127.0.0.1:{port}")
    assert again.transport.local_port == port
    again.close()


def test_no_two_open_endpoints_share_a_port():
    """The ephemeral ports of many open links (as a test session or a relay holds them)."""
    links = [channel("udpout:127.0.0.1:9") for _ in range(300)] + \
        [channel("udpin:127.0.0.1:0") for _ in range(300)]
    try:
        ports = [link.transport.local_port for link in links]
        assert len(set(ports)) == len(ports)
    finally:
        for link in links:
            link.close()
