"""The wheel carries everything a user needs: built from the repository and installed non-editable in
a fresh virtual environment, it runs ``qpsoft info`` and a short closed-loop regulation from a
working directory outside the repository.

The fresh environment takes the dependencies from the running one (a ``.pth`` file adds its
site-packages behind the environment's own), so nothing is downloaded; the checks assert that the
``qpsoft`` imported there is the wheel's.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BUILD_INPUTS = ("pyproject.toml", "README.md", "qpsoft", "models")

pytestmark = pytest.mark.slow

# a few control cycles of the `full` preset on the nominal plant, from the vented state to the initial
# pose of the model file; prints the true position errors [mm] per cycle
REGULATION = """
import json, qpsoft
from qpsoft import lie
arm = qpsoft.HPNArm.from_yaml()
plant = qpsoft.make_plant("nominal")
plant.reset()
controller = qpsoft.SoftArmController(arm)
controller.reset()
trace = qpsoft.run_closed_loop(controller, plant, lie.pose_from_user(arm.params.initial_user_pose), 0.5)
print(json.dumps({"qpsoft": qpsoft.__file__, "err_pos_mm": trace.err_pos_mm.tolist()}))
"""


def _run(cmd: list[str], cwd: Path, timeout: float = 120.0) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "QPSOFT_MODELS", "PYTHONHOME")}
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}"
    return done.stdout


def _builds_without_isolation() -> bool:
    """True when the running environment has a setuptools that builds wheels (>= 70.1, or >= 68 with
    ``wheel``): the build then needs no isolated environment and no package index."""
    if importlib.util.find_spec("setuptools") is None:
        return False
    from importlib.metadata import version

    major, minor = (int(part) for part in version("setuptools").split(".")[:2])
    has_wheel = importlib.util.find_spec("wheel") is not None
    return (major, minor) >= (70, 1) or ((major, minor) >= (68, 0) and has_wheel)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A wheel built from a copy of the repository's build inputs (the checkout stays clean)."""
    src, dist = tmp_path_factory.mktemp("src"), tmp_path_factory.mktemp("dist")
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", "*.so", "*.egg-info")
    for name in BUILD_INPUTS:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, ignore=skip)
        else:
            shutil.copy2(REPO / name, src / name)
    isolation = ["--no-build-isolation"] if _builds_without_isolation() else []
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-w", str(dist), str(src)], src,
         timeout=300.0)
    (found,) = dist.glob("qpsoft-*.whl")
    return found


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh environment with the wheel installed non-editable; returns its folder."""
    root = tmp_path_factory.mktemp("venv")
    _run([sys.executable, "-m", "venv", "--without-pip", str(root)], root)
    purelib = Path(sysconfig.get_path("purelib", vars={"base": str(root), "platbase": str(root)}))
    # addsitedir (not a plain path line) so the running environment's own .pth files take effect too
    running = [p for p in site.getsitepackages() if Path(p).is_dir()]
    (purelib / "running_environment.pth").write_text(
        "".join(f"import site; site.addsitedir({p!r})\n" for p in running), encoding="utf-8")
    _run([sys.executable, "-m", "pip", "--python", str(root / "bin" / "python"), "install", "--no-deps",
          "--no-index", str(wheel)], root)
    return root


def test_pyproject_lists_every_package() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    packages = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "qpsoft").rglob("__init__.py")}
    assert set(config["packages"]) == packages | {"qpsoft.models"}, (
        f"[tool.setuptools] packages in pyproject.toml should be {sorted(packages | {'qpsoft.models'})}")
    assert config["package-dir"] == {"qpsoft.models": "models"}


def test_the_wheel_holds_every_module_and_model_file(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {p.relative_to(REPO).as_posix() for p in (REPO / "qpsoft").rglob("*.py")}
    models = {f"qpsoft/models/{p.name}" for p in (REPO / "models").iterdir()
              if p.suffix in (".yaml", ".urdf")}
    assert "qpsoft/models/hpn_arm.yaml" in models
    missing = sorted((modules | models | {"qpsoft/py.typed"}) - names)
    assert not missing, f"the wheel lacks {missing}: list new subpackages under [tool.setuptools] packages"


def test_installed_wheel_runs_info_with_its_own_models(venv: Path, tmp_path: Path) -> None:
    info = json.loads(_run([str(venv / "bin" / "qpsoft"), "info", "--json"], tmp_path))
    models_dir = Path(info["models_dir"])
    assert models_dir.is_relative_to(venv) and models_dir.parts[-2:] == ("qpsoft", "models"), models_dir
    assert {"hpn_arm.yaml", "hpn_plant.yaml", "hpn_control.yaml", "delta_omav.yaml"} <= set(info["models"])
    assert "daqp" in info["qp_solvers"]


def test_installed_wheel_regulates_the_nominal_plant(venv: Path, tmp_path: Path) -> None:
    out = json.loads(_run([str(venv / "bin" / "python"), "-c", REGULATION], tmp_path).splitlines()[-1])
    assert Path(out["qpsoft"]).is_relative_to(venv), f"imported {out['qpsoft']}, not the wheel's qpsoft"
    err = out["err_pos_mm"]
    assert len(err) == 5 and err[-1] < 0.8 * err[0] and all(b < a for a, b in zip(err, err[1:])), err
