"""System A experiments (seed 001, Sec. V): trajectories, and short smoke runs of each protocol."""

from __future__ import annotations

import json

import numpy as np
import pytest

from qpsoft.errors import InputError
from qpsoft.experiments import (
    aerial_chirp,
    aerial_cube,
    aerial_design,
    aerial_disturbance,
    aerial_model_validation,
)
from qpsoft.experiments import trajectories as traj
from qpsoft.experiments.output import write_report
from qpsoft.lie import exp_so3
from qpsoft.robots.aerial_dynamics import pack_state, specific_force
from qpsoft.robots.delta_masses import mass_budget
from qpsoft.sim.aerial_plant import AerialPlant
from qpsoft.sim.imperfections import Imperfections


@pytest.fixture(scope="module")
def plant() -> AerialPlant:
    return AerialPlant.from_yaml()


# ----------------------------------------------------------------------------- trajectories
def _fd_check(traj, ts, h: float = 1e-5) -> None:
    for t in ts:
        p_m, p_0, p_p = (traj(t + k * h)[0] for k in (-1, 0, 1))
        _, v, a = traj(t)
        np.testing.assert_allclose(v, (p_p - p_m) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(a, (p_p - 2 * p_0 + p_m) / h ** 2, atol=2e-3)


def test_cube_route_covers_every_edge_and_stops_at_vertices() -> None:
    edges = {frozenset((a, b)) for a, b in zip(traj.CUBE_ROUTE, traj.CUBE_ROUTE[1:])}
    assert len(edges) == 12  # all edges of the cube
    assert all(sum(x != y for x, y in zip(a, b)) == 1 for a, b in zip(traj.CUBE_ROUTE, traj.CUBE_ROUTE[1:]))
    c = traj.CubeTrajectory(np.array([0.1, -0.2, 1.0]), 0.1, 0.5, start=1.0)
    for k, w in enumerate(c.waypoints):
        p, v, a = c(1.0 + 0.5 * k)
        np.testing.assert_allclose(p, w, atol=1e-12)
        np.testing.assert_allclose(v, 0.0, atol=1e-12)
        np.testing.assert_allclose(a, 0.0, atol=1e-12)
    assert np.ptp(c.waypoints, axis=0) == pytest.approx([0.1, 0.1, 0.1])
    _fd_check(c, [1.13, 2.4, 5.77])
    with pytest.raises(InputError):
        traj.CubeTrajectory(np.zeros(3), 0.1, 0.5, n_edges=0)


def test_chirp_sweeps_and_is_smooth() -> None:
    ch = traj.ChirpTrajectory(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.1, 0.5, 2.0, 10.0, 1.0, start=1.0)
    assert ch.frequency(1.0) == pytest.approx(0.5) and ch.frequency(11.0) == pytest.approx(2.0)
    assert ch.frequency(6.0) == pytest.approx(1.25)
    _fd_check(ch, [1.3, 4.2, 7.7, 10.6])
    xs = np.array([ch(t)[0][0] for t in np.linspace(3.0, 9.0, 3000)])
    assert 0.095 < np.abs(xs).max() <= 0.1 + 1e-12
    for t in (0.5, 1.0, 11.0, 12.0):  # at rest outside the sweep
        _, v, a = ch(t)
        assert np.abs(v).max() < 1e-9 and np.abs(a).max() < 1e-6


# ----------------------------------------------------------------------------- smoke runs
def test_disturbance_smoke(plant: AerialPlant, tmp_path) -> None:
    cfg = aerial_disturbance.DisturbanceConfig(phases_s=(0.3, 1.2, 0.6, 1.2, 0.2), force_windows_s=((0.8, 2.2),),
                                                 variants=(("fixed", None), ("position", None)))
    res = aerial_disturbance.run_disturbance(cfg, plant, progress=False)
    s = res["summary"]
    assert not s["fixed"]["unstable"] and not s["position"]["unstable"]
    # the push moves the base; the active arm keeps the EE much closer to its point than the fixed arm
    assert s["fixed"]["base_max_mm"] > 10.0
    assert s["position"]["ee_rmse_mm"] < 0.3 * s["fixed"]["ee_rmse_mm"]
    paths = write_report(aerial_disturbance.disturbance_report(res), tmp_path / "dist")
    for f in ("timeseries.csv", "summary.json", "summary.md", "disturbance.png"):
        assert paths[f].stat().st_size > 0
    assert json.loads(paths["summary.json"].read_text())["force_N"] == 10.0


def test_cube_smoke(plant: AerialPlant, tmp_path) -> None:
    cfg = aerial_cube.CubeConfig(edge_times_s=(0.5,), n_edges=2,
                                 variants=(("fixed", "none"), ("position", "none"), ("position", "reference")))
    res = aerial_cube.run_cube(cfg, plant, progress=False)
    rows = {r["arm"]: r for r in res["rows"]}
    assert rows["position"]["rmse_mm"] < rows["fixed"]["rmse_mm"]
    assert rows["position+reference"]["rmse_mm"] < rows["fixed"]["rmse_mm"]
    assert rows["position"]["paper_rmse_mm"] == 17.8 and rows["position+reference"]["paper_rmse_mm"] is None
    paths = write_report(aerial_cube.cube_report(res), tmp_path / "cube")
    text = paths["cube.md"].read_text()
    assert "17.8" in text and "unstable (not achievable)" in text
    assert paths["cube.png"].stat().st_size > 0


def test_chirp_compensation_reduces_base_acceleration(tmp_path) -> None:
    """Fig. 9 is the paper's simulation: on the ideal vehicle (on the imperfect one the gusts dominate
    the base acceleration and the measured compensation's gain shrinks to a few per cent)."""
    cfg = aerial_chirp.ChirpConfig(duration_s=3.0, axes=("x",), compensations=("none", "measured", "reference"))
    res = aerial_chirp.run_chirp(cfg, AerialPlant.from_yaml(imperfections=Imperfections.none()), progress=False)
    rows = {r["compensation"]: r for r in res["rows"]}
    assert not any(r["unstable"] for r in rows.values())
    assert rows["measured"]["acc_rms_m_s2"] < 0.95 * rows["none"]["acc_rms_m_s2"]
    assert rows["reference"]["acc_rms_m_s2"] < 0.8 * rows["none"]["acc_rms_m_s2"]
    assert res["filter_delay_ms"]["2Hz"] > 0.0
    paths = write_report(aerial_chirp.chirp_report(res), tmp_path / "chirp")
    assert paths["chirp.png"].stat().st_size > 0 and paths["chirp.csv"].stat().st_size > 0


def test_truth_motion_inverts_the_specific_force() -> None:
    rng = np.random.default_rng(3)
    R, v, a = exp_so3(rng.normal(size=3)), rng.normal(size=3), rng.normal(size=3)
    w, dw, q, qd, qdd = (rng.normal(size=3) for _ in range(5))
    x = pack_state(specific_force(R, a, 9.81), w, dw, q, qd, qdd)
    kw = aerial_model_validation.truth_motion(R, v, x, 9.81)
    np.testing.assert_allclose(kw["a_B"], a, atol=1e-12)
    for key, val in (("v_B", v), ("omega", w), ("domega", dw), ("q", q), ("qd", qd), ("qdd", qdd)):
        np.testing.assert_array_equal(kw[key], val)


def test_model_validation_smoke(plant: AerialPlant, tmp_path) -> None:
    res = aerial_model_validation.run_model_validation(aerial_model_validation.ValidationConfig(duration_s=2.5), plant,
                                                       progress=False)
    tab, extra = res["table"], res["extra_rows"]
    for stat in ("RMS", "mean", "std"):
        for model in ("simp", "comp"):
            vals = np.asarray(tab[stat][model])
            assert vals.shape == (6,) and np.all(np.isfinite(vals))
    # the measured wrench is the independent truth, so both rows carry real error on every axis
    simp, comp, diff = (np.asarray(tab["RMS"][k]) for k in ("simp", "comp", "diff"))
    assert np.all(simp > 1e-3) and np.all(comp > 1e-3)
    # the modelling error alone (true motion, noise-free truth): non-zero for both models, and the
    # complete model's below the simplified model's on each force axis
    simp_model = np.asarray(extra["RMS simp - truth, true motion, no noise"])
    comp_model = np.asarray(extra["RMS comp - truth, true motion, no noise"])
    assert np.all(simp_model > 1e-5) and np.all(comp_model > 1e-5)  # a circular check gives ~1e-15
    assert np.all(comp_model[:3] < simp_model[:3])
    # with the estimated motion the estimation error dominates f_x and f_y (the two rows tie there);
    # on f_z the simplified model's missing distal-rod mass still shows
    assert comp[2] < simp[2]
    # Sec. V-C.1's conclusion: the simplification error (simp vs comp) is small next to the remaining
    # error, which here comes from estimating the motion (filtered, differentiated measurements)
    assert np.all(diff[[0, 1, 3, 4]] < 0.5 * simp[[0, 1, 3, 4]])
    true_motion = np.asarray(extra["RMS simp, true motion"])
    assert np.all(true_motion[[0, 1, 3, 4]] < 0.5 * simp[[0, 1, 3, 4]])
    assert res["truth"]["samples"] == len(res["run"].t) and res["truth"]["max_closure_residual_m"] < 1e-9
    paths = write_report(aerial_model_validation.table1_report(res), tmp_path / "val")
    md = paths["table1.md"].read_text()
    assert "2.523" in md and "| moving | 0.280 | 0.280 |" in md  # the paper's figures beside ours
    doc = json.loads(paths["table1.json"].read_text())
    assert doc["masses"] == mass_budget().as_dict()
    assert doc["masses"]["moving_kg"] == pytest.approx(0.28)
    assert doc["masses"]["manipulator_kg"] == pytest.approx(0.72)
    assert doc["masses"]["vehicle_kg"] == pytest.approx(4.1)
    assert paths["table1.png"].stat().st_size > 0


def test_bad_settings_are_rejected_when_the_config_is_built() -> None:
    with pytest.raises(InputError):
        aerial_chirp.ChirpConfig(duration_s=1.0, axes=("w",))
    with pytest.raises(InputError):
        aerial_disturbance.DisturbanceConfig(phases_s=(1.0, 2.0))
    with pytest.raises(InputError):
        aerial_cube.CubeConfig(edge_times_s=(0.0,))
    with pytest.raises(InputError):
        aerial_model_validation.ValidationConfig(seed=-1)


def test_design_optimization_smoke(tmp_path) -> None:
    from qpsoft.robots.delta import Delta

    res = aerial_design.run_design_optimization(aerial_design.DesignConfig(side_m=0.2, maxiter=2, popsize=4),
                                                progress=False)
    assert res["fits_fine_grid"]  # the returned design holds the cube on the fine grid
    base = Delta.from_yaml()
    best = Delta(base.r_B, base.r_T, res["l_P_m"], res["l_D_m"], base.q_min, base.q_max, base.buffer_angle,
                 base.swing_max, base.elbow_angle_max)
    lo, hi = res["centre_range_m"]
    assert best.cube_fits([0.0, 0.0, 0.5 * (lo + hi)], 0.2)
    # a design too short for the cube is rejected by the feasibility measure
    tiny = Delta(base.r_B, base.r_T, 0.08, 0.12, base.q_min, base.q_max)
    assert aerial_design.cube_infeasibility(tiny, 0.2, np.arange(0.05, 0.5, 0.01))[0] > 0.0
    paths = write_report(aerial_design.design_report(res), tmp_path / "design")
    assert "published" in paths["design.md"].read_text() and paths["design.png"].stat().st_size > 0
