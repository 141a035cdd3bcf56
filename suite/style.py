"""One look per method, the same in every figure: colour, marker and line style.

Colours are the Okabe–Ito palette (Okabe & Ito, 2008; safe for the common colour-vision
deficiencies), and no two methods differ by colour alone: each method has its own marker as well.
A learner's inputs share the method's colour family and marker: the paper's input is the dark shade
with a solid line and a filled marker, "with uncertainty patches" the light shade with a dashed line
and a hollow marker, "with the global uncertainty map" the dark shade, dotted, half-filled. The
heuristics have their own colours, markers and line styles. Nothing here imports matplotlib.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Any

from suite.aggregate import DISPLAY, INPUTS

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


@dataclass(frozen=True)
class Style:
    color: str
    marker: str
    linestyle: str | tuple[float, tuple[float, ...]]
    fill: str = "full"  # matplotlib fillstyle: full, none (hollow), left (half)

    def line(self) -> dict[str, Any]:
        """Keyword arguments for ``Axes.plot`` / ``Axes.errorbar``."""
        face = "white" if self.fill == "none" else self.color
        return {
            "color": self.color,
            "marker": self.marker,
            "ls": self.linestyle,
            "mfc": face,
            "mec": self.color,
            "fillstyle": "full" if self.fill == "none" else self.fill,
            "mfcalt": "white",
        }

    def point(self) -> dict[str, Any]:
        """Keyword arguments for a marker with no line."""
        return self.line() | {"ls": "none"}

    def key(self) -> tuple[str, str, str, str]:
        """What tells this style from another: colour, marker, line style, fill."""
        return (self.color, self.marker, str(self.linestyle), self.fill)


#: learners: (dark shade, light shade, marker)
LEARNERS = {
    "MF-LSTM-DQN": ("#0072B2", "#56B4E9", "o"),  # blue, sky blue
    "PPO": ("#D55E00", "#E69F00", "s"),  # vermillion, orange
    "DQN": ("#00745A", "#4CC3A2", "^"),  # bluish green, dark and light
    "QR-DQN": ("#A8447F", "#E3A6C8", "v"),  # reddish purple, dark and light
    "RecurrentPPO": ("#5F4B00", "#C9B800", "P"),  # olive: dark yellow and yellow
    "PPO+imitation": ("#7F2D00", "#F2B45C", "d"),  # PPO's family, darker and paler
    "PPO-residual": ("#4A1A00", "#FFD08A", "p"),  # PPO's family, darkest and palest
}
#: the input variants of a learner: (shade, line style, fill)
VARIANTS: dict[str, tuple[int, str | tuple[float, tuple[float, ...]], str]] = {
    INPUTS["paper"]: (0, "-", "full"),
    INPUTS["local"]: (1, "--", "none"),
    INPUTS["global"]: (0, ":", "left"),
    INPUTS["gains"]: (1, (0, (3.0, 1.0, 1.0, 1.0)), "right"),
    INPUTS["team_gains"]: (0, (0, (5.0, 1.5)), "bottom"),
}
HEURISTICS = {
    "SSPG": Style("#000000", "D", "-."),
    "RW": Style("#8C8C8C", "X", (0, (1, 1.5))),
    "Lawnmower": Style("#CC79A7", "*", (0, (5, 1.5, 1, 1.5, 1, 1.5))),
    "Rollout": Style("#000000", "H", "-"),  # SSPG's colour (its base policy), solid
}
#: labels nobody named above get one of these, by a stable hash of the label
FALLBACK = tuple(
    Style(c, m, "-") for m in ("h", "p", "<", ">", "d") for c in ("#4D4D4D", "#B0B0B0")
)


def style_of(label: str) -> Style:
    """The style of a label from ``suite.aggregate.labels``: "SSPG", "MF-LSTM-DQN (paper input)",
    "PPO (with uncertainty patches)"; an "after N episodes" suffix keeps its learner's style."""
    name, _, rest = label.partition(" (")
    name = name.split(" after ")[0]
    if name in HEURISTICS and not rest:
        return HEURISTICS[name]
    if name in LEARNERS:
        variant = rest.split(")")[0]
        shade, ls, fill = VARIANTS.get(variant, (0, "-", "full"))
        return Style(LEARNERS[name][shade], LEARNERS[name][2], ls, fill)
    return FALLBACK[zlib.crc32(label.encode()) % len(FALLBACK)]


def every_label() -> list[str]:
    """Every method × input label the suite can draw (the tests check their styles differ)."""
    from suite.aggregate import label_of, learns

    out = []
    for method in DISPLAY:
        if learns(method):
            out += [label_of(method, mode) for mode in INPUTS]
        else:
            out.append(label_of(method))
    return out
