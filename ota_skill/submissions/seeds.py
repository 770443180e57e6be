"""The evaluation seed set of a submission's evaluation: the public one, or a hidden one a maintainer holds.

Public: `ota_skill.protocol.eval_seeds` (in the repository; for local development). Hidden: set
``OTA_HIDDEN_SEED_SALT`` (`SALT_VARIABLE`) to a secret string, kept out of the repository; episode e of
seed index s on a task then uses env seed ``HIDDEN_SEED_BASE + sha256(salt, task, s, e) mod HIDDEN_SEED_SPAN``,
disjoint from the demo seeds (0..) and the public ones (`ota_skill.protocol.EVAL_SEED_BASE` + ...). A hidden
evaluation's rows carry the method name ``<name>.hidden`` (`manifest.HIDDEN_SUFFIX`), so the tables show them apart
from the public rows, and their notes name the seed set by the salt's `salt_id` (not the salt).
"""

from __future__ import annotations

import hashlib
import os

from ota_skill.protocol import eval_seeds

SALT_VARIABLE = "OTA_HIDDEN_SEED_SALT"
"""The environment variable holding a hidden seed set's salt."""
HIDDEN_SEED_BASE = 1_000_000
"""First hidden env seed, above every public one."""
HIDDEN_SEED_SPAN = 2 ** 31 - 1 - HIDDEN_SEED_BASE
"""How many hidden env seeds there are."""
MIN_SALT_LENGTH = 16
"""Shortest salt accepted (characters): a short one could be guessed from a row's seeds."""


def hidden_salt() -> str | None:
    """The salt in `SALT_VARIABLE`, None when it is unset or empty; ValueError when too short."""
    salt = os.environ.get(SALT_VARIABLE) or None
    if salt is not None and len(salt) < MIN_SALT_LENGTH:
        raise ValueError(f"{SALT_VARIABLE} must hold at least {MIN_SALT_LENGTH} characters, it holds {len(salt)}")
    return salt


def salt_id(salt: str) -> str:
    """A short public name of a salt (the first 8 hex digits of its hash)."""
    return hashlib.sha256(b"ota-skill salt id\0" + salt.encode()).hexdigest()[:8]


def episode_seeds(task: str, seed_index: int, episodes: int, salt: str | None = None) -> list[int]:
    """Env seeds of one seed index's evaluation episodes: public without a salt, hidden with one."""
    public = eval_seeds(seed_index, episodes)
    if salt is None:
        return public
    return [HIDDEN_SEED_BASE + int.from_bytes(hashlib.sha256(f"{salt}\0{task}\0{seed_index}\0{e}".encode())
                                              .digest()[:8], "big") % HIDDEN_SEED_SPAN for e in range(episodes)]


def seed_set(salt: str | None) -> str:
    """The seed set's words for a row's notes: ``public`` or ``hidden <salt id>``."""
    return "public" if salt is None else f"hidden {salt_id(salt)}"
