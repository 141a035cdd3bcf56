"""How methods and inputs are named and drawn: every label and style, derived from the registries.

A method's display name, look and whether it goes beyond the paper live on its class
(``Method.display``, ``Method.style``, ``Method.beyond_paper``); an input's label and look live in
``suite.env.inputs``. This module puts them together: "MF-LSTM-DQN (paper input)" and its style,
the order labels are reported in, and the reference every figure and claim compares with
(``REFERENCE``, SSPG). Nothing here is a second copy of a name or a colour.
"""

from __future__ import annotations

import dataclasses
import re

import pandas as pd

from suite.env.inputs import INPUTS
from suite.methods import METHODS
from suite.methods.base import REFERENCE
from suite.methods.symmetry import DECODING_LABEL
from suite.style import Family, Style, fallback_style

__all__ = [
    "REFERENCE",
    "beyond_paper_methods",
    "display_name",
    "every_label",
    "input_label",
    "input_modes",
    "label_of",
    "label_order",
    "labels",
    "learns",
    "reference_label",
    "style_of",
]

#: suffixes a label may carry that keep its learner's style: a checkpoint, a named variant
_SUFFIX = re.compile(r"( after [\d,]+ (episodes|robot-steps)|, [^()]+)$")


def learns(method: str) -> bool:
    """Whether ``method`` is a registered learner."""
    return method in METHODS and METHODS[method].learns


def display_name(method: str) -> str:
    """How ``method`` is named in figures, tables and claims (its own name if unregistered)."""
    return METHODS[method].display if method in METHODS else method


def input_label(obs_mode: str) -> str:
    """How a learner input is named: "paper input", "with uncertainty patches"."""
    return INPUTS[obs_mode].label if obs_mode in INPUTS else obs_mode


def label_of(method: str, obs_mode: str | None = None) -> str:
    """ "SSPG", or "MF-LSTM-DQN (paper input)": a learner's label names its input."""
    name = display_name(method)
    if learns(method) and obs_mode is not None:
        return f"{name} ({input_label(obs_mode)})"
    return name


def reference_label() -> str:
    """The label of the method every figure and claim measures others against (SSPG)."""
    return label_of(REFERENCE)


def beyond_paper_methods() -> list[str]:
    """The registered methods beyond the paper's: planners first, then learners, each in
    registry order."""
    beyond = [m for m, cls in METHODS.items() if cls.beyond_paper]
    return sorted(beyond, key=lambda m: METHODS[m].learns)


def labels(rows: pd.DataFrame) -> pd.Series:
    """Each row's label: the method, the learner's input, its form (MF-LSTM-DQN's ", shared
    network"; a study's variant), its decoding (", best of 8 symmetric starts"), and the training length where one learner was evaluated at
    several (the uncertainty study's checkpoints)."""
    modes = rows["obs_mode"] if "obs_mode" in rows else pd.Series(None, index=rows.index)
    out = pd.Series(
        [label_of(m, o) for m, o in zip(rows["method"], modes)], index=rows.index, dtype=object
    )
    variant = rows["variant"] if "variant" in rows else pd.Series(None, index=rows.index)
    if "networks" in rows:  # MF-LSTM-DQN with one network shared by every robot (not a variant)
        shared = (rows["networks"] == "shared") & variant.isna()
        out = out.where(~shared, out + ", shared network")
    if "variant" in rows:  # a study's variant of a learner (an ablation): ", no mean action"
        out = out.where(variant.isna(), out + ", " + variant.astype(str).str.replace("_", " "))
    if "decoding" in rows:  # decoded as the best of the symmetric images of each start
        for decoding, words in DECODING_LABEL.items():
            out = out.where(rows["decoding"] != decoding, out + ", " + words)
    by_episodes = pd.Series(False, index=rows.index)
    if "train_episodes" in rows:  # checkpoints in episodes (the uncertainty study's)
        stages = rows.groupby(out)["train_episodes"].nunique()
        by_episodes = out.map(stages).fillna(0) > 1
        episodes = rows["train_episodes"].astype("Int64").astype(str)
    if "train_timesteps" in rows:  # else in robot-steps (the comparison's)
        # only a budget in robot-steps: one in episodes has as many robot-steps as its team size
        in_steps = (
            rows["train_episodes"].isna()
            if "train_episodes" in rows
            else pd.Series(True, index=rows.index)
        )
        counted = rows["train_timesteps"].where(in_steps)
        stages = counted.groupby(out).nunique()
        by_steps = (out.map(stages).fillna(0) > 1) & ~by_episodes & in_steps
        steps = rows["train_timesteps"].map(lambda v: "" if pd.isna(v) else f"{int(v):,}")
        out = out.where(~by_steps, out + " after " + steps + " robot-steps")
    if "train_episodes" in rows:
        out = out.where(~by_episodes, out + " after " + episodes + " episodes")
    return out


def label_order(labels_: pd.Series | list[str]) -> list[str]:
    """Learners first, by input in ``INPUTS`` order (the paper's first), then the heuristics."""
    names = list(dict.fromkeys(labels_))
    order = list(INPUTS)

    def key(label: str) -> tuple[int, int, str]:
        for i, mode in enumerate(order):
            if f"({input_label(mode)})" in label:
                return (0, i, label)
        return (1, 0, label)

    return sorted(names, key=key)


def input_modes(rows: pd.DataFrame) -> list[str]:
    """The learner inputs present in ``rows``, in ``INPUTS`` order (the paper's first)."""
    present = set(rows["obs_mode"].dropna()) if "obs_mode" in rows else set()
    return [m for m in INPUTS if m in present]


def _styles() -> dict[str, Style]:
    """The style of every method × input label, from the methods' and inputs' declared looks."""
    out: dict[str, Style] = {}
    for method, cls in METHODS.items():
        look = cls.style
        if isinstance(look, Family):
            out[label_of(method)] = look.with_input(None)
            if cls.learns:
                for mode, entry in INPUTS.items():
                    out[label_of(method, mode)] = look.with_input(entry.look)
        elif isinstance(look, Style):
            out[label_of(method)] = look
    return out


def style_of(label: str) -> Style:
    """The style of a label of ``labels``: its method's look with its input's; a checkpoint
    ("… after 400 episodes") or a variant ("…, no mean action") keeps its learner's. A label no
    method or input declares gets a stable fallback. A label decoded as the best of the
    symmetric starts keeps its method's colour and fill, with a star for a marker and a dotted
    line, so that it stands out beside the single decoding."""
    styles = _styles()
    base = label
    while base not in styles:
        stripped = _SUFFIX.sub("", base)
        if stripped == base:
            return fallback_style(label)
        base = stripped
    if any(f", {words}" in label for words in DECODING_LABEL.values()):
        return dataclasses.replace(styles[base], marker="*", linestyle=(0, (1, 1.5)))
    return styles[base]


def every_label() -> list[str]:
    """Every method × input label the suite can draw (the tests check their styles differ)."""
    out = []
    for method in METHODS:
        if learns(method):
            out += [label_of(method, mode) for mode in INPUTS]
        else:
            out.append(label_of(method))
    return out
