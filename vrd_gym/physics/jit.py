"""numba compilation settings of the package, and a compile cache that notices changed dependencies.

numba keys a cached function on its own source file only: a cached function that inlines the laws
of :mod:`vrd_gym.physics.laws` (or calls the kernel) would keep a stale copy of them after those
files change. :func:`cached_njit` adds a fingerprint of the source of the modules a function
depends on to each cache entry's key, so an edit of any of them recompiles it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numba as nb

try:  # numba's per-function cache (numba >= 0.49 keys entries with ``_index_key``)
    from numba.core.caching import FunctionCache
except ImportError:  # pragma: no cover (a numba without it: its own cache, file-keyed only)
    FunctionCache = None  # type: ignore[misc, assignment]  # mypy cannot type this fallback

__all__ = ["INLINE", "JIT", "cached_njit", "source_fingerprint"]

#: Options of every compiled function of the package: the GIL released, numpy's error model
#: (a division by zero gives inf or NaN instead of raising, so the loops keep no checks).
JIT: dict[str, Any] = {"nogil": True, "error_model": "numpy"}
#: Options of the helpers inlined into their callers (not cached themselves: the caller's cache
#: entry holds them).
INLINE: dict[str, Any] = {"inline": "always", **JIT}


def source_fingerprint(modules: tuple[ModuleType, ...]) -> str:
    """A hash of the source files of ``modules`` (their compiled code where none is readable)."""
    sha = hashlib.sha256()
    for module in modules:
        try:
            with open(module.__file__ or "", "rb") as fh:
                sha.update(fh.read())
        except OSError:  # no readable source (a frozen or zipped install): the module's name
            sha.update(module.__name__.encode())
    return sha.hexdigest()


if FunctionCache is not None:

    class _DependentCache(FunctionCache):
        """numba's function cache with an extra component in every index key."""

        def __init__(self, py_func: Callable, extra_key: str):
            super().__init__(py_func)
            self._extra_key = extra_key

        def _index_key(self, sig: Any, codegen: Any) -> tuple:
            return (*super()._index_key(sig, codegen), self._extra_key)


def cached_njit(*depends_on: ModuleType, **options: Any) -> Callable[[Callable], Any]:
    """``numba.njit(cache=True, **JIT, **options)`` whose cache entries are also keyed on the
    source of the modules ``depends_on`` (those whose inlined or called code it compiles in)."""
    key = source_fingerprint(depends_on)

    def decorate(fn: Callable) -> Any:
        dispatcher = nb.njit(cache=True, **{**JIT, **options})(fn)
        if FunctionCache is not None and hasattr(FunctionCache, "_index_key"):
            dispatcher._cache = _DependentCache(dispatcher.py_func, key)
        return dispatcher

    return decorate
