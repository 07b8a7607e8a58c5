"""The subpackages whose ``__all__`` names modules name every public module they hold."""

import importlib
import pkgutil

import pytest

import sfc_pin

#: The subpackages that are families of modules (the others name classes and functions).
MODULE_FAMILIES = ("app", "control", "fuzzy", "model", "runs", "simulation", "viz")


@pytest.mark.parametrize("name", MODULE_FAMILIES)
def test_a_family_names_each_of_its_modules(name):
    """__all__ is the sorted list of the subpackage's modules and subpackages whose name has
    no leading underscore, read from the files, not imported."""
    package = importlib.import_module(f"sfc_pin.{name}")
    found = sorted(m.name for m in pkgutil.iter_modules(package.__path__)
                   if not m.name.startswith("_"))
    assert found and package.__all__ == found


def test_the_families_are_the_subpackages_that_list_modules():
    """Every subpackage either is listed above or names no module of its own in __all__."""
    for info in pkgutil.iter_modules(sfc_pin.__path__):
        if not info.ispkg or info.name in MODULE_FAMILIES:
            continue
        package = importlib.import_module(f"sfc_pin.{info.name}")
        own = {m.name for m in pkgutil.iter_modules(package.__path__)}
        assert not own & set(package.__all__), info.name
