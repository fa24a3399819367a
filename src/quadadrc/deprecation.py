"""Names kept for one release where they used to be: a module's renamed names answer with
their new object and a ``DeprecationWarning`` (CHANGELOG.md has the tables)."""

from __future__ import annotations

import sys
import warnings
from types import FrameType
from typing import Any, Callable

__all__ = ["renamed", "caller_level"]


def caller_level() -> int:
    """The ``stacklevel`` of a warning raised where this is called that names the first
    frame outside quadadrc: the user's line, however deep in the package the deprecated
    path was reached (Python's default filters show a ``DeprecationWarning`` only when it is
    attributed to ``__main__``)."""
    frame: FrameType | None = sys._getframe(1)
    level = 1
    while frame is not None and frame.f_globals.get("__name__", "").split(".")[0] == "quadadrc":
        frame, level = frame.f_back, level + 1
    return level


def renamed(module: str, names: dict[str, str], namespace: dict[str, Any],
            why: str) -> Callable[[str], Any]:
    """A module ``__getattr__`` that gives ``namespace[new]`` for each old name of ``names``
    (old -> new), warning that it is ``new`` now and ``why``; any other name is an
    ``AttributeError`` as usual.

    Examples
    --------
    >>> import warnings
    >>> class New: ...
    >>> get = renamed("m", {"Old": "New"}, {"New": New}, "a better name")
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     old = get("Old")
    >>> old is New, str(w[0].message).split(";")[0]
    (True, 'm.Old is now New')
    """
    def __getattr__(name: str) -> Any:
        if name in names:
            new = names[name]
            warnings.warn(f"{module}.{name} is now {new}; import {new} from there ({why}; the "
                          "old name is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
            return namespace[new]
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    return __getattr__
