"""The 3D replay (qpsoft.viz): geometry helpers, a re-run Table II trial and its page, a cube run,
and (with Chromium installed) a screenshot that shows the arm."""

from __future__ import annotations

import argparse
import base64
import csv
import json
import re

import numpy as np
import pytest

pytest.importorskip("meshcat", reason="the 3D replay needs the meshcat package")
import umsgpack

from qpsoft.errors import InputError
from qpsoft.viz.page import page_html, write_page
from qpsoft.viz.replay import REPRODUCTION_TOL_MM, record_table2_trial
from qpsoft.viz.scene import ARM_COLOUR, axis_to, link_pose
from qpsoft.viz.systems import soft_arm_scene


def _commands(page: str) -> list[dict]:
    blob = re.search(r'<script type="application/json" id="scene-commands">(.*?)</script>', page, re.DOTALL).group(1)
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(blob)]


def test_axis_to_takes_y_onto_any_direction():
    rng = np.random.default_rng(3)
    for d in list(rng.normal(size=(20, 3))) + [np.array([0.0, -2.0, 0.0]), np.array([0.0, 1.0, 0.0])]:
        R = axis_to(d)
        assert np.allclose(R @ [0.0, 1.0, 0.0], d / np.linalg.norm(d), atol=1e-12)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)


def test_link_pose_spans_its_two_points():
    a, b = np.array([0.1, -0.2, 0.3]), np.array([-0.4, 0.5, 0.05])
    T, scale = link_pose(a, b)
    half = np.array([0.0, 0.5 * scale[1], 0.0, 1.0])  # the unit cylinder's ends, stretched along y
    assert np.allclose((T @ half)[:3], b) and np.allclose((T @ (half * [1, -1, 1, 1]))[:3], a)


def test_delta_points_close_the_loop():
    from qpsoft.robots.delta import Delta
    from qpsoft.viz.replay_aerial import delta_points

    delta = Delta.from_yaml()
    for q in ([0.5, 0.5, 0.5], [0.2, 0.7, 0.4]):
        q = np.array(q)
        p = delta.fk(q)
        s, e, w = delta_points(delta, q, p)
        assert np.allclose(np.linalg.norm(e - s, axis=1), delta.l_P)
        assert np.allclose(np.linalg.norm(w - e, axis=1), delta.l_D)  # Eq. 1
        assert np.allclose(w.mean(axis=0), p)


@pytest.fixture(scope="module")
def table2_dir(tmp_path_factory):
    """A one-target, one-preset Table II result folder (5 s regulation, no return phase)."""
    from qpsoft.experiments.output import write_report
    from qpsoft.experiments.table2 import Table2Config, run_table2, table2_report

    cfg = Table2Config(n_targets=1, presets=("full",), regulation_s=5.0, return_s=0.0)
    out = tmp_path_factory.mktemp("table2")
    write_report(table2_report(run_table2(cfg, workers=1, progress=False)), out)
    return out


@pytest.fixture(scope="module")
def trial(table2_dir):
    return record_table2_trial(table2_dir, 0, "full")


@pytest.mark.slow
def test_trial_replay_reproduces_the_result(table2_dir, trial):
    n = len(trial.t)
    assert trial.T_world_segments.shape[0] == n and trial.T_world_segments.shape[2:] == (4, 4)
    assert trial.reproduction_mm is not None and trial.reproduction_mm <= REPRODUCTION_TOL_MM
    with open(table2_dir / "trials.csv", newline="", encoding="utf-8") as fh:
        row = next(csv.DictReader(fh))
    assert trial.e_pos_mm[0] == pytest.approx(float(row["initial_error_mm"]), abs=0.01)
    assert np.allclose(trial.T_world_segments[:, 0, :3, 3], trial.T_world_segments[0, 0, :3, 3])  # fixed base
    assert trial.t[-1] == pytest.approx(5.0)


