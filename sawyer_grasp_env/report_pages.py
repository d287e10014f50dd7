"""The report's pages: ``report.md``, ``report.html`` (images inline) and its plots."""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np

from analytic_planner.progress import counted
from analytic_planner.stats import wilson
from sawyer_grasp_env.report import (
    METRICS,
    SCORE_OF,
    GraspRow,
    Report,
    metric_prediction,
    sim_to_real,
    summary_text,
)

COLUMNS = (
    "object",
    "source",
    "#",
    "gravity N",
    "Ferrari-Canny",
    "robust FC",
    "lift (95% CI)",
    "place (95% CI)",
    "real",
    "failures",
)


def table_rows(report: Report) -> list[list[str]]:
    """The per-grasp table as text cells (:data:`COLUMNS`)."""
    out = []
    for r in report.rows:
        grav = r.scores.get("gravity_resistance")
        cells = [
            r.object,
            r.source.replace("_", " "),
            str(r.rank),
            "inf" if grav is None or not math.isfinite(float(grav)) else f"{float(grav):.2f}",
            f"{float(r.scores['ferrari_canny']):.4f}",
            f"{float(r.scores['robust_force_closure']):.2f}",
            _rate(r.lifts, r.trials),
            _rate(r.places, r.trials) if report.config.place else "-",
            "-" if r.real_success is None else f"{r.real_success:.2f}",
            ", ".join(f"{k} {v}" for k, v in sorted(r.failures.items())) or "-",
        ]
        out.append(cells)
    return out


def _rate(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{k / n:.2f} ({lo:.2f}-{hi:.2f})"


def plot_success(report: Report, path: Path) -> None:
    """Bar chart: lift (and place) success by metric and object, with 95% Wilson intervals."""
    plt = _pyplot()
    objects = sorted({r.object for r in report.rows})
    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    width = 0.8 / max(1, len(METRICS))
    for j, metric in enumerate(METRICS):
        rates, errs = [], []
        for obj in objects:
            mine = [r for r in report.rows if r.object == obj and r.source == metric]
            k, n = sum(r.lifts for r in mine), sum(r.trials for r in mine)
            lo, hi = wilson(k, n) if n else (0.0, 0.0)
            rate = k / n if n else 0.0
            rates.append(rate)
            errs.append((rate - lo, hi - rate))
        x = np.arange(len(objects)) + (j - (len(METRICS) - 1) / 2) * width
        ax.bar(x, rates, width, yerr=np.array(errs).T, capsize=3, label=metric.replace("_", " "))
    ax.set_xticks(np.arange(len(objects)), objects)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("simulated lift success")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def plot_scores(report: Report, path: Path) -> None:
    """One scatter per metric: its score against each planned grasp's simulated lift success,
    with the rank correlation and ROC AUC printed on the panel."""
    plt = _pyplot()
    pred = metric_prediction(report.rows)
    planned = [r for r in report.rows if r.source in METRICS]
    fig, axes = plt.subplots(1, len(METRICS), figsize=(11, 3.4))
    for ax, metric in zip(axes, METRICS, strict=True):
        key, _ = SCORE_OF[metric]
        xs = [float(r.scores.get(key) or np.nan) for r in planned]
        ax.scatter(xs, [r.lift_rate for r in planned], s=18)
        p = pred[metric]
        ax.set_title(
            f"{metric.replace('_', ' ')}\nSpearman {p['spearman']:.2f}, AUC {p['auc']:.2f}",
            fontsize=9,
        )
        ax.set_xlabel(key.replace("_", " "), fontsize=8)
        ax.ticklabel_format(axis="x", useOffset=False)
        ax.set_ylim(-0.05, 1.05)
    axes[0].set_ylabel("simulated lift success")
    fig.tight_layout()
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def markdown(report: Report, plots: dict[str, str]) -> str:
    """The report as Markdown (image paths relative to the report's folder)."""
    cfg = report.config
    lines = [
        "# Grasp experiment report",
        "",
        f"Objects: {', '.join(cfg.objects)}; {cfg.grasps_per_metric} grasps per metric; "
        f"{counted(cfg.trials, 'simulated trial')} per grasp with {1000 * cfg.pose_noise:.0f} mm / "
        f"{cfg.yaw_noise_deg:g} degree calibration noise; seed {cfg.seed}.",
        "",
        "## Summary",
        "",
        summary_text(report.rows),
        "",
        "## Every grasp",
        "",
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    lines += ["| " + " | ".join(row) + " |" for row in table_rows(report)]
    lines += ["", "## Plots", ""]
    lines += [f"![{name}]({src})" for name, src in plots.items()]
    real = sim_to_real(report.rows)
    if real:
        lines += ["", "## Simulated against real outcomes (course data)", ""]
        lines += [
            f"- Spearman of real success with {k.replace('_', ' ')}: {v:.2f}"
            for k, v in real.items()
        ]
    lines += ["", "## Grasps", ""]
    for name, src in report.pictures.items():
        lines += [f"### {name}", "", f"![{name}]({src})", ""]
    lines += ["## First simulated attempt of each grasp", ""]
    lines += [f"![{_label(r)}]({r.frames})" for r in report.rows if r.frames]
    return "\n".join(lines) + "\n"


def _label(r: GraspRow) -> str:
    return f"{r.object} {r.source} grasp {r.rank}"


def html_page(report: Report, plots: dict[str, str]) -> str:
    """The report as one HTML page that opens in a browser with its images inline."""
    esc = html.escape
    head = "".join(f"<th>{esc(c)}</th>" for c in COLUMNS)
    body = "".join(
        "<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>" for row in table_rows(report)
    )
    images = "".join(
        f'<figure><img src="{esc(s)}" alt="{esc(n)}"></figure>' for n, s in plots.items()
    )
    pictures = "".join(
        f'<h3>{esc(n)}</h3><img src="{esc(s)}" alt="{esc(n)}">' for n, s in report.pictures.items()
    )
    frames = "".join(
        f'<img src="{esc(r.frames)}" alt="{esc(_label(r))}">' for r in report.rows if r.frames
    )
    real = sim_to_real(report.rows)
    real_html = ""
    if real:
        items = "".join(f"<li>{esc(k)}: {v:.2f}</li>" for k, v in real.items())
        real_html = f"<h2>Simulated against real outcomes</h2><ul>{items}</ul>"
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>Grasp experiment report</title>"
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px}"
        "img{max-width:100%}</style></head><body>"
        f"<h1>Grasp experiment report</h1><h2>Summary</h2><p>{esc(summary_text(report.rows))}</p>"
        f"<h2>Every grasp</h2><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
        f"<h2>Plots</h2>{images}{real_html}<h2>Grasps</h2>{pictures}"
        f"<h2>First simulated attempt of each grasp</h2>{frames}</body></html>\n"
    )


def write_report(report: Report, out: Path) -> Path:
    """Write the plots, ``report.md`` and ``report.html`` into ``out``; returns the Markdown."""
    from analytic_planner.outputs import atomic_outputs

    plots = {"success by metric": "success_by_metric.png", "scores against success": "scores.png"}
    with atomic_outputs() as files:
        plot_success(report, files.path(out / plots["success by metric"]))
        plot_scores(report, files.path(out / plots["scores against success"]))
        files.write_text(out / "report.md", markdown(report, plots))
        files.write_text(out / "report.html", html_page(report, plots))
    return out / "report.md"
