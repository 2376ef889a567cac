"""The UDP shell in-process: peers, companion message count, link outage, fileno."""
import select
import socket
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import still_truth
from hil_sim.autopilot import AutopilotEmulator
from udp_harness import free_udp_port


def drain(sock, timeout=0.3):
    """All MAVLink messages arriving on sock within timeout."""
    dec = mav.MAVLink(None)
    out = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        r, _, _ = select.select([sock], [], [], 0.02)
        if r:
            out.extend(dec.parse_buffer(sock.recv(65535)) or [])
    return out


def test_shell_counts_companion_messages_and_drops_traffic_when_link_down():
    port = free_udp_port()
    emu = AutopilotEmulator(boat_id=2, listen_port=port, home_lat_deg=47.0, home_lon_deg=8.0)
    cli = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    cli.bind(("127.0.0.1", 0))
    comp = mav.MAVLink(None, srcSystem=2, srcComponent=191)
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    hb = lambda enc: enc.heartbeat_encode(18, 8, 0, 0, 0).pack(enc)
    try:
        assert emu.listen_address == ("127.0.0.1", port)
        cli.sendto(hb(comp), ("127.0.0.1", port))
        cli.sendto(hb(gcs), ("127.0.0.1", port))
        select.select([emu.fileno()], [], [], 1.0)
        time.sleep(0.05)
        emu.handle_incoming(0.0)
        assert emu.companion_message_count == 1
        emu.update(0.0, 0.02, still_truth())
        emu.send_due_telemetry(0.0, still_truth())
        got = drain(cli)
        hbs = [m for m in got if m.get_type() == "HEARTBEAT"]
        assert hbs and hbs[0].get_srcSystem() == 2 and hbs[0].get_srcComponent() == 1

        emu.set_link_down(True)
        cli.sendto(hb(comp), ("127.0.0.1", port))
        time.sleep(0.05)
        emu.handle_incoming(1.0)
        emu.update(1.0, 0.02, still_truth(1.0))
        emu.send_due_telemetry(1.0, still_truth(1.0))
        assert emu.companion_message_count == 1          # dropped
        assert drain(cli, 0.2) == []                     # nothing sent

        emu.set_link_down(False)
        cli.sendto(hb(comp), ("127.0.0.1", port))
        time.sleep(0.05)
        emu.handle_incoming(2.0)
        emu.update(2.0, 0.02, still_truth(2.0))
        emu.send_due_telemetry(2.0, still_truth(2.0))
        assert emu.companion_message_count == 2
        assert any(m.get_type() == "HEARTBEAT" for m in drain(cli))
        assert emu.mode_name == "MANUAL" and emu.armed is False
        assert emu.params.get("SYSID_THISMAV") == 2 and emu.params.get("SYSID_MYGCS") == 2
    finally:
        cli.close()
        emu.close()
