"""The package's one caching mechanism: bounded memoization of pure functions.

Only work that is slow and repeated with the same inputs is cached: loading a shipped
database (seconds), generating a keyframe library, a GLI plan (its index tables), an
MJCF's joint ranges, a character's retargeting layout, and the Dynamixel SDK's port classes
(built on first use, as the SDK is optional). Every module-level cache is made here (an
object may still keep what it derived, e.g. a refinement per setting), so all of them are
listed in one registry and :func:`clear_caches` empties them all (tests use it, and
so can a user who edits a model file while a process runs).

- :func:`memoize` caches by the (hashable) arguments, least recently used first out.
- :func:`memoize_per_object` caches by the identity of its first argument, weakly: the
  entry goes away with the object (so the result must not refer to it), and a new object
  can never see another's result (keying
  by ``id()`` could, once the old object is freed and its id reused).
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_CLEARERS: list[Callable[[], None]] = []


def memoize(maxsize: int) -> Callable[[F], F]:
    """Decorator: cache up to ``maxsize`` results keyed by the call's arguments."""

    def wrap(fn: F) -> F:
        cached = functools.lru_cache(maxsize=maxsize)(fn)
        _CLEARERS.append(cached.cache_clear)
        return cached  # type: ignore[return-value]  # lru_cache keeps fn's signature

    return wrap


def memoize_per_object(fn: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """Decorator for a one-argument function of an object: one result per live object."""
    results: weakref.WeakKeyDictionary[Any, Any] = weakref.WeakKeyDictionary()
    _CLEARERS.append(results.clear)

    @functools.wraps(fn)
    def cached(obj: Any) -> Any:
        try:
            return results[obj]
        except KeyError:
            value = results[obj] = fn(obj)
            return value

    return cached


def clear_caches() -> None:
    """Empty every cache made by this module."""
    for clear in _CLEARERS:
        clear()
