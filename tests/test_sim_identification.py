"""Fig. 5 identification on the plant: coordinate extraction, line fits, the model file it writes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib import image as plt_image
from matplotlib.colors import to_rgb

from qpsoft.experiments.fig5_identification import (
    INPUTS,
    actuation_jacobian_document,
    fig5_report,
    fit_line,
    identify_actuation_jacobian,
    segment_coordinates,
)
from qpsoft.experiments.output import write_report
from qpsoft.lie import rot_x, rot_y, rot_z, transform
from qpsoft.params import ModelReader
from qpsoft.robots.hpn import load_hpn_params


def test_segment_coordinates_invert_eq_2() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        tx, ty, tz = rng.uniform(-1.0, 1.0, 3)
        d = rng.uniform(0.05, 0.1)
        T = transform(p=[0, 0, d]) @ transform(rot_y(ty) @ rot_x(tx) @ rot_z(tz)) @ transform(p=[0, 0, d])
        assert segment_coordinates(T) == pytest.approx((tx, ty, tz, d), abs=1e-12)


def test_fit_line_recovers_slope_and_r2() -> None:
    x = np.linspace(0, 3, 11)
    f = fit_line(x, 2.0 * x + 1.0)
    assert (f.slope, f.intercept, f.r2) == pytest.approx((2.0, 1.0, 1.0))
    noisy = fit_line(x, 2.0 * x + np.random.default_rng(0).normal(0, 0.5, 11))
    assert noisy.r2 < 1.0


@pytest.fixture(scope="module")
def result():
    # 1 s: the chambers fill in a few tenths of a second through their hoses
    return identify_actuation_jacobian(seed=0, levels=np.linspace(0, 1, 4), settle_s=1.0, frames=5)


def test_identified_slopes_are_physical(result) -> None:
    hpn = load_hpn_params()
    for name in INPUTS:
        assert len(result.fits[name]) == 4
        for f in result.fits[name]:
            assert f.r2 > 0.95  # a line explains the map; pressure stiffening and cell hardening bend it a little
    for s in range(4):
        secant_bend = math.degrees(hpn.max_bending[s]) / 3.0  # deg/bar, full range
        secant_ext = 1e3 * hpn.elongation[s] * hpn.length[s] / 2 / 3.0  # mm/bar per half
        # the bend comes from the assumed chamber geometry, not from Table I: near it, not on it
        assert result.fits["Px"][s].slope == pytest.approx(secant_bend, rel=0.35)
        # one unit's chambers differ by their fabrication scatter (areas, azimuths), not by more
        assert result.fits["Py"][s].slope == pytest.approx(result.fits["Px"][s].slope, rel=0.1)
        assert result.fits["Pz"][s].slope == pytest.approx(secant_ext, rel=0.25)


def test_written_model_file_has_the_same_keys_and_loads(result, tmp_path) -> None:
    doc = actuation_jacobian_document(result, "python experiments/fig5_identification.py --seed 0")
    path = tmp_path / "hpn_actuation_jacobian.yaml"
    path.write_text(doc)
    r = ModelReader(path)
    keys = {k for k, _ in r.leaves()}
    assert keys == {"dtheta_x_dPx_deg_per_bar", "dtheta_y_dPy_deg_per_bar", "dd1_dPz_mm_per_bar", "dd2_dPz_mm_per_bar"}
    assert r.array("dtheta_x_dPx_deg_per_bar", (4,)) == pytest.approx(result.slopes()["Px"], abs=1e-4)
    assert "regressed on the simulated" in r.tagged("dd1_dPz_mm_per_bar").reason
    paths = write_report(fig5_report(result), tmp_path / "fig5")
    # the figure as drawn: a 3 × 4 grid of 12.8 × 8.5 in at the report's 120 dpi, with data on it
    img = plt_image.imread(paths["fig5_identification.png"])
    assert img.shape[:2] == (round(8.5 * 120), round(4 * 3.2 * 120))
    for colour in ("C0", "C1"):  # the plant's points and the fitted lines
        assert np.any(np.all(np.abs(img[..., :3] - np.array(to_rgb(colour))) < 0.02, axis=-1)), colour
    assert paths["fig5_identification.csv"].read_text().count("\n") == 1 + 3 * 4 * 4


def test_packaged_model_file_holds_identified_slopes() -> None:
    hpn = load_hpn_params()
    r = ModelReader(hpn.source.replace("hpn_arm.yaml", "hpn_actuation_jacobian.yaml"))
    assert "regressed on the simulated" in r.tagged("dtheta_x_dPx_deg_per_bar").reason
