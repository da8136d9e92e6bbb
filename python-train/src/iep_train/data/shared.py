"""Meshes made elsewhere (characters, animals, scans, the real bodies), which the repository
never carries: they are read from the shared data folder beside the checkout
(``../shared/data`` from the repository's root), or from ``$IEP_SHARED_DATA`` where set.
docs/DATA.md says what each is and where it comes from."""

from __future__ import annotations

import os
from pathlib import Path

#: The repository's root (python-train is installed from it, editable).
ROOT = Path(__file__).resolve().parents[4]


def shared_data() -> Path:
    """The shared data folder: ``$IEP_SHARED_DATA``, else ``../shared/data`` beside the
    repository (it may be absent)."""
    where = os.environ.get("IEP_SHARED_DATA")
    return Path(where) if where else ROOT.parent / "shared" / "data"


def shared_file(relative: str) -> Path:
    """The file ``relative`` of the shared data folder, or :class:`FileNotFoundError` naming
    the path looked at and how to give another."""
    path = shared_data() / relative
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} is absent: meshes made elsewhere are not in the repository; they are read "
            "from the shared data folder beside it (../shared/data), or from $IEP_SHARED_DATA"
        )
    return path
