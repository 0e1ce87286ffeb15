"""The domain allocator: exclusive claims, least recently used first, freed by the claimant's exit."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from prosthesis_base import domains


@pytest.fixture
def lock_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setattr(domains, "LOCK_DIR", tmp_path)
    monkeypatch.setattr(domains, "DOMAINS", range(150, 154))
    return tmp_path


def test_claims_held_at_once_are_distinct(lock_dir: Path) -> None:
    with domains.claimed_domain() as a, domains.claimed_domain() as b, domains.claimed_domain() as c:
        assert len({a, b, c}) == 3


def test_a_released_domain_is_not_the_next_one_handed_out(lock_dir: Path) -> None:
    """Successive claims walk the whole range before a domain comes back: whatever outlived one test (an orphaned
    node, a participant not yet collected) is not on the next test's domain."""
    handed_out = []
    for _ in range(8):
        with domains.claimed_domain() as domain:
            handed_out.append(domain)
    assert handed_out[:4] == sorted(set(handed_out[:4])), handed_out
    assert handed_out[4:] == handed_out[:4], "least recently used first, every domain once per round"


def test_all_claimed_fails_naming_the_range(lock_dir: Path) -> None:
    with (domains.claimed_domain(), domains.claimed_domain(), domains.claimed_domain(), domains.claimed_domain(),
          pytest.raises(domains.NoFreeDomainError, match=r"150\.\.153")):
        domains._claim()


def test_a_domain_held_by_another_process_is_skipped_and_freed_when_it_exits(lock_dir: Path) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys; from pathlib import Path; from prosthesis_base import domains; "
         f"domains.LOCK_DIR = Path({str(lock_dir)!r}); domains.DOMAINS = range(150, 151); "
         "print(domains.claim_for_process(), flush=True); sys.stdin.read()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None
        held = int(holder.stdout.readline())
        assert held == 150
        with domains.claimed_domain() as domain:
            assert domain != held
    finally:
        holder.communicate("")
    handed_out = set()
    for _ in range(4):
        with domains.claimed_domain() as domain:
            handed_out.add(domain)
    assert held in handed_out, "the exited holder's domain is free again"
