"""Network endpoints in the ecosystem's `scheme:HOST:PORT` spelling."""
from __future__ import annotations


def split_host_port(url: str, schemes: tuple[str, ...], form: str) -> tuple[str, str, int]:
    """'udpout:127.0.0.1:14550' -> ('udpout', '127.0.0.1', 14550), for a url whose
    scheme is one of `schemes`. ValueError with the reason (`form` says what was
    expected, e.g. "udpout:HOST:PORT or udpin:HOST:PORT")."""
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in schemes:
        raise ValueError(f"expected {form}")
    scheme, host, port_text = parts
    if not host:
        raise ValueError(f"expected a host in {form}")
    return scheme, host, parse_port(port_text)


def parse_port(text: str) -> int:
    """'14550' -> 14550; ValueError naming what is wrong with it."""
    try:
        port = int(text)
    except ValueError:
        raise ValueError(f"expected a port number, got {text!r}") from None
    if not 1 <= port <= 65535:
        raise ValueError(f"expected a port in 1..65535, got {port}")
    return port
