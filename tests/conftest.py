"""Test set-up shared by every test: the pure packages import straight from src/."""
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
for package in sorted((ROOT / "src").glob("nanopos_*/nanopos_*/__init__.py")):
    path = str(package.parent.parent)
    if path not in sys.path:
        sys.path.insert(0, path)
