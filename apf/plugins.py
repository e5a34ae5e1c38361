"""One plug-in idiom for every family of interchangeable parts, and one way to import names on first use.

A family (obstacle types, planners, smoother solvers, QP backends, output formats, vehicle and camera profiles) is
one :class:`Registry`: a name -> one line. A line is either the plug-in itself (a profile, a small record) or
``"module:attribute"``, the plug-in being that attribute of that module, imported on first use (so that naming a
family's members, as ``optplan --help`` does, loads none of their libraries). Optionally a line says which
package its module needs (:class:`Line`), so that what is installed can be told without importing it.

Names are read in any case (``"SZ"`` is ``"sz"``, ``"Intel-Aero"`` is ``"intel-aero"``), in Python as on the
command line. Adding a plug-in is one module with the family's protocol and one line in its registry, or, from
outside the package, one call of :meth:`Registry.register`.

>>> reg = Registry("colour", {"red": (255, 0, 0), "green": (0, 255, 0)})
>>> reg["RED"], "green" in reg, reg.names
((255, 0, 0), True, ('red', 'green'))
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

__all__ = ["Line", "Registry", "UnknownPlugin", "canonical", "lazy_names"]

T = TypeVar("T")


def canonical(name: object, names: Iterable[str]) -> Any:
    """The entry of ``names`` that ``name`` spells in another case (``"SZ"`` for ``"sz"``, ``"Intel-Aero"`` for
    ``"intel-aero"``), else ``name`` as it is (what is not a string included), for the caller to refuse.

    >>> canonical("SZ", ("sz", "mip"))
    'sz'
    >>> canonical("fast", ("sz", "mip"))
    'fast'
    """
    if not isinstance(name, str):
        return name
    names = tuple(names)
    if name in names:
        return name
    folded = [n for n in names if n.casefold() == name.casefold()]
    return folded[0] if len(folded) == 1 else name


class UnknownPlugin(KeyError):
    """A name that is not in a registry; the message lists the names that are."""

    def __init__(self, family: str, name: object, names: tuple[str, ...]):
        super().__init__(name)
        self.family, self.name, self.names = family, name, names

    def __str__(self) -> str:
        return f"unknown {self.family} {self.name!r}: choose one of {', '.join(self.names)}"


@dataclass(frozen=True)
class Line:
    """A registry line whose plug-in is imported on first use.

    Attributes
    ----------
    target : str
        ``"package.module:attribute"``.
    requires : str or None
        The importable package the module needs (``"osqp"``), checked by :meth:`Registry.installed` without
        importing the module; ``None``: nothing beyond this package's own dependencies.
    """

    target: str
    requires: str | None = None

    def __post_init__(self) -> None:
        module, _, attribute = self.target.partition(":")
        if not module or not attribute:
            raise ValueError(f"a registry line is 'module:attribute', not {self.target!r}")

    def load(self) -> Any:
        module, _, attribute = self.target.partition(":")
        return getattr(importlib.import_module(module), attribute)


class Registry(Mapping[str, T], Generic[T]):
    """The named plug-ins of one family: a read-only mapping name -> plug-in, loaded on first use.

    Parameters
    ----------
    family : str
        What a member is, for messages (``"planner"``, ``"output format"``).
    lines : mapping
        Name -> the plug-in, or a :class:`Line` or ``"module:attribute"`` string for one imported on first use.
        The order is kept (it is the order of :attr:`names`, of the command line's choices and of listings).
    """

    def __init__(self, family: str, lines: Mapping[str, T | Line | str]):
        self.family = family
        self._lines: dict[str, T | Line] = {}
        self._loaded: dict[str, T] = {}
        for name, line in lines.items():
            self.register(name, line)

    # -- the mapping ---------------------------------------------------------------------------------------------
    def __getitem__(self, name: str) -> T:
        key = self.canonical(name)
        if key not in self._lines:
            raise UnknownPlugin(self.family, name, self.names)
        if key not in self._loaded:
            line = self._lines[key]
            self._loaded[key] = line.load() if isinstance(line, Line) else line
        return self._loaded[key]

    def __iter__(self) -> Iterator[str]:
        return iter(tuple(self._lines))

    def __len__(self) -> int:
        return len(self._lines)

    def __contains__(self, name: object) -> bool:
        return self.canonical(name) in self._lines

    def __repr__(self) -> str:
        return f"Registry({self.family!r}: {', '.join(self.names)})"

    # -- names ---------------------------------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """The registered names, in order (no plug-in is imported)."""
        return tuple(self._lines)

    def canonical(self, name: object) -> Any:
        """The registered name that ``name`` spells in another case, else ``name`` as it is (for the caller to
        refuse; what is not a string included).

        >>> Registry("planner", {"sz": 1, "mip": 2}).canonical("SZ")
        'sz'
        """
        return canonical(name, self._lines)

    def resolve(self, name: object, error: Callable[[str], Exception]) -> str:
        """The registered name ``name`` stands for; ``error(problem)`` is raised for one that is not."""
        key = self.canonical(name)
        if not isinstance(key, str) or key not in self._lines:
            raise error(f"unknown {self.family}: choose one of {', '.join(self.names)}")
        return key

    def installed(self, name: str) -> bool:
        """Whether ``name`` is registered and the package its line requires can be imported (not importing it)."""
        key = self.canonical(name)
        line = self._lines.get(key) if isinstance(key, str) else None
        if line is None:
            return False
        requires = line.requires if isinstance(line, Line) else None
        return requires is None or importlib.util.find_spec(requires) is not None

    # -- changes -------------------------------------------------------------------------------------------------
    def register(self, name: str, line: T | Line | str, *, replace: bool = False) -> None:
        """Add a plug-in (``line`` as in the constructor); a name already there (in any case) is refused unless
        ``replace``."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"a {self.family}'s name is a non-empty string, not {name!r}")
        existing = self.canonical(name)
        if existing in self._lines and not replace:
            raise ValueError(f"{self.family} {existing!r} is registered already")
        if existing in self._lines:
            self.unregister(existing)
        self._lines[name] = Line(line) if isinstance(line, str) else line

    def unregister(self, name: str) -> None:
        """Remove a plug-in (a name not registered is ignored)."""
        key = self.canonical(name)
        self._lines.pop(key, None)
        self._loaded.pop(key, None)


def lazy_names(package: str, submodules: Mapping[str, tuple[str, ...]],
               namespace: dict[str, Any]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module-level ``__getattr__`` and ``__dir__`` of a package whose public names live in submodules, each
    imported on first access (PEP 562) and then kept in the package's namespace.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    submodules : mapping
        Submodule name (relative to the package, or absolute when it contains the package's name) -> the public
        names it defines.
    namespace : dict
        The package's ``globals()``.

    Usage, in a package's ``__init__.py``::

        __getattr__, __dir__ = lazy_names(__name__, {"solve": ("minimum_snap",)}, globals())
    """
    where = {name: module if module.startswith(package + ".") else f"{package}.{module}"
             for module, names in submodules.items() for name in names}

    def __getattr__(name: str) -> Any:
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where[name]), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:      # the public names, not what the package imported for itself
        return sorted(set(namespace.get("__all__", ())) | set(where))

    return __getattr__, __dir__
