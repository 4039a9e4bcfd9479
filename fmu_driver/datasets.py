"""Where the shared (not redistributed) data sets live: ``$FMU_DRIVER_DATA`` or ``../shared/data``.

The project does not ship third-party data. The Zaal et al. (2009a) tables and the AE2224-I
measurements are read from the shared data folder beside the checkout, or from the folder
named by the environment variable ``FMU_DRIVER_DATA``.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import DataError

_BESIDE_CHECKOUT = Path(__file__).resolve().parents[2] / "shared" / "data"


def data_dir() -> Path:
    """The shared data folder (``$FMU_DRIVER_DATA`` wins over ``../shared/data``)."""
    env = os.environ.get("FMU_DRIVER_DATA")
    return Path(env) if env else _BESIDE_CHECKOUT


def data_file(name: str) -> Path:
    """Path of ``name`` in the shared data folder; one clear line if it is not there."""
    path = data_dir() / name
    if not path.exists():
        raise DataError(f"{path}: not found; the shared data folder is expected at "
                        f"{_BESIDE_CHECKOUT} (beside the checkout) or named by FMU_DRIVER_DATA")
    return path
