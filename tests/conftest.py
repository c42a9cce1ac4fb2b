"""Test-wide settings: the disk cache of set-up tables (rom.disk_cache) in a temporary
folder, so tests neither read nor fill the user's cache."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
from hypothesis import settings


@pytest.fixture(autouse=True, scope="session")
def _private_flapper_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    old = os.environ.get("FLAPPER_CACHE_DIR")
    os.environ["FLAPPER_CACHE_DIR"] = str(tmp_path_factory.mktemp("flapper-cache"))
    yield
    if old is None:
        os.environ.pop("FLAPPER_CACHE_DIR", None)
    else:
        os.environ["FLAPPER_CACHE_DIR"] = old


# Hypothesis profiles (the stress suite, tests/test_stress.py, sizes its scenes by the
# profile's name). "ci", the default: a fixed seed (derandomize: the same examples on
# every run, so CI is reproducible) and no deadline (numba compiles on first use; the
# machine is shared). "large", for local campaigns: random seeds, many long scenes.
# Choose with HYPOTHESIS_PROFILE=large or pytest --hypothesis-profile=large.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("large", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
