"""Test set-up shared by every test: the pure packages import straight from src/."""
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
for package in ("nanopos_common", "nanopos_plant", "nanopos_controller", "nanopos_estimator", "nanopos_bringup"):
    path = str(ROOT / "src" / package)
    if path not in sys.path:
        sys.path.insert(0, path)
