"""What a sweep writes: per-trial and per-cell tables, one JSON per cell, heat maps of the mechanism's
effect over each pair of axes, ``sweep.json`` (``complete: true``) and the Markdown summary, which
says where the paper's number lies among the cells and where the mechanism stops mattering.
"""

from __future__ import annotations

from dataclasses import asdict
from itertools import combinations, pairwise
from typing import Any

import numpy as np

from .output import SOFT_ARM_MODELS, Plot, Report, Table, markdown_table
from .sweep import METRIC_OF, SUMMARY_FILE, SWEEP_FILE, SweepResult
from .sweep_studies import Axis, Study, bin_index

#: A cell reproduces the paper when its effect is within this fraction of the paper's effect.
PAPER_BAND = 0.5


def _display(axis: Axis, value: float) -> str:
    return f"{value * axis.scale:.3g}"


def _axis_values(result: SweepResult) -> np.ndarray:
    """(n_cells, n_axes) SI values of the study's axes."""
    return np.array([[v for _, v in c.settings] for c in result.cells])


def _levels(result: SweepResult, j: int) -> tuple[np.ndarray, list[str]]:
    """Each cell's heat-map index on axis ``j`` and the labels of the indices."""
    cfg, axis = result.config, result.config.spec().axes[j]
    grid = cfg.design == "grid"
    idx = bin_index(axis, _axis_values(result)[:, j], grid, cfg.bins)
    if grid:
        return idx, [_display(axis, v) for v in axis.levels]
    edges = axis.from_unit(np.linspace(0.0, 1.0, cfg.bins + 1))
    return idx, [f"{_display(axis, a)}–{_display(axis, b)}" for a, b in pairwise(edges)]


def _bin_stats(result: SweepResult, i: int, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str], list[str]]:
    """Per (axis i, axis j) bin: the mean and the largest effect over the other axes' settled cells
    (NaN: none settled), the number of unsettled cells, and the bins' labels."""
    eff = result.effects()
    (ri, li), (rj, lj) = _levels(result, i), _levels(result, j)
    mean, top, lost = (np.full((len(li), len(lj)), np.nan) for _ in range(3))
    for a in range(len(li)):
        for b in range(len(lj)):
            here = (ri == a) & (rj == b)
            sel = here & np.isfinite(eff)  # unsettled cells have no effect
            lost[a, b] = int((here & ~np.isfinite(eff)).sum())
            if sel.any():
                mean[a, b], top[a, b] = float(np.mean(eff[sel])), float(np.max(eff[sel]))
    return mean, top, lost, li, lj


def _heatmap(result: SweepResult, i: int, j: int, plt: Any) -> Any:
    """Mean effect per (axis i, axis j) bin over the other axes (and the largest, when other axes
    exist), the bins that reach the paper's band outlined, the packaged plant marked, the paper's
    effect on the colour bar."""
    spec = result.config.spec()
    M, top, lost, li, lj = _bin_stats(result, i, j)
    others = len(spec.axes) > 2
    fig, ax = plt.subplots(figsize=(6.6, 5.6))
    finite = M[np.isfinite(M)]
    vmax = max(float(np.nanmax(top)) if np.isfinite(top).any() else 0.0, spec.negligible)
    im = ax.imshow(M, origin="lower", cmap="viridis", aspect="auto", vmin=min(0.0, *finite) if finite.size else 0.0,
                   vmax=vmax)
    for a in range(len(li)):
        for b in range(len(lj)):
            if np.isfinite(M[a, b]):
                light = im.norm(M[a, b]) > 0.6  # dark text on the bright end of the colour map
                text = f"{M[a, b]:.3g}" + (f"\nmax {top[a, b]:.3g}" if others else "")
                if lost[a, b]:
                    text += f"\n{int(lost[a, b])} unsettled"
                ax.text(b, a, text, ha="center", va="center", color="k" if light else "w", fontsize=7.5)
                if abs(top[a, b] - spec.paper_effect) <= PAPER_BAND * abs(spec.paper_effect) \
                        or top[a, b] >= spec.paper_effect:
                    ax.add_patch(plt.Rectangle((b - 0.45, a - 0.45), 0.9, 0.9, fill=False, edgecolor="w",
                                               linestyle="--", linewidth=1.5))
            elif lost[a, b]:
                ax.text(b, a, "unsettled", ha="center", va="center", color="0.4", fontsize=7.5)
    grid = result.config.design == "grid"
    ni, nj = (int(bin_index(spec.axes[k], np.array([spec.axes[k].nominal]), grid, result.config.bins)[0])
              for k in (i, j))
    own = ax.add_patch(plt.Rectangle((nj - 0.5, ni - 0.5), 1.0, 1.0, fill=False, edgecolor="r", linewidth=2.5))
    near = plt.Rectangle((0, 0), 1, 1, facecolor="0.55", edgecolor="w", linestyle="--", linewidth=1.5)
    ax.legend([own, near], ["packaged plant", f"a cell within ±{PAPER_BAND:.0%} of the paper (or above)"],
              loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=7, frameon=False)
    ax.set_xticks(range(len(lj)), lj, rotation=30)
    ax.set_yticks(range(len(li)), li)
    ax.set_xlabel(f"{spec.axes[j].name} [{spec.axes[j].unit}]")
    ax.set_ylabel(f"{spec.axes[i].name} [{spec.axes[i].unit}]")
    shown = spec.paper_effect <= vmax
    paper = f"paper {spec.paper_effect:.3g}" + (": red line" if shown else ", above the scale")
    bar = fig.colorbar(im, ax=ax, label=f"{spec.metric}: {spec.ablated} − full [{spec.unit}] ({paper})")
    if shown:
        bar.ax.axhline(spec.paper_effect, color="r", linewidth=2)
    over = "\nmean (max) over the other axes' cells per bin" if others else ""
    ax.set_title(f"{spec.title}{over}", fontsize=8.5)
    fig.tight_layout()
    return fig


