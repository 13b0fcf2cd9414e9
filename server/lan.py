"""The addresses a lecture hall can reach this server at (``quatlab serve --lecture``).

``addresses(host, port)`` lists the follow-link bases (``http://IP:PORT``) of a
server listening on ``host``: for the wildcard ``0.0.0.0`` every IPv4 address
of an interface that is up and not loopback, for ``::`` the IPv6 ones
(global and unique-local: a link-local ``fe80::`` address needs a zone id no
browser accepts in a URL), for one address just that one, and for loopback
nothing -- the page then says plainly that nobody else can open the link.

Only the standard library: the interfaces come from ``socket.if_nameindex()``,
their flags and IPv4 address from the kernel's ``SIOCGIFFLAGS`` and
``SIOCGIFADDR`` ioctls, the IPv6 addresses from ``/proc/net/if_inet6`` (all
Linux, where lectures are served; elsewhere the host name's addresses).

The links are built from the interfaces, never from a request's ``Host``
header, which any client may set to anything.
"""

from __future__ import annotations

import ipaddress
import os
import socket
import struct

#: Where ``quatlab serve`` says which host it listens on: the app (built in each
#: worker process by uvicorn) reads it to know whether the hall can reach it.
LISTEN_ENV = "QUATLAB_LISTEN_HOST"
#: The host ``--lecture`` listens on: every IPv4 interface.
LECTURE_HOST = "0.0.0.0"

_SIOCGIFFLAGS, _SIOCGIFADDR = 0x8913, 0x8915
_IFF_UP, _IFF_LOOPBACK = 0x1, 0x8


def listening_host() -> str:
    """The host this server listens on (``127.0.0.1`` unless ``quatlab serve`` said otherwise)."""
    return os.environ.get(LISTEN_ENV, "127.0.0.1")


def _ioctl(name: str, request: int) -> bytes | None:
    import fcntl

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # any socket will do; it sends nothing
        try:
            return fcntl.ioctl(s.fileno(), request, struct.pack("256s", name.encode()[:15]))
        except OSError:  # no IPv4 address on this interface, or it went away meanwhile
            return None


def _ipv4() -> list[str]:
    found = []
    for _, name in socket.if_nameindex():
        flags = _ioctl(name, _SIOCGIFFLAGS)
        if flags is None:
            continue
        (value,) = struct.unpack("H", flags[16:18])
        if not value & _IFF_UP or value & _IFF_LOOPBACK:
            continue
        addr = _ioctl(name, _SIOCGIFADDR)
        if addr is not None:
            found.append(socket.inet_ntoa(addr[20:24]))
    return found


def _ipv6() -> list[str]:
    found = []
    try:
        with open("/proc/net/if_inet6", encoding="ascii") as f:
            lines = f.read().splitlines()
    except OSError:
        return found
    for line in lines:
        fields = line.split()
        if len(fields) < 6:
            continue
        ip = ipaddress.IPv6Address(bytes.fromhex(fields[0]))
        if not (ip.is_loopback or ip.is_link_local or ip.is_multicast):
            found.append(str(ip))
    return found


def _by_name(family) -> list[str]:
    """Elsewhere than Linux: the addresses the machine's own name resolves to."""
    try:
        infos = socket.getaddrinfo(socket.gethostname(), None, family, socket.SOCK_STREAM)
    except OSError:
        return []
    return [info[4][0] for info in infos]


def interface_addresses(family=socket.AF_INET) -> list[str]:
    """The machine's reachable addresses of ``family``: interfaces up, loopback excluded."""
    if hasattr(socket, "if_nameindex") and os.path.exists("/proc/net"):
        found = _ipv4() if family == socket.AF_INET else _ipv6()
    else:
        found = _by_name(family)
    out = []
    for ip in found:
        if not ipaddress.ip_address(ip).is_loopback and ip not in out:
            out.append(ip)
    return out


def addresses(host: str, port: int) -> list[str]:
    """The ``http://IP:PORT`` bases a class can open, for a server listening on ``host``."""
    try:
        ip = ipaddress.ip_address(host)
    except ValueError:  # a name such as "localhost": what it resolves to
        try:
            ips = {info[4][0] for info in socket.getaddrinfo(host, None, 0, socket.SOCK_STREAM)}
        except OSError:
            return []
        return [url for one in sorted(ips) for url in addresses(one, port)]
    if ip.is_loopback:
        return []
    if ip.is_unspecified:
        ips = interface_addresses(socket.AF_INET if ip.version == 4 else socket.AF_INET6)
    else:
        ips = [str(ip)]
    return [f"http://{one}:{port}" if ":" not in one else f"http://[{one}]:{port}" for one in ips]
