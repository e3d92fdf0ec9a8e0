"""Lets a script under scripts/ import the project's packages straight from src/ (no build
needed for the pure ones): ``import bootstrap`` first, then the project's imports.

``ROOT`` is the repository's root, ``runs_dir(name)`` the default output folder of a script.
"""
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent

for _package in sorted((ROOT / "src").glob("nanopos_*/nanopos_*/__init__.py")):
    _path = str(_package.parent.parent)
    if _path not in sys.path:
        sys.path.insert(0, _path)
_scripts = str(ROOT / "scripts")
if _scripts not in sys.path:
    sys.path.insert(0, _scripts)


def runs_dir(name: str) -> pathlib.Path:
    """``runs/<name>``: where a script writes its figures and tables unless told otherwise."""
    return ROOT / "runs" / name
