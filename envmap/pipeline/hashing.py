"""Content hashes of inputs and of settings.

An input's hash is the SHA-256 of its bytes, read in 1 MiB blocks (never the
whole file at once), written ``sha256:<hex>``.  A face set's hash is the
SHA-256 of its six files' hashes, in face order.  A settings hash is the
SHA-256 of the settings as canonical JSON (sorted keys, no spaces).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from typing import Any

__all__ = ["hash_file", "hash_files", "settings_hash", "BLOCK_SIZE"]

BLOCK_SIZE = 1 << 20
"""Bytes read at a time while hashing."""


def hash_file(path: str | os.PathLike[str]) -> tuple[str, int]:
    """``("sha256:<hex>", byte count)`` of one file, streamed.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    digest = hashlib.sha256()
    count = 0
    with open(path, "rb") as stream:
        while block := stream.read(BLOCK_SIZE):
            digest.update(block)
            count += len(block)
    return "sha256:" + digest.hexdigest(), count


def hash_files(paths: Sequence[str | os.PathLike[str]]) -> tuple[str, int]:
    """The hash of one file, or of several (a face set) as the hash of their hashes."""
    if len(paths) == 1:
        return hash_file(paths[0])
    digest = hashlib.sha256()
    total = 0
    for path in paths:
        text, count = hash_file(path)
        digest.update(text.encode("ascii") + b"\n")
        total += count
    return "sha256:" + digest.hexdigest(), total


def settings_hash(settings: Any) -> str:
    """Short stable hash (16 hex digits of SHA-256) of JSON-ready settings."""
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