def _cell_row(result: SweepResult, k: int) -> list[Any]:
    spec, cell = result.config.spec(), result.cells[k]
    s = result.cell_summary(cell.index)
    values = [f"{s[p][spec.metric]:.3f}" for p in spec.presets] + [f"{s['effect']:.3f}"]
    return ([cell.index] + [_display(a, v) for a, (_, v) in zip(spec.axes, cell.settings)]
            + (["unsettled"] * len(values) if "unsettled" in s else values))


def _paper_region(result: SweepResult, spec: Study) -> list[str]:
    eff = result.effects()
    if not np.isfinite(eff).any():
        return ["No cell settled at the initial pose, so no cell has an effect."]
    band = np.abs(eff - spec.paper_effect) <= PAPER_BAND * abs(spec.paper_effect)
    top = int(np.nanargmax(eff))
    lines = [(f"The paper's effect is {spec.paper_effect:.3g} {spec.unit} ({spec.metric} of {spec.ablated} − full, "
             f"Table II); ours ranges {np.nanmin(eff):.3g} … {np.nanmax(eff):.3g} {spec.unit} over the settled cells. "
             f"The largest, {eff[top]:.3g} {spec.unit} ({eff[top] / spec.paper_effect:.0%} of the paper's), is at "
             f"{_where(result, top)}; target by target there: {_per_target(result, top)} {spec.unit}.")]
    if band.any():
        lines.append(f"Cells within ±{PAPER_BAND:.0%} of it ({int(band.sum())} of {int(np.isfinite(eff).sum())}): "
                     + ", ".join(_where(result, k) for k in np.flatnonzero(band)) + ".")
        lines += _common_ranges(result, band, "Each of them has")
    else:
        side = "above every cell" if spec.paper_effect > np.nanmax(eff) else "below every cell" \
            if spec.paper_effect < np.nanmin(eff) else "between cells but near none"
        lines.append(f"No cell is within ±{PAPER_BAND:.0%} of it: the paper's number lies {side} of the mapped region.")
    return lines


def _common_ranges(result: SweepResult, sel: np.ndarray, intro: str) -> list[str]:
    """Per axis, the levels (or bins) the selected cells take, where they do not take every one."""
    spec = result.config.spec()
    settled = np.isfinite(result.effects())
    lines = []
    for j, axis in enumerate(spec.axes):
        idx, labels = _levels(result, j)
        taken = sorted(set(idx[sel].tolist()))
        have = sorted(set(idx[settled].tolist()))  # levels with any settled cell
        if len(taken) < len(have):
            lines.append(f"- {intro} {axis.name} [{axis.unit}] at {', '.join(labels[b] for b in taken)} "
                         f"(of the settled {', '.join(labels[b] for b in have)}).")
    return lines


def _per_target(result: SweepResult, k: int) -> str:
    """The effect of cell ``k`` target by target (the trial metric, ablated − full)."""
    spec = result.config.spec()
    key = METRIC_OF[spec.metric]
    by = {p: {tr["target"]: float(tr["metrics"][key]) for tr in result.cell_trials(result.cells[k].index, p)}
          for p in spec.presets}
    diffs = [by[spec.ablated][t] - by["full"][t] for t in sorted(by["full"])]
    return ", ".join(f"{d:.3g}" for d in diffs)


def _where(result: SweepResult, k: int) -> str:
    spec = result.config.spec()
    return "(" + ", ".join(f"{a.name} {_display(a, v)} {a.unit}" for a, (_, v) in zip(spec.axes, result.cells[k].settings)) + ")"


