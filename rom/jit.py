"""numba for the rest of rom: its on-disk cache keyed to every source it compiles.

numba's own cache is keyed to the file that holds the ``@njit`` function alone
(its path and modification time), so a compiled kernel goes stale when a
formula it inlines from another module (:mod:`rom.structure.area`,
:mod:`rom.sources.rig`, the slot numbers of :mod:`rom.transient.layout`, ...)
changes. Importing this module points ``NUMBA_CACHE_DIR`` (unless the user set
it) at a folder named by a hash of the text of all of :data:`NUMBA_SOURCES` and
numba's version, ``<user cache>/flapper-rom/numba/<hash>`` (``XDG_CACHE_HOME``
respected, else ``~/.cache``), before numba is imported: a change to any of those
sources gives a fresh folder, the same sources the same one.

Every rom module that compiles with numba imports :data:`njit` from here.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

NUMBA_SOURCES = (
    "structure/area.py",
    "flow/bore_inertia.py",
    "flow/flux.py",
    "flow/volume_gas.py",
    "results/signal_tools.py",
    "sources/codes.py",
    "sources/rig.py",
    "transient/contact.py",
    "transient/contact_basis.py",
    "transient/contact_step.py",
    "transient/damping_energy.py",
    "transient/energy_kernel.py",
    "transient/expint.py",
    "transient/expint_basis.py",
    "transient/expint_global.py",
    "transient/expint_loads.py",
    "transient/expint_steps.py",
    "transient/kernel.py",
    "transient/kernel_contact.py",
    "transient/stop_codes.py",
    "transient/layout.py",
    "transient/lookup.py",
    "transient/rig_kernel.py",
)
"""Files (relative to the ``rom`` package) whose functions numba compiles or inlines."""

_PACKAGE_DIR = Path(__file__).resolve().parent


def sources_key(texts: Mapping[str, bytes], numba_version: str) -> str:
    """Hash naming the cache folder: a pure function of the source texts and numba's version.

    Parameters
    ----------
    texts : mapping of str to bytes
        Source file name (as in :data:`NUMBA_SOURCES`) to its content.
    numba_version : str

    Returns
    -------
    str
        16 hex digits.
    """
    h = hashlib.sha256()
    h.update(f"numba {numba_version}\n".encode())
    for name in sorted(texts):
        data = texts[name]
        h.update(f"{name} {len(data)}\n".encode())
        h.update(data)
    return h.hexdigest()[:16]


def _numba_version() -> str:
    try:
        return version("numba")
    except PackageNotFoundError:  # not installed as a distribution: still a stable key
        return "unknown"


def numba_cache_dir() -> Path:
    """The cache folder for the installed sources and numba (not created here)."""
    texts = {name: (_PACKAGE_DIR / name).read_bytes() for name in NUMBA_SOURCES}
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "flapper-rom" / "numba" / sources_key(texts, _numba_version())


def configure_numba_cache() -> str:
    """Set ``NUMBA_CACHE_DIR`` to :func:`numba_cache_dir` unless it is set; return its value."""
    if not os.environ.get("NUMBA_CACHE_DIR"):
        os.environ["NUMBA_CACHE_DIR"] = str(numba_cache_dir())
    return os.environ["NUMBA_CACHE_DIR"]


def _install_path_free_locator() -> bool:
    """Make the cache of rom's own functions independent of where rom is installed.

    numba files a function's cache under a hash of the source folder's absolute path
    and checks the source file's modification time, so a reinstall into another
    environment (or an mtime change) recompiles. For files inside this package the
    locator below files it under the package-relative folder and stamps it with the
    file's content instead; the folder itself is already named by the content of every
    compiled source. Other files keep numba's own locators. numba's locator classes
    are not a public API: where they differ, nothing is installed and the cache still
    works, keyed per install path (returns False).
    """
    try:
        from numba.core import caching, config
    except ImportError:
        return False
    base = getattr(caching, "UserProvidedCacheLocator", None)
    locators = getattr(getattr(caching, "CacheImpl", None), "_locator_classes", None)
    if base is None or not isinstance(locators, list):
        return False

    class PackageRelativeLocator(base):  # type: ignore[misc, valid-type]
        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            rel = Path(py_file).resolve().parent.relative_to(_PACKAGE_DIR.parent)
            self._cache_path = os.path.join(config.CACHE_DIR, *rel.parts)

        def get_source_stamp(self):
            return hashlib.sha256(Path(self._py_file).read_bytes()).hexdigest()

        @classmethod
        def from_function(cls, py_func, py_file):
            try:
                Path(py_file).resolve().relative_to(_PACKAGE_DIR)
            except (ValueError, OSError):
                return None  # not rom's own source: numba's locators decide
            return super().from_function(py_func, py_file)

    if not any(k.__name__ == "PackageRelativeLocator" for k in locators):
        locators.insert(0, PackageRelativeLocator)
    return True


configure_numba_cache()
PATH_FREE_CACHE = _install_path_free_locator()
"""True when rom's compiled functions are cached independently of the install path."""

from numba import njit  # noqa: E402  (after NUMBA_CACHE_DIR is set)


def kernel_njit(func=None, **options):
    """``njit(cache=True)`` without reference counting, for the transient kernel's inner loop.

    numba's reference counting (its runtime, NRT) increments and decrements a counter
    for every array taken out of a tuple, sliced or passed on; in the kernel's
    right-hand side that was ~60 % of its time (2.8 us against 1.0 us per call on the
    default scene). A function compiled this way (numba's ``_nrt=False``) must not
    allocate (no ``np.zeros``, no array results; numba refuses to compile it
    otherwise) and may only work on arrays its caller holds, which every kernel
    function but the top-level integrator does. ``options`` go to numba's ``njit``
    (``kernel_njit(inline="always")`` as a decorator factory).
    """
    def wrap(f):
        return njit(cache=True, _nrt=False, **options)(f)

    return wrap(func) if func is not None else wrap


__all__ = ["NUMBA_SOURCES", "PATH_FREE_CACHE", "configure_numba_cache", "kernel_njit", "njit",
           "numba_cache_dir", "sources_key"]
