"""Reports: an executed notebook per study (figures, the table behind them, the config and the
paper's claim tested by the numbers), with its HTML beside it."""

from __future__ import annotations

import json
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbconvert import HTMLExporter

from suite.io import write_text_atomic
from suite.study.spec import StudySpec


def _notebook(spec: StudySpec, results: Path) -> nbformat.NotebookNode:
    md, code = nbformat.v4.new_markdown_cell, nbformat.v4.new_code_cell
    meta = json.loads((results / "meta.json").read_text())
    cells = [
        md(
            f"# Study `{spec.name}`{f' — the paper’s {spec.figure}' if spec.figure else ''}\n\n"
            f"**Claim tested:** {spec.claim}\n\n"
            f"Made by `python -m suite.study {spec.name}{' --quick' if meta['scale'] == 'quick' else ''}` "
            f"({meta['scale']} scale, {meta['cells']} cells, executor `{meta['executor']}`). "
            "Objectives are in nats: F(V_T) − F(V_0), recomputed from the visited set."
        ),
        code(
            "import json\nfrom pathlib import Path\n\nimport pandas as pd\nfrom IPython.display import Image, Markdown, display\n\n"
            "from suite.study.claims import check_claim\n\n"
            f"results = Path({str(results.resolve())!r})\n"
            "rows = pd.read_csv(results / 'rows.csv')\nmeta = json.loads((results / 'meta.json').read_text())\n"
            "print(f\"{len(rows)} rows, {meta['cells']} cells, {meta['cell_wall_seconds_total']:.0f} s of cell time\")"
        ),
        md("## The figure"),
        code("for png in sorted(results.glob('*.png')):\n    display(Image(filename=str(png)))"),
        md("## The claim, tested"),
        code(
            f"verdict, table = check_claim({spec.name!r}, rows)\ndisplay(Markdown(verdict))\ntable"
        ),
        md("## The configuration"),
        code(
            "config_columns = ['height', 'width', 'n_robots', 'budget', 'budget_pct', 'budget_moves', 'lengthscale',\n"
            "                  'variance', 'nugget', 'reward', 'starts', 'start_seed', 'obs_mode', 'patch_radius']\n"
            "rows[[c for c in config_columns if c in rows]].drop_duplicates().reset_index(drop=True)"
        ),
        code(
            "{k: meta[k] for k in ('scale', 'seeds', 'versions', 'git_commit', 'hardware', 'lengthscale_note')}"
        ),
    ]
    return nbformat.v4.new_notebook(
        cells=cells,
        metadata={
            "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}
        },
    )


def build_report(
    spec: StudySpec, results: Path, reports: Path, timeout: int = 600
) -> tuple[Path, Path]:
    """Write and execute ``reports/NAME.ipynb`` and export ``reports/NAME.html``."""
    reports.mkdir(parents=True, exist_ok=True)
    nb = _notebook(spec, results)
    NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(results)}}
    ).execute()
    html, _ = HTMLExporter().from_notebook_node(nb)
    ipynb_path, html_path = reports / f"{spec.name}.ipynb", reports / f"{spec.name}.html"
    write_text_atomic(ipynb_path, nbformat.writes(nb))
    write_text_atomic(html_path, html)
    return ipynb_path, html_path
