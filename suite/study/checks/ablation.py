"""The `ablation` check: beyond the paper: MF-LSTM-DQN against variants that change one option each.

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``ablation`` (``suite.study.checks``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from suite.aggregate import (  # noqa: E402
    seed_table,
    team_table,
)
from suite.labels import (  # noqa: E402
    input_label,
    input_modes,
    label_of,
    label_order,
    learns,
    style_of,
)
from suite.stats import (  # noqa: E402
    CI_LABEL,
)
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import (  # noqa: E402
    BEYOND_PREFIX,
    beats,
    everywhere,
    per_seed,
)
from suite.study.figures import (  # noqa: E402
    Drawn,
    scenario_order,
)
from suite.style import line_kwargs  # noqa: E402

# ------------------------------------------------------------------------------ claims


#: how a variant's claim reads where the name says what it removes ("the mean action helps")
ABLATION_CLAIMS = {"no_mean_action": "The mean action helps {label}"}


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """Each learner (each input, the paper's first) against each of its variants in the study
    (``[variants.METHOD]``), per scenario × robots: the difference of the seed means, the
    learner's minus the variant's, with its Welch interval, and the probability that a seed of
    the learner beats a seed of the variant, with its bootstrap interval; then "in every
    setting". A variant named ``no_mean_action`` reads "The mean action helps ..."."""
    teams = team_table(rows)
    if "variant" not in teams:
        return []
    out: list[dict[str, Any]] = []
    for method in [m for m in dict.fromkeys(teams["method"]) if learns(m)]:
        ours = teams[teams["method"] == method]
        for mode in input_modes(ours):
            mine = ours[ours["obs_mode"] == mode]
            label = label_of(method, mode)
            for variant in dict.fromkeys(mine["variant"].dropna()):
                text = ABLATION_CLAIMS.get(
                    variant, "{label} outperforms its variant " + variant.replace("_", " ")
                ).format(label=label)
                settings = []
                for (scenario, n), group in mine.groupby(["scenario", "n_robots"]):
                    full = per_seed(group[group["variant"].isna()]).to_numpy()
                    other = per_seed(group[group["variant"] == variant]).to_numpy()
                    if not len(full) or not len(other):
                        continue
                    settings.append(
                        beats(
                            f"{BEYOND_PREFIX}{text} ({scenario}, {n} robots)",
                            f"mean team objective over seeds, {label_of(method)} − its variant "
                            f"{variant} (nats)",
                            full,
                            other,
                            input=mode,
                            variant=variant,
                            scenario=scenario,
                            n_robots=int(n),
                            method=float(full.mean()),
                            variant_mean=float(other.mean()),
                        )
                    )
                if settings:
                    settings.append(
                        everywhere(
                            f"{BEYOND_PREFIX}{text} in every setting",
                            "settings (scenario × robots) where the difference's interval lies "
                            "above 0",
                            [r["verdict"] for r in settings],
                            input=mode,
                            variant=variant,
                        )
                    )
                out += settings
    return out


# ----------------------------------------------------------------------------- figures


def figures(rows: pd.DataFrame) -> Drawn:
    """One panel per learner input (and scenario): the team objective against the number of
    robots for the learner, each of its variants and the heuristics; the learner in its own
    style, its variants in colours and markers of their own (the same in every panel)."""
    teams = team_table(rows)
    if "variant" not in teams:
        teams = teams.assign(variant=None)
    table = seed_table(teams, ["label", "method", "obs_mode", "variant", "scenario", "n_robots"])
    variants = list(dict.fromkeys(teams["variant"].dropna()))
    # the learner's own colour is the first of "colorblind": its variants take the others
    palette = (sns.color_palette("colorblind", 10)[1:] * 2)[: max(len(variants), 1)]
    markers = ["s", "^", "D", "v", "P", "X", "*", "h"]
    modes = input_modes(teams)
    panels = [(mode, sc) for mode in modes for sc in scenario_order(teams)]
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.2 * len(panels) + 3.2, 4.8), squeeze=False, sharey=True
    )
    for ax, (mode, scenario) in zip(axes.flat, panels):
        sub = table[(table["scenario"] == scenario)]
        shown = sub[(sub["obs_mode"] == mode) | sub["obs_mode"].isna()]
        for label in label_order(shown["label"]):
            group = shown[shown["label"] == label].sort_values("n_robots")
            variant = group["variant"].iloc[0]
            if pd.isna(variant):
                kw = line_kwargs(style_of(label))
                colour = kw["color"]
            else:
                i = variants.index(variant)
                colour = palette[i]
                kw = {"color": colour, "marker": markers[i % len(markers)], "ls": "--"}
            ax.plot(group["n_robots"], group["objective"], label=label, lw=1.5, ms=6, **kw)
            ax.fill_between(
                group["n_robots"], group["ci_low"], group["ci_high"], color=colour, alpha=0.1
            )
        ax.set_title(f"{input_label(mode)}, {scenario}", fontsize=10)
        ax.set_xticks(sorted(shown["n_robots"].unique()))
        ax.set_xlabel("robots")
        ax.set_ylabel("team objective (nats)")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.22))  # hides no band
    fig.suptitle(
        "Ablations of the learner (beyond the paper): each variant trained and evaluated on the "
        f"same worlds and seeds, mean over {int(table['seeds'].max())} seeds, bands: {CI_LABEL}",
        fontsize=10,
    )
    fig.tight_layout()
    return [(fig, "ablation")]


CHECK = register_check(
    Check(
        name="ablation",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
    )
)
