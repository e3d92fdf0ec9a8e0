"""Where the project's files are (pure, standard library only: the CLI and the launcher's
environment need it before any heavy import)."""
from __future__ import annotations

import os
import pathlib

__all__ = ["config_dir"]


def config_dir() -> pathlib.Path:
    """The project's ``config/`` folder: ``$NANOPOS_CONFIG``, else found above this source file."""
    if os.environ.get("NANOPOS_CONFIG"):
        return pathlib.Path(os.environ["NANOPOS_CONFIG"])
    for parent in pathlib.Path(__file__).resolve().parents:
        if (parent / "config" / "plants").is_dir():
            return parent / "config"
    raise FileNotFoundError("no config/plants folder found; set NANOPOS_CONFIG")
