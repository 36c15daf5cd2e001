"""qpsoft.params: tagged model files fail with a ModelFileError naming the file and the dotted key."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from dataclasses import replace

from qpsoft import params
from qpsoft.control.params import load_control_params
from qpsoft.errors import InputError, ModelFileError
from qpsoft.params import SOURCES, ModelReader, model_path, models_dir, tag
from qpsoft.robots.aerial_dynamics import ArmInertia
from qpsoft.robots.delta import Delta
from qpsoft.robots.hpn import load_hpn_params
from qpsoft.robots.omav import OmavParams
from qpsoft.sim.aerial_plant import AerialPlant, SensorNoise
from qpsoft.sim.delta_urdf import TruthGeometry
from qpsoft.sim.hpn_params import load_plant_params


def write(tmp_path: Path, text: str, name: str = "model.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def copy_hpn(tmp_path: Path) -> Path:
    """A private copy of the packaged arm file and the actuation file it references."""
    src = model_path("hpn_arm.yaml")
    dst = tmp_path / "hpn_arm.yaml"
    shutil.copy(src, dst)
    ja = yaml.safe_load(src.read_text(encoding="utf-8"))["actuation_jacobian_file"]
    shutil.copy(src.parent / ja, tmp_path / ja)
    return dst


def edit_yaml(path: Path, edit) -> None:
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    edit(data)
    path.write_text(yaml.safe_dump(data), encoding="utf-8")


def assert_names(err: ModelFileError, path: Path, key: str) -> None:
    assert err.path == str(path)
    assert err.key == key
    assert str(path) in str(err) and f"'{key}'" in str(err)


# ----------------------------------------------------------------------------- the packaged file
def test_packaged_model_loads_and_every_leaf_is_tagged() -> None:
    reader = ModelReader(model_path("hpn_arm.yaml"))
    leaves = dict(reader.leaves())
    assert "segments.length_cm" in leaves
    for key, leaf in leaves.items():
        assert leaf.source in SOURCES, key
        assert leaf.reason.strip(), key
    np.testing.assert_array_equal(reader.array("segments.length_cm", (4,)), [15, 14, 13, 13])
    assert reader.text("name") == "hpn_arm"
    assert reader.has("segments.count") and not reader.has("segments.nothing")


def test_hpn_params_are_si() -> None:
    p = load_hpn_params()
    np.testing.assert_allclose(p.length, [0.15, 0.14, 0.13, 0.13])
    assert p.length.sum() == pytest.approx(0.55)
    assert p.p_max == pytest.approx(3e5)  # 3 bar in Pa
    np.testing.assert_allclose(p.max_bending, np.radians([45, 55, 57, 70]))
    np.testing.assert_allclose(p.d1_rest + p.d2_rest, p.length)


def test_initial_pose_is_read_from_the_model_file() -> None:
    np.testing.assert_array_equal(load_hpn_params().initial_user_pose, [0, 450, 300, -90, 0, 0])  # Sec. V-A


# ----------------------------------------------------------------------------- where the files are
def test_models_dir_prefers_the_installed_package_data(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("QPSOFT_MODELS", raising=False)
    package = tmp_path / "site" / "qpsoft"
    (package / "models").mkdir(parents=True)
    monkeypatch.setattr(params, "__file__", str(package / "params.py"))
    assert models_dir() == (package / "models").resolve()  # a wheel: qpsoft/models/
    (package / "models").rmdir()
    assert models_dir() == (tmp_path / "site" / "models").resolve()  # a source tree: models/ beside qpsoft/


def test_models_dir_environment_override(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("QPSOFT_MODELS", str(tmp_path))
    assert models_dir() == tmp_path
    with pytest.raises(ModelFileError, match="not found") as exc:
        model_path("hpn_arm.yaml")
    assert exc.value.path == str(tmp_path / "hpn_arm.yaml")


def test_this_checkout_reads_its_top_level_models_folder(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("QPSOFT_MODELS", raising=False)
    repo = Path(__file__).resolve().parents[1]
    if Path(params.__file__).resolve().parent != repo / "qpsoft":
        pytest.skip("qpsoft is imported from an installed copy, not from this checkout")
    assert models_dir() == repo / "models"
    assert model_path("hpn_arm.yaml") == repo / "models" / "hpn_arm.yaml"


# ----------------------------------------------------------------------------- malformed files
def test_malformed_yaml(tmp_path: Path) -> None:
    path = write(tmp_path, "segments:\n  length_cm: {value: [15, 14\n")
    with pytest.raises(ModelFileError, match="malformed YAML") as exc:
        ModelReader(path)
    assert_names(exc.value, path, "<file>")


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.yaml"
    with pytest.raises(ModelFileError, match="not found") as exc:
        ModelReader(path)
    assert_names(exc.value, path, "<file>")


def test_top_level_not_a_mapping(tmp_path: Path) -> None:
    path = write(tmp_path, "- 1\n- 2\n")
    with pytest.raises(ModelFileError, match="mapping") as exc:
        ModelReader(path)
    assert_names(exc.value, path, "<root>")


def test_untagged_number(tmp_path: Path) -> None:
    path = write(tmp_path, "segments:\n  length_cm: [15, 14, 13, 13]\n")
    with pytest.raises(ModelFileError, match="must be tagged") as exc:
        ModelReader(path)
    assert_names(exc.value, path, "segments.length_cm")


def test_bad_source_tag(tmp_path: Path) -> None:
    path = write(tmp_path, "pra:\n  torque_Nm: {value: 7.5, source: guessed, reason: because}\n")
    with pytest.raises(ModelFileError, match="source") as exc:
        ModelReader(path)
    assert_names(exc.value, path, "pra.torque_Nm")


def test_missing_reason_and_unexpected_field(tmp_path: Path) -> None:
    path = write(tmp_path, "a: {value: 1, source: paper, reason: '  '}\n")
    with pytest.raises(ModelFileError, match="reason") as exc:
        ModelReader(path)
    assert_names(exc.value, path, "a")
    path = write(tmp_path, "a:\n  b: {value: 1, source: paper, reason: r, unit: m}\n")
    with pytest.raises(ModelFileError, match="unexpected") as exc:
        ModelReader(path)
    assert_names(exc.value, path, "a.b")


def test_reader_value_checks(tmp_path: Path) -> None:
    path = write(tmp_path, "\n".join([
        "g:",
        "  v3: {value: [1, 2, 3], source: assumed, reason: r}",
        "  neg: {value: -1.0, source: assumed, reason: r}",
        "  word: {value: abc, source: assumed, reason: r}",
        "  nan: {value: .nan, source: assumed, reason: r}",
        "  label: hello",
    ]) + "\n")
    r = ModelReader(path)
    cases = [
        (lambda: r.array("g.v3", (4,)), "g.v3", "shape"),
        (lambda: r.scalar("g.neg", positive=True), "g.neg", "> 0"),
        (lambda: r.scalar("g.neg", lo=0.0), "g.neg", ">= 0"),
        (lambda: r.array("g.v3", hi=2.0), "g.v3", "<= 2"),
        (lambda: r.scalar("g.word"), "g.word", "not numeric"),
        (lambda: r.scalar("g.nan"), "g.nan", "NaN"),
        (lambda: r.scalar("g.missing"), "g.missing", "missing"),
        (lambda: r.scalar("g.label"), "g.label", "tagged"),
        (lambda: r.text("g.v3"), "g.v3", "string"),
    ]
    for call, key, problem in cases:
        with pytest.raises(ModelFileError, match=problem) as exc:
            call()
        assert_names(exc.value, path, key)
    assert r.scalar("g.neg") == -1.0


# ----------------------------------------------------------------------------- the arm loader
def test_hpn_missing_key(tmp_path: Path) -> None:
    path = copy_hpn(tmp_path)
    edit_yaml(path, lambda d: d["segments"].pop("max_bending_deg"))
    with pytest.raises(ModelFileError, match="missing") as exc:
        load_hpn_params(path)
    assert_names(exc.value, path, "segments.max_bending_deg")


def test_hpn_wrong_shape(tmp_path: Path) -> None:
    path = copy_hpn(tmp_path)
    edit_yaml(path, lambda d: d["segments"]["length_cm"].update(value=[15, 14, 13]))
    with pytest.raises(ModelFileError, match=r"shape \(4,\)") as exc:
        load_hpn_params(path)
    assert_names(exc.value, path, "segments.length_cm")


def test_hpn_untagged_number(tmp_path: Path) -> None:
    path = copy_hpn(tmp_path)
    edit_yaml(path, lambda d: d["chambers"].update(p_max_bar=3.0))
    with pytest.raises(ModelFileError, match="tagged") as exc:
        load_hpn_params(path)
    assert_names(exc.value, path, "chambers.p_max_bar")


def test_hpn_missing_actuation_file(tmp_path: Path) -> None:
    path = copy_hpn(tmp_path)
    edit_yaml(path, lambda d: d.update(actuation_jacobian_file="nowhere.yaml"))
    with pytest.raises(ModelFileError, match="not found") as exc:
        load_hpn_params(path)
    assert exc.value.path == str(tmp_path / "nowhere.yaml")


def test_hpn_bad_actuation_entry(tmp_path: Path) -> None:
    path = copy_hpn(tmp_path)
    ja = tmp_path / "hpn_actuation_jacobian.yaml"
    edit_yaml(ja, lambda d: d["dd1_dPz_mm_per_bar"].update(source="measured"))
    with pytest.raises(ModelFileError) as exc:
        load_hpn_params(path)
    assert_names(exc.value, ja, "dd1_dPz_mm_per_bar")


def test_tag_helper_round_trips_through_the_reader(tmp_path: Path) -> None:
    data = {"slopes": tag(np.array([1.0, 2.0]), "assumed", "identified in a test")}
    path = write(tmp_path, yaml.safe_dump(data))
    np.testing.assert_array_equal(ModelReader(path).array("slopes", (2,)), [1.0, 2.0])
    with pytest.raises(ValueError):
        tag(1.0, "measured", "no such source")


# ----------------------------------------------------------------------------- strict files (issue 11)
def _aerial(path: Path) -> None:
    delta = Delta.from_yaml(path)
    OmavParams.from_yaml(path), ArmInertia.from_yaml(delta, path), SensorNoise.from_yaml(path)
    TruthGeometry.from_yaml(path)


LOADERS = {
    "hpn_arm.yaml": load_hpn_params,
    "hpn_actuation_jacobian.yaml": lambda path: load_hpn_params(path.parent / "hpn_arm.yaml"),
    "hpn_plant.yaml": load_plant_params,
    "hpn_control.yaml": load_control_params,
    "delta_omav.yaml": _aerial,
}


def copy_models(tmp_path: Path) -> Path:
    """A private copy of every packaged model file (so the files they name resolve)."""
    for name in LOADERS:
        shutil.copy(model_path(name), tmp_path / name)
    return tmp_path


def set_value(path: Path, key: str, value) -> None:
    def edit(data):
        *parents, leaf = key.split(".")
        node = data
        for part in parents:
            node = node[part]
        node[leaf]["value"] = value
    edit_yaml(path, edit)


def load(folder: Path, name: str):
    return LOADERS[name](folder / name)


def test_every_packaged_file_loads_under_the_strict_checks(tmp_path: Path) -> None:
    folder = copy_models(tmp_path)
    for name in LOADERS:
        load(folder, name)


def _dotted_duplicate(text: str) -> str:
    # the same key twice inside the 'segments' mapping, the second one with another value
    return text.replace("segments:\n", "segments:\n  d1_fraction: {value: 0.4, source: assumed, reason: x}\n", 1)


def test_duplicate_key_is_an_error_naming_the_dotted_key(tmp_path: Path) -> None:
    path = copy_hpn(tmp_path)
    path.write_text(_dotted_duplicate(path.read_text(encoding="utf-8")), encoding="utf-8")
    with pytest.raises(ModelFileError, match="twice") as exc:
        load_hpn_params(path)
    assert_names(exc.value, path, "segments.d1_fraction")
    top = write(tmp_path, "a: {value: 1, source: paper, reason: r}\nb: 2\na: {value: 3, source: paper, reason: r}\n")
    with pytest.raises(ModelFileError, match="line 3") as exc:
        ModelReader(top)
    assert_names(exc.value, top, "a")


@pytest.mark.parametrize("value", [True, [15, True, 13, 13], "15", ["15", 14, 13, 13]])
def test_booleans_and_quoted_numbers_are_not_numbers(tmp_path: Path, value) -> None:
    path = copy_hpn(tmp_path)
    set_value(path, "segments.length_cm", value)
    with pytest.raises(ModelFileError, match="boolean|not numeric") as exc:
        load_hpn_params(path)
    assert_names(exc.value, path, "segments.length_cm")


def test_a_boolean_count_is_rejected(tmp_path: Path) -> None:
    path = copy_hpn(tmp_path)
    set_value(path, "segments.count", True)  # True == 1 in Python: would read as one segment
    with pytest.raises(ModelFileError, match="boolean") as exc:
        load_hpn_params(path)
    assert_names(exc.value, path, "segments.count")


# a value with the wrong unit factor under each kind of key: the physical range catches it
UNIT_SLIPS = [
    ("hpn_arm.yaml", "chambers.p_max_bar", 3e5),  # Pa under _bar
    ("hpn_arm.yaml", "pra.p_max_MPa", 4.5),  # bar under _MPa
    ("hpn_arm.yaml", "segments.length_cm", [150, 140, 130, 130]),  # mm under _cm
    ("hpn_arm.yaml", "segments.bending_stiffness_Nm_per_deg", [14.9, 10.9, 8.3, 4.9]),  # per rad
    ("hpn_arm.yaml", "control.period_s", 100.0),  # ms under _s
    ("hpn_actuation_jacobian.yaml", "dtheta_x_dPx_deg_per_bar", [0.29, 0.35, 0.35, 0.42]),  # rad/bar
    ("hpn_actuation_jacobian.yaml", "dd1_dPz_mm_per_bar", [0.0038, 0.005, 0.01, 0.015]),  # m/bar
    ("hpn_plant.yaml", "arm.segment_radius_mm", [0.055, 0.05, 0.045, 0.045]),  # m under _mm
    ("hpn_plant.yaml", "arm.segment_mass_kg", [200, 160, 120, 100]),  # g under _kg
    ("hpn_plant.yaml", "mocap.position_noise_rms_mm", 200.0),  # µm under _mm
    ("hpn_plant.yaml", "valves.arm_rate_limit_bar_per_s", 2e6),  # Pa/s under _bar_per_s
    ("hpn_plant.yaml", "pra.atmospheric_pressure_kPa", 1.01325),  # bar under _kPa
    ("hpn_plant.yaml", "mocap.dropout_probability", 5.0),
    ("hpn_control.yaml", "period_s", 100.0),  # ms under _s
    ("hpn_control.yaml", "pra.kp", 50.0),  # kPa/rad under MPa/rad
    ("delta_omav.yaml", "delta.r_B_m", 75.0),  # mm under _m
    ("delta_omav.yaml", "delta.q_max_rad", 120.0),  # deg under _rad
    ("delta_omav.yaml", "vehicle.mass_kg", 4100.0),  # g under _kg
    ("delta_omav.yaml", "masses.proximal_kg", 45.0),  # g under _kg
    ("delta_omav.yaml", "truth.rod_outer_radius_m", 3.0),  # mm under _m
    ("delta_omav.yaml", "sensing.position_noise_m", 0.5),  # mm-level noise written in dm
]


@pytest.mark.parametrize("name, key, value", UNIT_SLIPS, ids=[f"{n}:{k}" for n, k, _ in UNIT_SLIPS])
def test_unit_slips_fall_outside_the_physical_range(tmp_path: Path, name: str, key: str, value) -> None:
    folder = copy_models(tmp_path)
    set_value(folder / name, key, value)
    with pytest.raises(ModelFileError, match="range|must be") as exc:
        load(folder, name)
    assert_names(exc.value, folder / name, key)


NON_POSITIVE = [
    ("hpn_arm.yaml", "segments.bending_stiffness_Nm_per_deg", [0.26, 0.0, 0.145, 0.085]),
    ("hpn_arm.yaml", "segments.torsional_stiffness_Nm_per_deg", [3.17, 1.96, -1.09, 0.63]),
    ("hpn_actuation_jacobian.yaml", "dtheta_x_dPx_deg_per_bar", [16.7, 0.0, 19.9, 23.8]),
    ("hpn_actuation_jacobian.yaml", "dtheta_y_dPy_deg_per_bar", [16.7, 19.8, 19.9, -23.8]),
    ("hpn_actuation_jacobian.yaml", "dd2_dPz_mm_per_bar", [0.0, 5.0, 10.0, 15.0]),
    ("hpn_plant.yaml", "arm.axial_stiffness_N_per_mm", [14.7, 0.0, 13.6, 7.95]),
    ("hpn_control.yaml", "pbks.k_min", 0.0),
]


@pytest.mark.parametrize("name, key, value", NON_POSITIVE, ids=[f"{n}:{k}" for n, k, _ in NON_POSITIVE])
def test_non_positive_stiffnesses_and_slopes(tmp_path: Path, name: str, key: str, value) -> None:
    folder = copy_models(tmp_path)
    set_value(folder / name, key, value)
    with pytest.raises(ModelFileError, match="> 0|range") as exc:
        load(folder, name)
    assert_names(exc.value, folder / name, key)


CROSS_FIELD = [  # (file, edited key, value, key the error names)
    ("hpn_arm.yaml", "chambers.p_min_bar", 3.5, "chambers.p_min_bar"),  # p_min > p_max
    ("hpn_arm.yaml", "pra.p_min_MPa", 0.5, "pra.p_min_MPa"),
    ("hpn_arm.yaml", "pra.bias_MPa", 0.6, "pra.bias_MPa"),
    ("hpn_arm.yaml", "pra.stroke_deg", [135.0, -135.0], "pra.stroke_deg"),  # reversed stroke
    ("hpn_arm.yaml", "segments.count", 3, "segments.count"),
    ("hpn_arm.yaml", "segments.count", 4.5, "segments.count"),
    ("hpn_arm.yaml", "chambers.stiffness_reference_bar", 4.0, "chambers.stiffness_reference_bar"),
    ("hpn_plant.yaml", "pra.coulomb_friction_Nm", 0.5, "pra.breakaway_friction_Nm"),
    ("hpn_plant.yaml", "valves.integration_rate_Hz", 650.0, "valves.integration_rate_Hz"),
    ("hpn_plant.yaml", "arm.sub_elements", 4.5, "arm.sub_elements"),
    ("hpn_plant.yaml", "arm.gravity_direction", [0.0, 0.0, 0.0], "arm.gravity_direction"),
    ("delta_omav.yaml", "delta.r_T_m", 0.08, "delta.r_T_m"),  # r_T >= r_B
    ("delta_omav.yaml", "delta.q_min_rad", 2.5, "delta.q_min_rad"),
    ("delta_omav.yaml", "truth.rod_inner_radius_m", 0.004, "truth.rod_inner_radius_m"),
    ("delta_omav.yaml", "vehicle.thrust_polygon_sides", 16.5, "vehicle.thrust_polygon_sides"),
]


@pytest.mark.parametrize("name, key, value, named", CROSS_FIELD, ids=[f"{n}:{k}={v}" for n, k, v, _ in CROSS_FIELD])
def test_cross_field_inconsistencies_name_file_and_key(tmp_path: Path, name: str, key: str, value,
                                                       named: str) -> None:
    folder = copy_models(tmp_path)
    set_value(folder / name, key, value)
    with pytest.raises(ModelFileError) as exc:
        load(folder, name)
    assert_names(exc.value, folder / name, named)


def test_aerial_plant_loader_checks_its_own_keys(tmp_path: Path) -> None:
    folder = copy_models(tmp_path)
    set_value(folder / "delta_omav.yaml", "control.plant_rate_hz", 0.4)  # kHz under _hz
    with pytest.raises(ModelFileError) as exc:
        AerialPlant.from_yaml(folder / "delta_omav.yaml", compiled=False)
    assert_names(exc.value, folder / "delta_omav.yaml", "control.plant_rate_hz")


# ----------------------------------------------------------------------------- control settings replaced in code
@pytest.mark.parametrize("field, value, problem", [
    ("pra_kp", -1.0, "range"), ("period", 0.0, "range"), ("pra_handoff", True, "number"),
    ("arm_kp", np.zeros(5), "shape"), ("arm_ki", np.full(6, np.nan), "finite"), ("rotation_weight", "0.1", "number"),
])
def test_control_params_replace_is_checked(field: str, value, problem: str) -> None:
    with pytest.raises(InputError, match=problem) as exc:
        replace(load_control_params(), **{field: value})
    assert f"'{field}'" in str(exc.value)


def test_nested_control_settings_are_checked() -> None:
    base = load_control_params()
    with pytest.raises(InputError, match="'max_iters'.*whole"):
        replace(base.ik, max_iters=2.5)
    with pytest.raises(InputError, match="'step_size'"):
        replace(base.estimation, step_size=0.0)
    with pytest.raises(InputError, match="'k_min'"):
        replace(base.pbks, k_min=1.5)
    with pytest.raises(InputError, match="'ik'"):
        replace(base, ik=None)


def test_valid_control_replacement_keeps_the_value() -> None:
    base = load_control_params()
    assert replace(base, pra_kp=0.05e6).pra_kp == 0.05e6
    np.testing.assert_array_equal(replace(base).arm_kp, base.arm_kp)
