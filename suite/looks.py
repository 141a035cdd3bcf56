"""How a method or an input declares its look: plain data, read by the figures.

A heuristic declares one ``Style`` (colour, marker, line style, marker fill), a learner a
``Family`` (a dark and a light shade of one colour, and its marker), and each learner input an
``InputLook`` (which shade, line style and fill it gives its learner). They are data only: how a
look becomes matplotlib's keyword arguments, the palette and the fallbacks live in
``suite.style``, which the computation never imports, so restyling a figure leaves every stored
cell valid (``suite.study.fingerprint``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

#: a matplotlib line style: a name ("-", "--", ":", "-.") or (offset, (on, off, ...))
LineStyle = Union[str, tuple[float, tuple[float, ...]]]  # noqa: UP007 (a runtime alias on 3.10)


@dataclass(frozen=True)
class Style:
    """The look of one label: colour, marker, line style and marker fill (matplotlib's
    fillstyle: full, none (hollow), left, right, bottom, top)."""

    color: str
    marker: str
    linestyle: LineStyle
    fill: str = "full"

    def key(self) -> tuple[str, str, str, str]:
        """What tells this style from another: colour, marker, line style, fill."""
        return (self.color, self.marker, str(self.linestyle), self.fill)


@dataclass(frozen=True)
class InputLook:
    """How one learner input changes its learner's look: the shade of the learner's colour
    family (0 dark, 1 light), the line style and the marker fill."""

    shade: int
    linestyle: LineStyle
    fill: str


@dataclass(frozen=True)
class Family:
    """A learner's look: a dark and a light shade of one colour, and its own marker."""

    dark: str
    light: str
    marker: str

    def with_input(self, look: InputLook | None) -> Style:
        """The style of this learner with one input (the paper input's look when None)."""
        look = look or InputLook(0, "-", "full")
        return Style(
            self.light if look.shade else self.dark, self.marker, look.linestyle, look.fill
        )
