"""The package faces and the layers: each face exports what it lists, and the contact laws,
the walls and the file writers see of the engine its constants module only."""

import importlib
import subprocess
import sys

import pytest


@pytest.mark.parametrize("package", ["demcal.engine", "demcal.contact", "demcal.geometry",
                                     "demcal.io", "demcal.experiments", "demcal.calibration"])
def test_every_name_a_face_lists_is_there_and_documented(package):
    face = importlib.import_module(package)
    assert face.__all__
    for name in face.__all__:
        obj = getattr(face, name)
        assert obj is not None
        if package in ("demcal.engine", "demcal.contact", "demcal.geometry", "demcal.io"):
            assert name in face.__doc__, f"{package}.{name} is not in its docstring"


def test_contact_geometry_and_io_import_of_the_engine_its_layout_only():
    code = ("import sys\n"
            "import demcal.contact, demcal.geometry, demcal.io.tables, demcal.io.vtk\n"
            "print(sorted(m for m in sys.modules if m.startswith('demcal.engine.')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "['demcal.engine.layout']"
