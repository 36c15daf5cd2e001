"""Sensitivity sweeps: one small sweep (2×2 grid, 1 target, 5 s regulation, no return) run in process,
rerun from its cache, interrupted and resumed on two Dask workers (bit-identical results), and
written through the command with its heat map and summary; the designs and the summary's reading."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np
import pytest

from qpsoft.errors import EquilibriumError, InputError
from qpsoft.experiments import sweep as sweep_mod
from qpsoft.experiments.cli_args import execute
from qpsoft.experiments.executor import map_chained
from qpsoft.experiments.sweep import (
    COMMAND,
    Cell,
    SettleTask,
    SweepConfig,
    SweepResult,
    Unsettled,
    load_sweep,
    run_sweep,
    settle_cell,
    sweep_cells,
)
from qpsoft.experiments.sweep_report import summary_markdown
from qpsoft.experiments.sweep_studies import BAR, STUDIES, Axis, Study, latin_hypercube
from qpsoft.experiments.trial_cache import TrialCache, canonical
from qpsoft.sim.hpn_params import load_plant_params, with_overrides
from qpsoft.sim.hpn_plant import PAYLOAD_BOUND

SMALL = Study(
    name="small", title="Progress mismatch, 2 × 2",
    axes=(Axis("pra_valve_flow", "plant.pra_rate_limit", (3.0 * BAR, 20.0 * BAR), True, "bar/s", 1 / BAR, 20.0 * BAR),
          Axis("arm_fill_rate", "plant.arm_rate_limit", (3.0 * BAR, 20.0 * BAR), True, "bar/s", 1 / BAR, 20.0 * BAR)),
    ablated="no_pbks", metric="overshoot_mm", paper_effect=211.51 - 8.06, negligible=10.0, unit="mm")


@pytest.fixture(scope="module")
def small_study():
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(STUDIES, "small", SMALL)
        yield SweepConfig.quick(study="small")


@pytest.fixture(scope="module")
def reference(small_study: SweepConfig, tmp_path_factory: pytest.TempPathFactory) -> tuple[SweepResult, Path]:
    """The sweep in process, every result stored in a fresh cache."""
    cache_dir = tmp_path_factory.mktemp("cache_ref")
    return run_sweep(small_study, workers=1, progress=False, cache=TrialCache(cache_dir)), cache_dir


def _same(a: SweepResult, b: SweepResult) -> bool:
    return canonical((a.cells, a.initial, a.trials)) == canonical((b.cells, b.initial, b.trials))


def _args(out: Path, cache: Path, workers: int = 1) -> argparse.Namespace:
    return argparse.Namespace(out=str(out), quick=True, seed=None, workers=workers, no_progress=True, study="small",
                              design=None, samples=None, targets=None, plant=None, regulation_s=None, return_s=None,
                              scheduler=None, cache=str(cache), cache_in_out=True)


def _forbid_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*args: object, **kwargs: object) -> None:
        raise AssertionError("a cached trial was simulated again")

    monkeypatch.setattr(sweep_mod, "run_closed_loop", fail)
    monkeypatch.setattr("qpsoft.experiments.common.run_closed_loop", fail)


@pytest.mark.slow
def test_rerun_from_cache_is_identical_and_simulates_nothing(small_study: SweepConfig, reference, monkeypatch) -> None:
    ref, cache_dir = reference
    # cells whose slow arm valves cannot settle the start in the protocol's 40 s run no trials
    settled = sum(not isinstance(i, Unsettled) for i in ref.initial)
    assert len(ref.cells) == 4 and 1 <= settled and len(ref.trials) == 2 * settled
    assert len(TrialCache(cache_dir)) == 1 + 4 + 2 * settled  # targets, cells, trials
    _forbid_simulation(monkeypatch)
    assert _same(run_sweep(small_study, workers=1, progress=False, cache=TrialCache(cache_dir)), ref)


@pytest.mark.slow
def test_interrupted_sweep_is_marked_incomplete_and_resumes_on_dask_to_the_same_result(
        small_study: SweepConfig, reference, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("distributed")
    ref, _ = reference
    out, cache_dir = tmp_path / "out", tmp_path / "cache"
    out.mkdir()
    (out / "sweep.md").write_text("an earlier run's summary")
    calls = []
    real = sweep_mod.run_closed_loop

    def interrupted(*args: object, **kwargs: object) -> object:
        calls.append(1)
        if len(calls) == 3:  # the third cell's settling
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(sweep_mod, "run_closed_loop", interrupted)
    with pytest.raises(KeyboardInterrupt):
        COMMAND.run(small_study, _args(out, cache_dir))
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["complete"] is False and "KeyboardInterrupt" in doc["reason"]
    assert not (out / "sweep.md").exists()
    with pytest.raises(InputError, match="incomplete"):
        load_sweep(out)
    # the first two cells' settling; in process the targets are sampled after every cell has settled
    assert len(TrialCache(cache_dir)) == 2
    monkeypatch.setattr(sweep_mod, "run_closed_loop", real)
    resumed = run_sweep(small_study, workers=2, progress=False, cache=TrialCache(cache_dir))
    assert _same(resumed, ref)
    assert len(TrialCache(cache_dir)) == 1 + 4 + len(ref.trials)


@pytest.mark.slow
def test_command_writes_tables_heat_map_and_summary(small_study: SweepConfig, reference, tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    ref, cache_dir = reference
    _forbid_simulation(monkeypatch)
    assert execute(COMMAND, _args(tmp_path, cache_dir)) == 0
    doc = load_sweep(tmp_path)
    assert doc["complete"] is True and len(doc["cells"]) == 4
    assert np.allclose(np.array(doc["effects"], dtype=float), ref.effects(), equal_nan=True)  # JSON null: unsettled
    png = (tmp_path / "heatmap_pra_valve_flow_arm_fill_rate.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    md = (tmp_path / "sweep.md").read_text()
    assert "## Where the paper's numbers lie" in md and "## Where the mechanism stops mattering" in md
    assert len((tmp_path / "cells.csv").read_text().splitlines()) == 1 + 4
    assert sorted(p.name for p in tmp_path.glob("cell_*.json")) == [f"cell_00{i}.json" for i in range(4)]


def _fake_result(cfg: SweepConfig, effects: list[float]) -> SweepResult:
    """Cells with the given effects (NaN: unsettled), one target each."""
    cells = sweep_cells(cfg)
    trials = []
    initial = [Unsettled("no arm equilibrium") if np.isnan(e) else None for e in effects]
    for c, e in zip(cells, effects):
        if np.isnan(e):
            continue
        for p, ov in (("no_pbks", 8.0 + e), ("full", 8.0)):
            trials.append({"cell": c.index, "target": 0, "preset": p, "metrics": {
                "overshoot_mm": ov, "overshoot_deg": 0.0, "steady_mm": 1.0, "steady_deg": 0.1, "fail_5mm_2deg": False}})
    return SweepResult(cfg, cells, initial, trials)


def test_summary_locates_the_paper_and_where_the_mechanism_stops_mattering(small_study: SweepConfig) -> None:
    # cells: (pra 3, arm 3), (pra 3, arm 20), (pra 20, arm 3), (pra 20, arm 20) bar/s
    md = summary_markdown(_fake_result(small_study, [2.0, 5.0, 180.0, 30.0]))
    assert "Cells within ±50% of it (1 of 4): (pra_valve_flow 20 bar/s, arm_fill_rate 3 bar/s)." in md
    assert "- Each of them has pra_valve_flow [bar/s] at 20 (of the settled 3, 20)." in md
    assert "- Each of them has arm_fill_rate [bar/s] at 3 (of the settled 3, 20)." in md
    assert "2 of 4 settled cells" in md and "pra_valve_flow [bar/s] at 3: below it in every cell" in md
    assert "arm_fill_rate [bar/s] at 3: below" not in md and "arm_fill_rate [bar/s] at 20: below" not in md
    assert "- Every cell where it matters has pra_valve_flow [bar/s] at 20 (of the settled 3, 20)." in md
    md = summary_markdown(_fake_result(small_study, [2.0, 5.0, 40.0, 30.0]))
    assert ("The largest, 40 mm (20% of the paper's), is at (pra_valve_flow 20 bar/s, arm_fill_rate 3 bar/s); "
            "target by target there: 40 mm."
            in md)
    assert "the paper's number lies above every cell of the mapped region." in md
    md = summary_markdown(_fake_result(small_study, [2.0, float("nan"), 180.0, 30.0]))
    assert "1 of 3 settled cells" in md and "| 1 | 3 | 20 | unsettled | unsettled | unsettled |" in md
    assert "- cell 1 (pra_valve_flow 3 bar/s, arm_fill_rate 20 bar/s): no arm equilibrium" in md


def test_a_cell_without_arm_equilibrium_is_unsettled_not_an_error(small_study: SweepConfig, monkeypatch) -> None:
    def no_equilibrium(*args: object, **kwargs: object) -> None:
        raise EquilibriumError("arm equilibrium did not converge")

    monkeypatch.setattr(sweep_mod, "run_closed_loop", no_equilibrium)
    cell = sweep_cells(small_study)[0]
    out = settle_cell(SettleTask(small_study.protocol(), cell))
    assert isinstance(out, Unsettled) and "did not converge" in out.reason


def test_designs_cover_the_axes_and_are_seeded() -> None:
    grid = sweep_cells(SweepConfig(study="progress_mismatch"))
    assert len(grid) == 3 * 6 * 2 and len({c.settings for c in grid}) == 36
    assert len(sweep_cells(SweepConfig(study="unmodelled_twist"))) == 4 * 2 * 2 * 2
    axes = STUDIES["unmodelled_twist"].axes
    a, b = latin_hypercube(axes, 8, seed=3), latin_hypercube(axes, 8, seed=3)
    assert np.array_equal(a, b) and not np.array_equal(a, latin_hypercube(axes, 8, seed=4))
    for j, ax in enumerate(axes):
        lo, hi = min(ax.levels), max(ax.levels)
        assert np.all((a[:, j] >= lo) & (a[:, j] <= hi))
        # one sample in each of the 8 strata of every axis
        assert sorted(np.floor((a[:, j] - lo) / (hi - lo) * 8).astype(int)) == list(range(8))


def test_bad_settings_are_named() -> None:
    with pytest.raises(InputError, match="unknown study 'nope'"):
        SweepConfig(study="nope")
    with pytest.raises(InputError, match="design must be 'grid' or 'lhs'"):
        SweepConfig(design="random")
    with pytest.raises(InputError, match="must be plant.<name> or control.<name>"):
        Axis("x", "valves.tau", (1.0, 2.0), False, "s", 1.0, 1.0)
    with pytest.raises(InputError, match="unknown controller parameter"):
        Cell(0, (("control.no_such_gain", 1.0),)).control_params()
    assert Cell(0, (("control.pra_kp", 1.0e5),)).control_params().pra_kp == 1.0e5


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_built_in_levels_are_physical_plant_values_around_the_packaged_plant(name: str) -> None:
    """Every level passes the plant's own parameter checks, and each axis spans the packaged value."""
    params = load_plant_params()
    for axis in STUDIES[name].axes:
        field = axis.key.partition(".")[2]
        for v in axis.levels:
            if field == "payload_kg":
                assert PAYLOAD_BOUND.lo <= v <= PAYLOAD_BOUND.hi
            else:
                with_overrides(params, **{field: v})
        assert min(axis.levels) <= axis.nominal <= max(axis.levels)
        if field != "payload_kg":
            section = next(sec for sec in (params.arm, params.chambers, params.honeycomb, params.pra, params.valves)
                           if hasattr(sec, field))
            assert getattr(section, field) == pytest.approx(axis.nominal)


