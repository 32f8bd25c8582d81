"""Packaging: one import namespace, every subpackage shipped, nothing generic at the top."""

import shutil
import subprocess
import sys
import tomllib
import zipfile

from .conftest import REPO


def test_every_subpackage_is_listed_in_pyproject():
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = set()
    for top in ("core", "plugins", "schemas"):
        for init in (REPO / top).rglob("__init__.py"):
            parts = init.parent.relative_to(REPO).parts
            found.add(".".join(("traffic3d", *parts)))
    assert found == listed


def test_the_wheel_puts_everything_under_traffic3d(tmp_path):
    # built from a copy, so that the build's own build/ and *.egg-info stay out of the checkout
    source = tmp_path / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (REPO / name).is_file():
            shutil.copy(REPO / name, source / name)
    for top in ("core", "plugins", "schemas"):
        shutil.copytree(REPO / top, source / top, ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(source),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path / "wheel"),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = (tmp_path / "wheel").glob("traffic3d-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"traffic3d"}
    assert "traffic3d/core/cli.py" in names and "traffic3d/schemas/arrow.py" in names
    assert not any(n.startswith("traffic3d/__init__") for n in names)  # a namespace package
