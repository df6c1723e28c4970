"""The root package imports its names on first use (PEP 562, ``nlservo._EXPORTS``).

The book's back-matter pages need only ``nlservo.data`` and ``nlservo.report``; importing them
must not load python-control (about 2 s of each kernel's start), while every public name still
resolves to the object its module defines.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import types

import pytest

import nlservo

STEPS = ("import nlservo", "from nlservo import data", "import nlservo.report", "nlservo.simulate")


@pytest.fixture(scope="module")
def loaded_after() -> dict[str, set[str]]:
    """``sys.modules`` after each of :data:`STEPS`, run in that order in a fresh interpreter."""
    code = "import sys\n" + "".join(f"{s}\nprint(' '.join(sys.modules))\n" for s in STEPS)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    snapshots = out.stdout.splitlines()
    assert len(snapshots) == len(STEPS), out.stderr
    return {s: set(line.split()) for s, line in zip(STEPS, snapshots, strict=True)}


@pytest.mark.parametrize("step", STEPS[:3])
def test_data_and_report_do_not_load_the_engine(loaded_after, step):
    loaded = loaded_after[step]
    assert "nlservo" in loaded
    assert not {"control", "scipy", "matplotlib", "nlservo._simulate"} & loaded


def test_an_engine_name_loads_its_module(loaded_after):
    assert {"nlservo._simulate", "control"} <= loaded_after["nlservo.simulate"]


def test_every_public_name_is_its_modules_object():
    for name, module in nlservo._EXPORTS.items():
        value = getattr(nlservo, name)
        if module == name:  # a subpackage
            assert isinstance(value, types.ModuleType)
            assert value is importlib.import_module(f"nlservo.{name}")
        else:
            assert value is getattr(importlib.import_module(module, "nlservo"), name), name
    assert list(nlservo._EXPORTS) == nlservo.__all__
    assert set(nlservo.__all__) <= set(dir(nlservo))


def test_from_import_star_gives_every_public_name():
    ns: dict[str, object] = {}
    exec("from nlservo import *", ns)
    assert set(nlservo.__all__) <= set(ns)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        nlservo.simulat  # noqa: B018
    assert not hasattr(nlservo, "_not_exported")