def settle_like(task: int) -> int:
    """A first stage: an odd task 'does not settle' (no follow-ups)."""
    return task * 10


def trial_like(task: tuple[int, int]) -> float:
    return float(np.random.default_rng(task).standard_normal())


def _expand(i: int, r: int) -> list[tuple[int, int]]:
    return [] if i % 2 else [(r, j) for j in range(3)]


@pytest.mark.slow
def test_chained_stages_equal_in_process_and_on_two_workers_and_resume_from_the_cache(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    want = ([0, 10, 20, 30, 40], [[trial_like((10 * i, j)) for j in range(3)] if i % 2 == 0 else [] for i in range(5)])
    assert map_chained(settle_like, range(5), trial_like, _expand, workers=1, progress=False, per_task=3) == want
    cache = TrialCache(tmp_path)
    part = map_chained(settle_like, range(3), trial_like, _expand, workers=1, progress=False, cache=cache)
    assert part == (want[0][:3], want[1][:3]) and len(cache) == 3 + 2 * 3
    with pytest.MonkeyPatch.context() as mp:  # the workers import this module
        mp.setenv("PYTHONPATH", os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")]))
        out = map_chained(settle_like, range(5), trial_like, _expand, workers=2, progress=False, cache=cache,
                          per_task=3)
    assert out == want and len(cache) == 5 + 3 * 3
