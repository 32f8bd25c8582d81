"""Packaging: one import namespace, every subpackage shipped, nothing generic at the top."""

import shutil
import subprocess
import sys
import tomllib
import zipfile

from .conftest import REPO


def _dotted(folder) -> str:
    return ".".join(("traffic3d", *folder.relative_to(REPO).parts))


def test_every_subpackage_is_listed_in_pyproject():
    setuptools = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    found = {
        _dotted(init.parent)
        for top in ("core", "plugins", "schemas")
        for init in (REPO / top).rglob("__init__.py")
    }
    # a folder of data only (the page) is listed as a package of its own with its files
    data_only = listed - found
    assert found <= listed
    assert data_only <= set(setuptools["package-data"])
    for name in data_only:
        folder = REPO.joinpath(*name.split(".")[1:])
        assert folder.is_dir() and not (folder / "__init__.py").exists(), name


def test_the_wheel_puts_everything_under_traffic3d_and_nothing_into_the_checkout(tmp_path):
    # built from a copy, the way a user's `pip install .` builds the checkout
    source = tmp_path / "source"
    source.mkdir()
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):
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
    assert sorted(p.name for p in source.iterdir()) == sorted(
        ["pyproject.toml", "setup.py", "README.md", "core", "plugins", "schemas"]
    ), "the build wrote its scratch (build/, *.egg-info) into the sources"
    (wheel,) = (tmp_path / "wheel").glob("traffic3d-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"traffic3d"}
    assert "traffic3d/core/cli.py" in names and "traffic3d/schemas/arrow.py" in names
    assert not any(n.startswith("traffic3d/__init__") for n in names)  # a namespace package
    assert {"traffic3d/core/serve/static/index.html", "traffic3d/core/serve/static/labeller.html"} <= set(
        names
    )
