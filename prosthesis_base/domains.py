"""One ROS domain per test and per bench run, handed out under a file lock that every process on the machine shares.

A domain is claimed by holding an exclusive ``flock`` on ``<LOCK_DIR>/<domain>.lock`` (the lock goes with the
file descriptor: a process that dies frees its domain). The tests (``test/conftest.py``) and ``prosthesis bench``
claim from the same range and directory, so two of them never hear each other's graphs. Interactive shells keep
the 1..100 that ``ros-env.sh`` gives them.

Domains are handed out least recently used first (the lock file's modification time records the last claim): a
process or a DDS participant that outlives the test that started it (a crashed node's orphan, endpoints of a
context not yet collected) is then never on the domain the next test gets.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

LOCK_DIR = Path(os.environ.get("TMPDIR", "/tmp")) / "prosthesis_stack_domains"
DOMAINS = range(120, 231)


class NoFreeDomainError(RuntimeError):
    """Every domain of the range is claimed."""


def _last_claimed(domain: int) -> float:
    """When ``domain`` was last claimed (0 for never)."""
    try:
        return (LOCK_DIR / f"{domain}.lock").stat().st_mtime
    except FileNotFoundError:
        return 0.0


def _claim() -> tuple[int, IO[str]]:
    """The least recently claimed free domain of the range and the open lock file that holds it."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    for domain in sorted(DOMAINS, key=lambda d: (_last_claimed(d), d)):
        handle = open(LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115 - held open for the lock
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        os.utime(handle.fileno())
        return domain, handle
    raise NoFreeDomainError(f"no free ROS domain in {DOMAINS.start}..{DOMAINS.stop - 1} (locks in {LOCK_DIR})")


@contextmanager
def claimed_domain() -> Iterator[int]:
    """A ROS domain no other claimant uses, held while the context lasts."""
    domain, handle = _claim()
    try:
        yield domain
    finally:
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()


_held: list[IO[str]] = []


def claim_for_process() -> int:
    """Claim a domain for the rest of this process's life (the lock is freed when it exits)."""
    domain, handle = _claim()
    _held.append(handle)
    return domain
