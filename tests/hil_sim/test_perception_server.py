"""The simulator's perception server: when a send returns, the packet is in the
boat's socket (so the telemetry sent after it cannot overtake it), and the send
never waits for the boat process to read."""
import fcntl
import socket
import struct
import termios
import threading
import time

from hil_sim.perception_server import PerceptionServer
from onboard.perception.wire import encode_packet


def _connected_pair():
    server = PerceptionServer("127.0.0.1", 0, wait_s=2.0)
    client = socket.create_connection(server._listener.getsockname())
    deadline = time.monotonic() + 3.0
    while server.client_count == 0:
        assert time.monotonic() < deadline, "the server never accepted the client"
        server._accept()
        time.sleep(0.01)
    return server, client


def _readable_bytes(sock: socket.socket) -> int:
    return struct.unpack("i", fcntl.ioctl(sock.fileno(), termios.FIONREAD, b"\0\0\0\0"))[0]


def test_a_send_does_not_wait_for_the_reader_to_read():
    # A boat's kernel acknowledges only when the boat reads, or after its
    # delayed-ACK timer: a send that waited for that would take >= 40 ms each
    # here once the connection's first quick ACKs are spent.
    server, client = _connected_pair()
    try:
        packet = {"type": "observations", "time_boot_ms": 0, "records": []}
        start = time.monotonic()
        for _ in range(60):
            server.send(packet)
        elapsed_s = time.monotonic() - start
        assert server.unconfirmed_sends == 0
        assert elapsed_s < 1.0, f"60 small sends took {elapsed_s:.2f} s"
        assert _readable_bytes(client) == 60 * len(encode_packet(packet))
    finally:
        client.close()
        server.close()


def test_a_large_frame_is_in_the_readers_socket_when_the_send_returns():
    # A frame larger than TCP puts in flight at once: its tail must not still
    # be in the server's send queue when the instant's telemetry would follow.
    server, client = _connected_pair()
    received = bytearray()
    done = threading.Event()
    lock = threading.Lock()

    def read_slowly():
        while not done.is_set():
            time.sleep(0.002)
            with lock:
                try:
                    received.extend(client.recv(1 << 16, socket.MSG_DONTWAIT))
                except BlockingIOError:
                    pass
    reader = threading.Thread(target=read_slowly, daemon=True)
    reader.start()
    try:
        header = {"type": "frame", "time_boot_ms": 0}
        payload = bytes(range(256)) * (16 << 10)          # 4 MiB
        server.send(header, payload)
        with lock:
            in_socket = len(received) + _readable_bytes(client)
        assert server.unconfirmed_sends == 0
        assert in_socket == len(encode_packet(header, payload))
    finally:
        done.set()
        reader.join(2.0)
        client.close()
        server.close()
