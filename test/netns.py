"""Test hosts as Linux network namespaces: each host a namespace of its own with one interface on a bridge.

``with TestHosts(3) as hosts:`` makes namespaces ``<tag>h0`` ... ``<tag>h2`` (addresses 198.18.0.1 ... /24, the
benchmarking range of RFC 2544, never routed) and ``<tag>br`` holding the bridge their veth pairs end on; leaving
the block (also on an exception or a failed assertion) ends every process started in them and deletes every
namespace, with its interfaces. Nothing is added to the machine's own namespace, so the traffic of the hosts
cannot leave them, and the rest of the suite stays on loopback.

Inside a host, DDS discovers over the subnet (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``) and uses UDP only
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``): the namespaces share /dev/shm, where Fast DDS would otherwise pass data
between "hosts" through shared memory. ``multicast=False`` is a network that drops multicast, for the
discovery-server test: the bridge forwards no multicast frame to any port (``mcast_flood off``; Fast DDS names
the interface it sends discovery on, which the kernel honours even with the interface's ``multicast off`` flag
and no route for 224.0.0.0/4, both also set), while unicast and ARP pass.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

SUBNET = "198.18.0"
PREFIX_LENGTH = 24
INTERFACE = "eth0"


def unavailable() -> str | None:
    """Why network namespaces cannot be made here (not root, no ``ip``), or None when they can."""
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2) to make network namespaces"
    if os.geteuid() != 0:
        return "network namespaces need root (CI runs as root)"
    probe = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=False)
    if probe.returncode != 0:
        return f"`ip netns` does not work here: {probe.stderr.strip()}"
    return None


def _ip(*args: str) -> None:
    result = subprocess.run(["ip", *args], capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {result.stderr.strip()}")


class TestHosts:
    """``count`` test hosts on one bridge; :meth:`start` runs a command in one of them."""

    __test__ = False  # not a pytest test class

    def __init__(self, count: int, *, multicast: bool = True, tag: str | None = None) -> None:
        self.count = count
        self.multicast = multicast
        self.tag = tag or f"ph{os.getpid() % 100000}"
        self.bridge_ns = f"{self.tag}br"
        self.names = [f"{self.tag}h{i}" for i in range(count)]
        self.processes: list[subprocess.Popen[bytes]] = []
        self._logs: list[IO[bytes]] = []

    def address(self, host: int) -> str:
        return f"{SUBNET}.{host + 1}"

    def __enter__(self) -> TestHosts:
        try:
            self._create()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _create(self) -> None:
        _ip("netns", "add", self.bridge_ns)
        _ip("-n", self.bridge_ns, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0")
        _ip("-n", self.bridge_ns, "link", "set", "br0", "up")
        for i, ns in enumerate(self.names):
            _ip("netns", "add", ns)
            _ip("-n", self.bridge_ns, "link", "add", f"p{i}", "type", "veth", "peer", "name", INTERFACE, "netns", ns)
            _ip("-n", self.bridge_ns, "link", "set", f"p{i}", "master", "br0")
            _ip("-n", ns, "addr", "add", f"{self.address(i)}/{PREFIX_LENGTH}", "dev", INTERFACE)
            if not self.multicast:  # the interface flag alone does not stop a socket that names its interface
                _ip("-n", ns, "link", "set", "dev", INTERFACE, "multicast", "off")
                _ip("-n", self.bridge_ns, "link", "set", "dev", f"p{i}", "multicast", "off")
                _ip("-n", self.bridge_ns, "link", "set", "dev", f"p{i}", "type", "bridge_slave", "mcast_flood", "off")
            _ip("-n", self.bridge_ns, "link", "set", f"p{i}", "up")
            _ip("-n", ns, "link", "set", INTERFACE, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            if self.multicast:
                _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", INTERFACE)

    def env(self, domain: int, extra: Mapping[str, str] | None = None) -> dict[str, str]:
        """The environment of a process on a test host: subnet discovery, UDP only, the test's domain."""
        env = dict(os.environ)
        env.pop("ROS_DISCOVERY_SERVER", None)
        env.update({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
                    "ROS_DOMAIN_ID": str(domain), "PYTHONUNBUFFERED": "1"})
        env.update(extra or {})
        return env

    def start(self, host: int, argv: Sequence[str], env: Mapping[str, str], log: Path | None = None,
              ) -> subprocess.Popen[bytes]:
        """Run ``argv`` on test host ``host`` (``ip netns exec`` execs it: the process is the command)."""
        out: Any = subprocess.DEVNULL
        if log is not None:
            out = open(log, "wb")  # noqa: SIM115 - closed in close()
            self._logs.append(out)
        proc = subprocess.Popen(["ip", "netns", "exec", self.names[host], *argv], env=dict(env), stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self.processes.append(proc)
        return proc

    def close(self) -> None:
        """SIGTERM every process started here (SIGKILL after 15 s), then delete every namespace."""
        for proc in self.processes:
            if proc.poll() is None:
                proc.terminate()
        for proc in self.processes:
            try:
                proc.wait(15.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for log in self._logs:
            log.close()
        for ns in self.names:  # what those processes started and left behind (a bring-up killed outright)
            self._kill_remaining(ns)
        for ns in [*self.names, self.bridge_ns]:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, check=False)

    @staticmethod
    def _kill_remaining(ns: str) -> None:
        pids = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True, check=False).stdout
        for pid in (int(x) for x in pids.split()):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)

    def existing(self) -> list[str]:
        """This object's namespaces that exist now (empty after :meth:`close`)."""
        listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=False).stdout
        present = {line.split()[0] for line in listed.splitlines() if line.strip()}
        return [ns for ns in [*self.names, self.bridge_ns] if ns in present]
