"""A udpin link nobody has connected to builds and packs no telemetry; the first ground
station heard gets the streams at once."""
from apps.sitl_main import build_sitl_stack
from ground import link as ground_link
from ground.dialect import GCS_COMPONENT_ID, GCS_SYSTEM_ID, mavlink2 as mav
from ground.transport import Channel, parse_endpoint


def test_udpin_without_a_client_packs_nothing_then_streams_to_the_first_ground_station():
    stack, _ = build_sitl_stack(seed=0)
    link = ground_link.attach(stack, ["udpin:127.0.0.1:0"])
    channel = link.channels[0]
    packed = []
    send = channel.send
    channel.send = lambda msg: (packed.append(msg.get_type()), send(msg))
    gcs = Channel(parse_endpoint(f"udpout:127.0.0.1:{channel.transport.local_port}"),
                  GCS_SYSTEM_ID, GCS_COMPONENT_ID)
    try:
        stack.run(3.0)
        assert not channel.listened_to and packed == []       # no peer: no telemetry built
        gcs.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 4))
        stack.run(5.0)
        assert channel.listened_to
        assert {"HEARTBEAT", "SYS_STATUS", "ATTITUDE"} <= set(packed)
        received = {m.get_type() for m in gcs.messages(float("inf"))}
        assert "HEARTBEAT" in received and "ATTITUDE" in received
    finally:
        stack.close()
        gcs.close()
