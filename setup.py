"""Keeps a build's scratch out of the checkout: `pip install .` would otherwise write `build/`
and `traffic3d.egg-info/` beside the sources. Everything else is in pyproject.toml."""

import tempfile

from setuptools import setup

_scratch = tempfile.TemporaryDirectory(prefix="traffic3d-build-")  # removed when the build ends
setup(options={"build": {"build_base": _scratch.name}, "egg_info": {"egg_base": _scratch.name}})
