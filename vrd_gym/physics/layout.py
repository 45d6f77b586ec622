"""Named layouts of the compiled cores' float64 rows: every column has a name, none a hand number.

A layout is an :class:`~enum.IntEnum` whose members are numbered 0, 1, 2, ... in the order they
are declared (``auto()``), so inserting a column renumbers the others and every reader and writer
follows, because both use the names. Members are plain ints to numpy and compile-time constants
inside numba-compiled code (``row[Acc.T]`` compiles to the same instructions as ``row[0]``).
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import IntEnum
from typing import Any

__all__ = ["Layout", "layout_of", "legacy_names"]


class Layout(IntEnum):
    """Base of the row layouts: ``auto()`` numbers the members from 0 in declaration order."""

    @staticmethod
    def _generate_next_value_(name: str, start: int, count: int, last_values: list[Any]) -> int:
        return count


def layout_of(name: str, names: Iterable[str]) -> Any:
    """A layout whose members are ``names``, numbered from 0 in their order (for a layout that
    must follow another declaration, such as the fields of a dataclass). Typed ``Any``: a type
    checker cannot see members generated at run time."""
    return IntEnum(name, [(n, k) for k, n in enumerate(names)])


def legacy_names(prefix: str, layout: type[IntEnum]) -> dict[str, IntEnum]:
    """``{prefix + MEMBER: member}``: the flat constant names (``A_T``, ``P_MC``) the layouts
    replaced, for a module's ``__getattr__`` while code elsewhere still reads them."""
    return {prefix + m.name: m for m in layout}
