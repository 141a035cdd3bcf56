"""Methods from other packages: the ``mfis_suite.methods`` entry-point group.

A package registers a method without editing the suite by declaring, in its ``pyproject.toml``,

    [project.entry-points."mfis_suite.methods"]
    my_method = "my_package.my_module:MyMethod"

where ``MyMethod`` is a ``suite.methods.Method`` subclass whose ``name`` is ``"my_method"`` (or the
entry point names a module whose import registers it with ``@register``). ``suite.methods`` loads
the group when it is first imported, so every command, study and test sees the method in
``METHODS``. A plugin that fails to load is reported with a warning naming it, and left out.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from importlib import metadata
from types import ModuleType

from suite.methods.base import METHODS, Method, register

ENTRY_POINT_GROUP = "mfis_suite.methods"


def _entry_points(group: str, path: Sequence[str] | None) -> Iterable[metadata.EntryPoint]:
    """The entry points of ``group``: of every installed distribution, or (``path``) only of
    those found in these folders."""
    if path is None:
        return metadata.entry_points(group=group)
    return [
        entry
        for dist in metadata.distributions(path=list(path))
        for entry in dist.entry_points
        if entry.group == group
    ]


def load_plugins(group: str = ENTRY_POINT_GROUP, path: Sequence[str] | None = None) -> list[str]:
    """Load every entry point of ``group``; returns the names of the methods it added.

    :param path: look only in the distributions of these folders (default: every installed
        one); the suite's tests pass their own folder, so that plugins a user has installed
        do not change what they load.
    """
    added = []
    for entry in _entry_points(group, path):
        where = f"entry point {entry.name!r} ({entry.value}) of group {group!r}"
        try:
            obj = entry.load()
            if isinstance(obj, type) and issubclass(obj, Method):
                if obj.name != entry.name:
                    raise ValueError(
                        f"the entry point's name must be the method's name, {obj.name!r}"
                    )
                register(obj)
            elif not isinstance(obj, ModuleType):
                raise ValueError(
                    f"it must name a Method subclass or a module, got {type(obj).__name__}"
                )
            if entry.name not in METHODS:
                raise ValueError(f"loading it registered no method named {entry.name!r}")
        except Exception as err:  # a broken plugin must not stop the suite
            warnings.warn(
                f"method plugin not loaded: {where}: {type(err).__name__}: {err}",
                RuntimeWarning,
                stacklevel=2,
            )
            continue
        added.append(entry.name)
    return added
