"""Package boundaries that import their public names on first use (PEP 562), so that ``optplan --help`` loads no
solver backend (``comparisons/results/startup.md``)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_names"]


def lazy_names(package: str, submodules: Mapping[str, tuple[str, ...]],
               namespace: dict[str, Any]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module-level ``__getattr__`` and ``__dir__`` of a package whose public names live in submodules.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    submodules : mapping
        Submodule name (relative to the package) -> the public names it defines.
    namespace : dict
        The package's ``globals()``: a name, once imported, is kept there.

    Usage, in a package's ``__init__.py``::

        __getattr__, __dir__ = lazy_names(__name__, {"solve": ("minimum_snap",)}, globals())
    """
    where = {name: f"{package}.{module}" for module, names in submodules.items() for name in names}

    def __getattr__(name: str) -> Any:
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where[name]), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:      # the public names, not what the package imported for itself
        return sorted(set(namespace.get("__all__", ())) | set(where))

    return __getattr__, __dir__
