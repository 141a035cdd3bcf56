"""How looks are drawn: the palette, the keyword arguments of a style, the fallbacks.

Colours are the Okabe–Ito palette (Okabe & Ito, 2008; safe for the common colour-vision
deficiencies), and no two methods differ by colour alone: each method has its own marker as well.
A method declares its look on its class (``Method.style``: a ``suite.looks.Style`` for a
heuristic, a ``Family`` for a learner) and each learner input in ``suite.env.inputs`` (an
``InputLook``: the paper's input dark, solid and filled, "with uncertainty patches" light, dashed
and hollow); ``suite.labels.style_of`` puts them together for a label, and ``line_kwargs`` and ``point_kwargs``
turn the result into matplotlib's keyword arguments. The computation never imports this module:
restyling leaves every stored cell valid. Nothing here imports matplotlib.
"""

from __future__ import annotations

import zlib
from typing import Any

from suite.looks import Family, InputLook, LineStyle, Style

__all__ = [
    "DPI",
    "FALLBACK",
    "OKABE_ITO",
    "PATH_COLORS",
    "Family",
    "InputLook",
    "LineStyle",
    "Style",
    "fallback_style",
    "line_kwargs",
    "point_kwargs",
]

#: the resolution of every PNG the suite writes (a PDF is written beside each one)
DPI = 150

#: Okabe–Ito, by name
OKABE_ITO = {
    "orange": "#E69F00",
    "sky blue": "#56B4E9",
    "bluish green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish purple": "#CC79A7",
    "black": "#000000",
}
#: robot paths over a light map: the seven Okabe–Ito colours other than black
PATH_COLORS = tuple(c for name, c in OKABE_ITO.items() if name != "black")


def line_kwargs(style: Style) -> dict[str, Any]:
    """Keyword arguments for ``Axes.plot`` / ``Axes.errorbar`` drawing ``style``."""
    face = "white" if style.fill == "none" else style.color
    return {
        "color": style.color,
        "marker": style.marker,
        "ls": style.linestyle,
        "mfc": face,
        "mec": style.color,
        "fillstyle": "full" if style.fill == "none" else style.fill,
        "mfcalt": "white",
    }


def point_kwargs(style: Style) -> dict[str, Any]:
    """Keyword arguments for a marker of ``style`` with no line."""
    return line_kwargs(style) | {"ls": "none"}


#: labels with no declared look get one of these, by a stable hash of the label
FALLBACK = tuple(
    Style(c, m, "-") for m in ("h", "p", "<", ">", "d") for c in ("#4D4D4D", "#B0B0B0")
)


def fallback_style(label: str) -> Style:
    """The style of a label no method or input declares (stable across runs)."""
    return FALLBACK[zlib.crc32(label.encode()) % len(FALLBACK)]
