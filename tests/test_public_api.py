"""The public names: every module states them in ``__all__`` (the API
reference, ``make docs``, documents exactly those), and each one exists."""

import importlib
import pkgutil

import pytest

import drake_tactile

#: Modules that are entry points or helpers of the command line, not API.
NOT_API = {
    "drake_tactile",
    "drake_tactile.cli",
    "drake_tactile.plots",
    "drake_tactile.show",
    "drake_tactile.robots",
    "drake_tactile.systems",
    "drake_tactile.control",
    "drake_tactile.robots.cylinder",
    "drake_tactile.robots.pr2",
}

MODULES = sorted(
    m.name for m in pkgutil.walk_packages(drake_tactile.__path__, "drake_tactile.")
)


@pytest.mark.parametrize("name", MODULES)
def test_every_public_name_exists(name):
    module = importlib.import_module(name)
    names = getattr(module, "__all__", None)
    assert names or name in NOT_API, f"{name} has no __all__"
    missing = [n for n in names or () if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ names what it lacks: {missing}"


def test_the_version_is_the_packages():
    from importlib.metadata import version

    assert drake_tactile.__version__ == version("drake-tactile")
