"""The fuzz corpus, made once per test session in a temporary folder (nothing is committed)."""

from __future__ import annotations

import pytest

from .make_corpus import Case, make_corpus


@pytest.fixture(scope="session")
def corpus(tmp_path_factory) -> list[Case]:
    """The short lane's corpus: every format, damage and name kind, small variants."""
    return make_corpus(tmp_path_factory.mktemp("corpus"))


@pytest.fixture(scope="session")
def long_corpus(tmp_path_factory) -> list[Case]:
    """The long lane's corpus: more offsets, flips and sizes, and one large image."""
    return make_corpus(tmp_path_factory.mktemp("long_corpus"), long=True)