@pytest.mark.slow
def test_page_holds_the_scene_the_slider_and_the_curves(trial, tmp_path):
    page = page_html(trial.title, soft_arm_scene(trial).commands, trial.t, trial.curves())
    n_seg, n = trial.T_world_segments.shape[1] - 1, len(trial.t)
    cmds = _commands(page)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert {f"/meshcat/replay/arm/segment{i}" for i in range(n_seg)} <= objects
    assert {"/meshcat/replay/ee/axes", "/meshcat/replay/goal/axes", "/meshcat/replay/pra/disk"} <= objects
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    for path in [f"/meshcat/replay/arm/segment{i}" for i in range(n_seg)] + ["/meshcat/replay/pra"]:
        assert all(len(track["keys"]) == n for track in clips[path]["tracks"])
    pra = clips["/meshcat/replay/pra"]
    assert pra["fps"] == pytest.approx(1.0 / np.median(np.diff(trial.t)))
    assert f'id="time-slider" min="0" max="{n - 1}"' in page
    assert page.count('<svg class="curve"') == 3 and page.count("<polyline") == 3
    assert "position error" in page and "PRA angle" in page
    assert not re.search(r'<script[^>]+src=|<link[^>]+href=|https?://[^"\s]*\.js', page)  # offline


def test_view_rejects_folders_and_trials_it_cannot_replay(tmp_path):
    from qpsoft.viz.cli import view

    args = argparse.Namespace(result=str(tmp_path), target=0, preset=None, arm=None, edge_time=None, html=None,
                              no_open=True)
    with pytest.raises(InputError, match="neither table2.json"):
        view(args)
    (tmp_path / "table2.json").write_text(json.dumps({"config": {"n_targets": 1, "presets": ["full"]}}))
    with pytest.raises(InputError, match="target must be in"):
        view(argparse.Namespace(**{**vars(args), "target": 3}))
    with pytest.raises(InputError, match="not in this result's presets"):
        view(argparse.Namespace(**{**vars(args), "preset": "no_pbks"}))


@pytest.mark.slow
def test_cube_replay_draws_the_vehicle_and_the_delta():
    from qpsoft.experiments.common import P_B0
    from qpsoft.robots.delta import Delta
    from qpsoft.viz.replay_aerial import record_cube_run
    from qpsoft.viz.systems import aerial_scene

    r = record_cube_run("position", "none", 0.5, 1)
    assert np.allclose(np.linalg.norm(r.wrists - r.elbows, axis=2), Delta.from_yaml().l_D)
    assert np.allclose(r.wrists.mean(axis=1), r.p_E, atol=1e-9)  # the drawn platform is the plant's EE
    assert np.linalg.norm(r.T_world_base[0, :3, 3] - P_B0) < 0.01
    page = page_html(r.title, aerial_scene(r).commands, r.t, r.curves())
    objects = {c["path"] for c in _commands(page) if c["type"] == "set_object"}
    assert {"/meshcat/replay/delta/proximal0", "/meshcat/replay/delta/distal2", "/meshcat/replay/vehicle/arm5"} <= objects


@pytest.mark.slow
def test_screenshot_shows_the_arm(trial, tmp_path):
    from qpsoft.viz.snapshot import colour_mask, find_chromium, screenshot

    if find_chromium() is None:
        pytest.skip("headless Chromium is not installed (Debian: apt-get install chromium)")
    window = soft_arm_scene(trial)
    page = write_page(tmp_path / "trial.html", page_html(trial.title, window.commands, trial.t, trial.curves()))
    scene = (0, 0, 1200 - 500, 800)  # the 3D pane; the side panel is 500 px wide
    end = colour_mask(screenshot(page, tmp_path / "end.png", t_s=float(trial.t[-1])), ARM_COLOUR, scene)
    start = colour_mask(screenshot(page, tmp_path / "start.png", t_s=0.0), ARM_COLOUR, scene)
    # the same page without the arm's segments: the count must drop to (nearly) nothing
    keep = [c for c in window.commands
            if not (umsgpack.unpackb(c)["type"] == "set_object" and "/arm/" in umsgpack.unpackb(c)["path"])]
    bare = write_page(tmp_path / "bare.html", page_html(trial.title, keep, trial.t, trial.curves()))
    missing = colour_mask(screenshot(bare, tmp_path / "bare.png"), ARM_COLOUR, scene).sum()
    assert start.sum() > 500 and end.sum() > 500 and missing < 0.05 * end.sum(), (start.sum(), end.sum(), missing)
    # the slider poses the arm: the trial moves the tip several cm, so the drawn arm moves on screen
    centroid = [np.argwhere(m).mean(axis=0) for m in (start, end)]
    assert np.linalg.norm(centroid[1] - centroid[0]) > 10.0, centroid
