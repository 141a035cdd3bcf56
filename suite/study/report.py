"""Reports: an executed notebook per study (figures, the table behind them, the config and the
paper's claim tested by the numbers), with its HTML beside it."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

import nbformat
from nbclient import NotebookClient
from nbconvert import HTMLExporter
from traitlets.config import Config

from suite.io import write_text_atomic
from suite.schema import REPORT_COLUMNS

if TYPE_CHECKING:
    from suite.study.spec import StudySpec


def input_note(inputs: list[str] | None = None) -> str:
    """The report's note on which input each learner had: one sentence per input of
    ``suite.env.inputs`` (those of ``inputs``, every one when None), then the methods that read
    no observation."""
    from suite.env.inputs import INPUTS
    from suite.labels import display_name
    from suite.methods import METHODS

    shown = [m for name, m in INPUTS.items() if inputs is None or name in inputs]
    sentences = [f"A learner labelled *({m.label})* {m.note}" for m in shown]
    if not shown:
        sentences = ["No learner takes part in this study."]
    if any(m.paper for m in shown):
        sentences.append(
            "Claims about the paper's method are judged on the paper-input learner first."
        )
    readers = [display_name(n) for n, c in METHODS.items() if not c.learns]
    return (
        "**Which input each learner had.** "
        + " ".join(sentences)
        + f" The methods that do not learn ({', '.join(readers)}) read no observation."
    )


def _has_tables(check: str) -> bool:
    from suite.study.checks import check_of

    return check_of(check).tables is not None


def quick_banner(name: str) -> str:
    """The note at the top of a quick-scale report: what it is not, and how to make what it is
    not."""
    return (
        "> **Quick scale: a smoke test, not the paper-scale record.** This report comes from a "
        "`--quick` run (few seeds, short episodes and training): it shows that the study runs end "
        "to end, and its numbers and verdicts are not evidence for or against the paper's claim. "
        f"The paper-scale record is made by `python -m suite.study {name}` (results in "
        f"`results/{name}/`, report in `reports/{name}.html`)."
    )


def _command(spec: StudySpec, meta: dict) -> str:
    quick = meta["scale"] == "quick"
    seeds = "" if meta["seeds"] == spec.scale(quick).seeds else f" --seeds {meta['seeds']}"
    return f"python -m suite.study {spec.name}{' --quick' if quick else ''}{seeds}"


def _notebook(spec: StudySpec, results: Path, reports: Path) -> nbformat.NotebookNode:
    md, code = nbformat.v4.new_markdown_cell, nbformat.v4.new_code_cell
    meta = json.loads((results / "meta.json").read_text())
    warnings = "".join(f"\n\n> **Warning:** {w}" for w in meta.get("warnings", []))
    banner = f"{quick_banner(spec.name)}\n\n" if meta["scale"] == "quick" else ""
    cells = [
        md(
            f"# Study `{spec.name}`{f' — the paper’s {spec.figure}' if spec.figure else ''}\n\n"
            f"{banner}**Claim tested:** {spec.claim}\n\n"
            f"**Protocol:** {spec.protocol(meta['scale'] == 'quick', seeds=meta['seeds'])}.\n\n"
            f"Made by `{_command(spec, meta)}` ({meta['scale']} scale, {meta['cells']} cells, "
            f"{meta['seeds']} seeds, executor `{meta['executor']}`). Objectives are in nats: "
            "F(V_T) − F(V_0), recomputed from the visited set. Across seeds: the mean over seeds "
            "of each seed's mean, with a 95% Hall t-interval (skewness-corrected Student t; its "
            f"coverage is checked by simulation in `tests/test_stats.py`).{warnings}\n\n"
            f"{input_note(meta.get('inputs'))}\n\n"
            "*This page shows the outputs only; the notebook beside it "
            f"(`{spec.name}.ipynb`) holds the code and reruns as it is.*"
        ),
        *(
            [
                md(
                    "## Where this study departs from the paper\n\n"
                    + "\n".join(f"- {d}" for d in spec.deviations)
                )
            ]
            if spec.deviations
            else []
        ),
        code(
            "import json\nfrom pathlib import Path\n\n"
            "from IPython.display import HTML, Image, Markdown, display\n\n"
            "from suite.study import tables\nfrom suite.study.table import load_rows\n\n"
            f"results = Path({os.path.relpath(results.resolve(), reports.resolve())!r})  "
            "# relative to this notebook: the two folders can move together\n"
            "rows = load_rows(results)  # rows.csv.xz, each robot's path as JSON text\nmeta = json.loads((results / 'meta.json').read_text())\n"
            "claims = json.loads((results / 'claims.json').read_text())\n"
            "print(f\"{len(rows)} rows from {meta['cells']} cells, \"\n"
            "      f\"{tables.number(meta['cell_wall_seconds_total'])} s of cell time\")"
        ),
        md("## The figure"),
        code("for png in sorted(results.glob('*.png')):\n    display(Image(filename=str(png)))"),
        md(
            "## The claims, tested\n\nEach record of `claims.json`: *confirmed* when the "
            "statistic's interval lies on the claimed side of the threshold, *refuted* when it lies "
            "wholly on the other side, *inconclusive* when it straddles it. Numbers are rounded to "
            "3 significant figures (`claims.json` keeps them in full)."
        ),
        code(
            "table = tables.claims_frame(claims)\n"
            "display(Markdown(tables.verdict_counts(claims)))\n"
            "display(HTML(tables.html(table, left=['verdict', 'claim'])))\n"
            "if note := tables.legend(table):\n"
            "    display(Markdown(f'*{note}.*'))"
        ),
        md("### The numbers behind each verdict"),
        code(
            "details = []\n"
            "for c in claims:\n"
            "    mark = tables.VERDICT_MARK.get(c['verdict'], c['verdict'])\n"
            "    display(Markdown(f\"**{mark}** — {c['claim']}\"))\n"
            "    details.append(tables.detail_frame(c))\n"
            "    display(HTML(tables.html(details[-1], left=['', 'value'])))\n"
            "if note := tables.legend(*details):\n"
            "    display(Markdown(f'*{note}.*'))"
        ),
        *(
            [
                md("## Tables"),
                code(
                    "from suite.study.checks import check_of\n\n"
                    "for title, frame in check_of(meta['check']).tables(rows):\n"
                    "    display(Markdown(f'### {title}'))\n"
                    "    display(HTML(tables.html(frame, left=[frame.columns[0]])))"
                ),
            ]
            if _has_tables(spec.check)
            else []
        ),
        md("## The configuration"),
        code(
            f"shared, varying = tables.config_frames(rows, {list(REPORT_COLUMNS)!r})\n"
            "display(Markdown('Shared by every cell:'))\n"
            "display(HTML(tables.html(shared, left=['setting', 'value'])))\n"
            "if len(varying.columns):\n"
            "    display(Markdown('Varying between cells:'))\n"
            "    display(HTML(tables.html(varying, left=list(varying.columns))))\n"
            "if note := tables.legend(shared, varying, missing=tables.UNSET_NOTE):\n"
            "    display(Markdown(f'*{note}.*'))\n"
            "display(Markdown(f\"*Note: {meta.get('lengthscale_note', '—')}.*\"))"
        ),
        md("## Provenance"),
        code("display(HTML(tables.html(tables.provenance_frame(meta), left=['', 'value'])))"),
    ]
    return nbformat.v4.new_notebook(
        cells=cells,
        metadata={
            "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}
        },
    )


def kernel_config() -> Config:
    """The kernel manager's settings: CurveZMQ transport encryption where this jupyter_client can
    provision it (``transport_encryption``, jupyter_client ≥ 8.10) and libzmq has Curve; "auto"
    applies it only to a kernelspec that declares support (ipykernel's does). The kernel then
    talks over encrypted TCP and has no "running over TCP without encryption" warning to print;
    with an older client the kernel runs as before (and warns, if it is a kernel that does)."""
    import zmq
    from jupyter_client import KernelManager

    if "transport_encryption" in KernelManager.class_trait_names() and zmq.has("curve"):
        return Config({"KernelManager": {"transport_encryption": "auto"}})
    return Config()


def execute_notebook(nb: nbformat.NotebookNode, folder: Path, timeout: int = 600) -> None:
    """Execute a report notebook in its own folder (where its relative results path starts)."""
    NotebookClient(
        nb,
        timeout=timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(folder)}},
        config=kernel_config(),
    ).execute()


def export_html(nb: nbformat.NotebookNode) -> str:
    """The executed notebook as HTML for a reader: outputs only, no code and no In/Out prompts
    (the code stays in the ``.ipynb``, which reruns as it is)."""
    exporter = HTMLExporter(
        exclude_input=True, exclude_input_prompt=True, exclude_output_prompt=True
    )
    html, _ = exporter.from_notebook_node(nb)
    return html


def build_report(
    spec: StudySpec, results: Path, reports: Path, timeout: int = 600
) -> tuple[Path, Path]:
    """Write and execute ``reports/NAME.ipynb`` and export ``reports/NAME.html``."""
    reports.mkdir(parents=True, exist_ok=True)
    nb = _notebook(spec, results, reports)
    execute_notebook(nb, reports, timeout)
    html = export_html(nb)
    ipynb_path, html_path = reports / f"{spec.name}.ipynb", reports / f"{spec.name}.html"
    write_text_atomic(ipynb_path, nbformat.writes(nb))
    write_text_atomic(html_path, html)
    return ipynb_path, html_path
