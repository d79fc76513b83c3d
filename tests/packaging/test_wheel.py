"""A non-editable install ships the bundled model: build the wheel, install it in a fresh venv, find the model."""

import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_the_wheel_carries_the_bundled_model_and_an_install_finds_it(tmp_path):
    # Build from a copy of what the wheel is made of, so that setuptools' build/ folder never lands in the checkout.
    source = tmp_path / "source"
    for name in ("core", "graphseam_gui", "resources"):
        shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("main.py", "pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, source / name)
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(wheels), str(source)], check=True, capture_output=True, cwd=tmp_path)
    wheel = next(wheels.glob("graphseam-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"resources/models/default/model.json", "resources/models/default/weights.pt",
            "resources/first_launch/female_generic_10k.obj", "resources/first_launch/PROVENANCE.md"} <= names
    assert not any(n.startswith(("tests/", "bench/")) for n in names)

    # A fresh venv that sees the installed dependencies (numpy, torch...) but installs GraphSeam from the wheel.
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(system_site_packages=True, with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q", str(wheel)],
                   check=True, capture_output=True)
    probe = ("import core.resources as r; d = r.bundled_model_dir(); "
             "print(r.__file__); print(d); print((d / 'model.json').is_file() and (d / 'weights.pt').is_file() "
             "and r.first_launch_mesh().is_file())")
    out = subprocess.run([str(python), "-c", probe], check=True, capture_output=True, text=True,
                         cwd=tmp_path).stdout.split("\n")
    assert out[0].startswith(str(env_dir)), "the wheel's core must be the one imported, not the checkout's"
    assert out[1].startswith(str(env_dir)) and out[2] == "True"
