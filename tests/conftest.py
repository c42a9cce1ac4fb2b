"""Test-wide settings: the disk cache of set-up tables (rom.disk_cache) in a temporary
folder, so tests neither read nor fill the user's cache."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_flapper_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    old = os.environ.get("FLAPPER_CACHE_DIR")
    os.environ["FLAPPER_CACHE_DIR"] = str(tmp_path_factory.mktemp("flapper-cache"))
    yield
    if old is None:
        os.environ.pop("FLAPPER_CACHE_DIR", None)
    else:
        os.environ["FLAPPER_CACHE_DIR"] = old
