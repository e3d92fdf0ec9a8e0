"""The house: imports run one way between the packages (docs/architecture.md), and every
package's package.xml declares the project packages it imports, so that colcon and rosdep see
the same graph as Python."""
import ast
import pathlib
import xml.etree.ElementTree as ElementTree

import pytest

SRC = pathlib.Path(__file__).resolve().parent.parent / "src"
# floor of each package: a package may import only packages on lower floors
FLOORS = {"nanopos_interfaces": 0, "nanopos_common": 1, "nanopos_plant": 2,
          "nanopos_estimator": 3, "nanopos_controller": 3, "nanopos_rig": 4,
          "nanopos_bringup": 5}


def _imported_packages(package: str) -> dict[str, set[str]]:
    """Each project package ``package`` imports, with the files that import it."""
    found: dict[str, set[str]] = {}
    for path in sorted((SRC / package / package).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top in FLOORS and top != package:
                    found.setdefault(top, set()).add(path.name)
    return found


def test_every_package_has_a_floor():
    packages = {p.name for p in SRC.iterdir() if (p / "package.xml").is_file()}
    assert packages == set(FLOORS)


@pytest.mark.parametrize("package", [p for p in FLOORS if p != "nanopos_interfaces"])
def test_imports_run_down_only(package):
    upward = {other: sorted(files) for other, files in _imported_packages(package).items()
              if FLOORS[other] >= FLOORS[package]}
    assert not upward, f"{package} imports packages on its floor or above: {upward}"


@pytest.mark.parametrize("package", [p for p in FLOORS if p != "nanopos_interfaces"])
def test_package_xml_declares_what_the_package_imports(package):
    root = ElementTree.parse(SRC / package / "package.xml").getroot()
    declared = {e.text for e in root if e.tag.endswith("depend")}
    missing = sorted(set(_imported_packages(package)) - declared)
    assert not missing, f"{package}/package.xml does not declare {missing}"
