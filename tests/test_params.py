"""qpsoft.params: tagged model files fail with a ModelFileError naming the file and the dotted key."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from qpsoft import params
from qpsoft.errors import ModelFileError
from qpsoft.params import SOURCES, ModelReader, model_path, models_dir, tag
from qpsoft.robots.hpn import load_hpn_params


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
