"""A campaign's report page: `report.md` and `report.html` in the campaign folder, with
its figures in `figures/`.

The page gives the summary (successes, the Wilson interval, each failure with its cause
and the one line that reproduces it), the scenario's expectations and how many trials
failed each, the plots of the metrics the scenario judges (with their bounds), a
p5/p50/p95 table of every numeric metric, the success rate against each drawn value,
and the histograms of the other metrics. Every axis says its unit, read from the key's
suffix (the project's naming rule: `_m`, `_mps`, `_rad`, ...).
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from wheelleg.eval.campaign.stats import numeric, wilson_interval
from wheelleg.scenarios.schema import Expectation, Scenario

FIGURES = "figures"
"""The report's figure folder, beside the page."""

UNIT_SUFFIXES = (
    ("_mps2", "m/s²"), ("_radps", "rad/s"), ("_mps", "m/s"), ("_rad", "rad"),
    ("_deg", "deg"), ("_ms", "ms"), ("_us", "µs"), ("_ns", "N s"), ("_nm", "N m"),
    ("_n", "N"), ("_kg", "kg"), ("_hz", "Hz"), ("_s", "s"), ("_m", "m"), ("_scale", "-"),
    ("_contacts", "count"), ("_count", "count"))
"""Key suffix -> unit, first match wins."""
STAT_SUFFIXES = ("_p50", "_p99", "_max")
"""Suffixes of a statistic of a quantity (control_cycle_us_p99): the unit is before."""


def unit(key: str) -> str | None:
    """The unit of a metric or drawn key from its suffix; None when it has none."""
    for stat in STAT_SUFFIXES:
        key = key.removesuffix(stat)
    key = key.lower()  # max_push_recovered_Ns
    return next((u for suffix, u in UNIT_SUFFIXES if key.endswith(suffix)), None)


def label(key: str) -> str:
    """An axis label: the key and its unit."""
    u = unit(key)
    return f"{key} [{u}]" if u else key


def _fmt(value: Any) -> str:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    return f"{value:.4g}"


# --- the page, as Markdown and as HTML -----------------------------------------------


@dataclass
class Page:
    """A page of headings, paragraphs, tables, code and figures, written out as
    Markdown and as HTML."""

    blocks: list[tuple[str, Any]] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("heading", (level, text)))

    def text(self, text: str) -> None:
        self.blocks.append(("text", text))

    def table(self, header: list[str], rows: list[list[str]]) -> None:
        self.blocks.append(("table", (header, rows)))

    def code(self, text: str, language: str = "") -> None:
        self.blocks.append(("code", (language, text)))

    def figures(self, paths: list[str]) -> None:
        if paths:
            self.blocks.append(("figures", paths))

    def markdown(self) -> str:
        out = []
        for kind, data in self.blocks:
            if kind == "heading":
                out.append(f"{'#' * data[0]} {data[1]}")
            elif kind == "text":
                out.append(data)
            elif kind == "table":
                header, rows = data

                def cells(row: list[str]) -> str:
                    return "| " + " | ".join(c.replace("|", "\\|") for c in row) + " |"

                out.append("\n".join([cells(header), cells(["---"] * len(header)),
                                      *map(cells, rows)]))
            elif kind == "code":
                out.append(f"```{data[0]}\n{data[1].rstrip()}\n```")
            else:
                out.append("\n".join(f"![{Path(p).stem}]({p})" for p in data))
        return "\n\n".join(out) + "\n"

    def html(self, title: str) -> str:
        e = html.escape
        out = [f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{e(title)}</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;}"
               "table{border-collapse:collapse;}td,th{border:1px solid #ccc;padding:2px 6px;"
               "text-align:left;}img{width:480px;margin:4px;}code,pre{background:#f4f4f4;}"
               "</style></head><body>"]
        for kind, data in self.blocks:
            if kind == "heading":
                out.append(f"<h{data[0]}>{e(data[1])}</h{data[0]}>")
            elif kind == "text":
                out.append(f"<p>{e(data)}</p>")
            elif kind == "table":
                header, rows = data
                out.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in header)
                           + "</tr>" + "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r)
                                               + "</tr>" for r in rows) + "</table>")
            elif kind == "code":
                out.append(f"<pre>{e(data[1])}</pre>")
            else:
                out.append("<div>" + "".join(f"<a href='{e(p)}'><img src='{e(p)}' "
                                             f"alt='{e(Path(p).stem)}'></a>" for p in data)
                           + "</div>")
        out.append("</body></html>")
        return "\n".join(out) + "\n"