def _stops_mattering(result: SweepResult, spec: Study) -> list[str]:
    eff = result.effects()
    settled = np.isfinite(eff)
    small = eff < spec.negligible
    lines = [(f"The mechanism stops mattering where its effect is below {spec.negligible:.3g} {spec.unit}: "
             f"{int(small.sum())} of {int(settled.sum())} settled cells.")]
    matters = settled & ~small
    if matters.any():
        lines += _common_ranges(result, matters, "Every cell where it matters has")
    levels = [_levels(result, j) for j in range(len(spec.axes))]
    quiet_level: list[set[int]] = []
    for axis, (idx, labels) in zip(spec.axes, levels):
        quiet = {b for b in range(len(labels)) if (settled & (idx == b)).any() and small[settled & (idx == b)].all()}
        quiet_level.append(quiet)
        if quiet:
            lines.append(f"- {axis.name} [{axis.unit}] at {', '.join(labels[b] for b in sorted(quiet))}: "
                         "below it in every cell.")
    for i, j in combinations(range(len(spec.axes)), 2):
        (ri, li), (rj, lj) = levels[i], levels[j]
        pairs = [f"({li[a]}, {lj[b]})" for a in range(len(li)) for b in range(len(lj))
                 if a not in quiet_level[i] and b not in quiet_level[j]
                 and (sel := settled & (ri == a) & (rj == b)).any() and small[sel].all()]
        if pairs:
            lines.append(f"- ({spec.axes[i].name}, {spec.axes[j].name}) at {', '.join(pairs)}: below it in every cell.")
    lines += ["", "Mean effect per level over the settled cells (the heat maps' margins):", ""]
    for axis, (idx, labels) in zip(spec.axes, levels):
        means = [f"{labels[b]}: {np.mean(eff[settled & (idx == b)]):.3g}" for b in range(len(labels))
                 if (settled & (idx == b)).any()]
        lines.append(f"- {axis.name} [{axis.unit}]: {'; '.join(means)} {spec.unit}")
    return lines


def summary_markdown(result: SweepResult) -> str:
    """The sweep's summary: settings, the cell table, the paper's region, where the mechanism stops mattering."""
    cfg, spec = result.config, result.config.spec()
    header = (["cell"] + [f"{a.name} [{a.unit}]" for a in spec.axes]
              + [f"{p} {spec.metric}" for p in spec.presets] + [f"effect [{spec.unit}]"])
    nominal = ", ".join(f"{a.name} {_display(a, a.nominal)} {a.unit}" for a in spec.axes)
    return "\n".join([
        f"# Sweep: {spec.title}", "",
        (f"{len(result.cells)} cells ({cfg.design}) × {cfg.n_targets} targets × {len(spec.presets)} presets on the "
        f"'{cfg.plant}' plant; {cfg.regulation_s:g} s regulation, {cfg.return_s:g} s return, seed {cfg.seed}. "
        f"The packaged plant: {nominal}."), "",
        *markdown_table(header, (_cell_row(result, k) for k in range(len(result.cells)))), "",
        "## Where the paper's numbers lie", "", *_paper_region(result, spec), "",
        "## Where the mechanism stops mattering", "", *_stops_mattering(result, spec), "",
        *_unsettled(result)])


def _unsettled(result: SweepResult) -> list[str]:
    lines = [f"- cell {c.index} {_where(result, k)}: {result.unsettled(c.index)}"
             for k, c in enumerate(result.cells) if result.unsettled(c.index)]
    intro = "No trials in these cells (the plant cannot hold the initial pose):"
    return ["## Cells outside the plant's range", "", intro, "", *lines, ""] if lines else []


def _cell_document(result: SweepResult, k: int) -> dict[str, Any]:
    cell = result.cells[k]
    init = result.initial[k]
    state = ({"unsettled": init.reason} if result.unsettled(cell.index)
             else {"error_mm": init.error_mm, "error_deg": init.error_deg})
    return {"cell": cell.index, "settings": dict(cell.settings), "summary": result.cell_summary(cell.index),
            "initial_state": state,
            "trials": [tr for tr in result.trials if tr["cell"] == cell.index]}


def sweep_report(result: SweepResult) -> Report:
    """trials.csv, cells.csv, cell_<i>.json, heatmap_<a>_<b>.png, sweep.json and sweep.md."""
    cfg, spec = result.config, result.config.spec()
    keys = list(result.trials[0]["metrics"])
    trials = Table(["cell", "preset", "target"] + keys,
                   [[tr["cell"], tr["preset"], tr["target"]] + [tr["metrics"][k] for k in keys] for tr in result.trials])
    cells = Table(["cell"] + [a.key for a in spec.axes] + [f"{p}_{spec.metric}" for p in spec.presets] + ["effect"],
                  [[c.index] + [v for _, v in c.settings] + [result.cell_summary(c.index)[p][spec.metric]
                   for p in spec.presets] + [result.cell_summary(c.index)["effect"]] for c in result.cells])
    docs = {f"cell_{c.index:03d}.json": _cell_document(result, k) for k, c in enumerate(result.cells)}
    docs[SWEEP_FILE] = {"complete": True, "study": spec.name, "config": asdict(cfg), "metric": spec.metric,
                        "paper_effect": spec.paper_effect, "effects": result.effects(),
                        "cells": [{"cell": c.index, "settings": dict(c.settings), **result.cell_summary(c.index)}
                                  for c in result.cells]}
    figures = {f"heatmap_{spec.axes[i].name}_{spec.axes[j].name}.png":
               Plot(lambda plt, i=i, j=j: _heatmap(result, i, j, plt)) for i, j in combinations(range(len(spec.axes)), 2)}
    return Report(tables={"trials.csv": trials, "cells.csv": cells}, documents=docs,
                  markdown={SUMMARY_FILE: summary_markdown(result)}, figures=figures, provenance=SOFT_ARM_MODELS)