# --- figures ---------------------------------------------------------------------------


def _bounds(expectations: list[Expectation]) -> list[float]:
    return [b for e in expectations for b in (e.min, e.max, e.equals)
            if isinstance(b, int | float) and not isinstance(b, bool)]


def _histogram(plt: Any, key: str, values: np.ndarray, judged: list[Expectation],
               path: Path) -> None:
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.hist(values, bins=min(30, max(5, values.size // 4)))
    for k, bound in enumerate(_bounds(judged)):
        ax.axvline(bound, color="C3", ls="--", label="bound" if k == 0 else None)
    if judged:
        ax.legend(loc="best")
    ax.set_xlabel(label(key))
    ax.set_ylabel("trials")
    ax.yaxis.get_major_locator().set_params(integer=True)  # counts: no 2.5 trials
    bound_text = ", ".join(e.bound for e in judged)
    ax.set_title(f"{key} over {values.size} trials" + (f" (judged {bound_text})"
                                                       if judged else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _success_against(plt: Any, key: str, x: np.ndarray, success: np.ndarray,
                     path: Path) -> bool:
    """Success against a drawn value: every trial at 0 or 1, and the success rate with
    its Wilson 95 % interval in equal-count bins. False (no figure) when the value does
    not vary."""
    if np.unique(x[np.isfinite(x)]).size < 2:
        return False
    # Equal-count bins, so each success rate rests on about as many trials.
    edges = np.unique(np.quantile(x, np.linspace(0, 1, min(8, len(x) // 3 + 1) + 1)))
    which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    jitter = np.random.default_rng(0).uniform(-0.03, 0.03, len(x))
    ax.plot(x, success + jitter, ".", alpha=0.3, color="grey", label="trials")
    for b in range(len(edges) - 1):
        sel = which == b
        if sel.any():
            k, m = int(success[sel].sum()), int(sel.sum())
            lo, hi = wilson_interval(k, m)
            mid = 0.5 * (edges[b] + edges[b + 1])
            ax.errorbar(mid, k / m, yerr=[[k / m - lo], [hi - k / m]], fmt="o",
                        color="C0", capsize=3)
    ax.set_xlabel(label(key))
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.set_ylim(-0.1, 1.1)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def write_figures(rows: list[dict[str, Any]], draw_keys: list[str], metric_keys: list[str],
                  expectations: list[Expectation], out: Path) -> dict[str, list[str]]:
    """The figures into `out`: a histogram of each numeric metric (the judged ones with
    their bounds), success against each drawn value. Their names relative to the page,
    by section: `judged`, `drawn`, `other`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    sections: dict[str, list[str]] = {"judged": [], "drawn": [], "other": []}
    for key in metric_keys:
        values = numeric([r.get(key) for r in rows])
        if not values.size:
            continue
        judged = [e for e in expectations if e.metric == key]
        _histogram(plt, key, values, judged, out / f"hist_{key}.png")
        sections["judged" if judged else "other"].append(f"{out.name}/hist_{key}.png")
    success = np.array([bool(r["success"]) for r in rows])
    for key in draw_keys:
        x = np.array([r.get(key, np.nan) for r in rows], dtype=float)
        if _success_against(plt, key, x, success, out / f"success_vs_{key}.png"):
            sections["drawn"].append(f"{out.name}/success_vs_{key}.png")
    return sections


# --- the report ------------------------------------------------------------------------


def _cause(row: dict[str, Any], expectations: list[Expectation]) -> str:
    """Why a trial failed: its error, or each failed expectation with its value."""
    if row.get("error"):
        return str(row["error"])
    failed = [e for e in expectations if e.name in
              (row.get("failed_expectations") or "").split(", ")]
    if failed:
        return "; ".join(f"{e.name}: {e.metric} = {_fmt(row.get(e.metric))} "
                         f"(expected {e.bound})" for e in failed)
    return "incomplete" if not row.get("completed") else "unknown"


def write_report(out_dir: Path, scenario: Scenario, rows: list[dict[str, Any]],
                 summary: dict[str, Any], draw_keys: list[str],
                 max_failures: int = 100) -> Path:
    """Writes `report.md` and `report.html` (and their `figures/`) into the campaign
    folder `out_dir`; returns the HTML page's path. At most `max_failures` failures
    are listed on the page (summary.json has them all)."""
    expectations = list(scenario.expectations)
    sections = write_figures(rows, draw_keys, list(summary["metrics"]), expectations,
                             out_dir / FIGURES)
    s = summary
    n, ok = s["trials_run"], s["success"]["count"]
    lo, hi = s["success"]["wilson95"]
    title = f"Campaign: {scenario.name}, {n} trials"
    page = Page()
    page.heading(title, 1)
    workers = s["workers"]
    page.text(f"{scenario.description}. Campaign seed {s['campaign_seed']}, backend "
              f"{s['backend']} ({workers or 'all the cluster'}"
              f" worker{'' if workers == 1 else 's'}), "
              f"{s['wall_time_s'] / 60:.1f} min ({s['trials_per_min']:.1f} trials/min)."
              + (" Stopped by Ctrl-C before every trial ran." if s["interrupted"] else ""))
    page.heading("Summary")
    rate = f"{100 * ok / n:.1f} %" if n else "-"
    page.table(["", ""], [
        ["trials run", f"{n} of {s['trials']}"],
        ["succeeded", f"{ok} ({rate})"],
        ["Wilson 95 % interval", f"{100 * lo:.1f}-{100 * hi:.1f} %"],
        ["completed", str(s["completed"])],
        ["fell", str(s["fell"])],
    ])
    if expectations:
        page.heading("Expectations")
        page.table(["expectation", "metric", "bound", "trials failing it"], [
            [e.name, e.metric, e.bound,
             str(sum(e.name in (r.get("failed_expectations") or "").split(", ")
                     for r in rows))] for e in expectations])
    failures = s["failures"]
    page.heading(f"Failures ({len(failures)})")
    if failures:
        by_trial = {r["trial"]: r for r in rows}
        page.table(["trial", "seed", "cause", "reproduce"], [
            [str(f["trial"]), str(f["seed"]), _cause(by_trial[f["trial"]], expectations),
             f["reproduce"]] for f in failures[:max_failures]])
        if len(failures) > max_failures:
            page.text(f"... and {len(failures) - max_failures} more in summary.json.")
    else:
        page.text("None.")
    page.heading("Judged metrics")
    page.text("Histograms over the trials of the metrics the scenario's expectations "
              "bound, the bounds dashed.")
    page.figures(sections["judged"])
    page.heading("Metrics over the trials")
    page.table(["metric", "unit", "p5", "p50", "p95", "trials"], [
        [key, unit(key) or "", _fmt(m["p5"]), _fmt(m["p50"]), _fmt(m["p95"]), str(m["n"])]
        for key, m in s["metrics"].items()])
    page.heading("Success against each drawn value")
    page.text("Each trial at 0 (failed) or 1 (succeeded), and the success rate with its "
              "Wilson 95 % interval in bins of about equal counts.")
    page.figures(sections["drawn"])
    page.heading("Other metrics")
    page.figures(sections["other"])
    page.heading("Randomization spec")
    page.code(yaml.safe_dump(s["spec"], sort_keys=False, default_flow_style=None), "yaml")
    (out_dir / "report.md").write_text(page.markdown(), encoding="utf-8")
    path = out_dir / "report.html"
    path.write_text(page.html(title), encoding="utf-8")
    return path
