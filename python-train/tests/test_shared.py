"""The shared data folder: found from $IEP_SHARED_DATA or beside the checkout, and a missing
file named in its error."""

from pathlib import Path

import pytest

from iep_train.data import shared


def test_a_file_is_found_where_the_variable_points(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "real").mkdir()
    (tmp_path / "real" / "x.obj").write_text("v 0 0 0\n")
    monkeypatch.setenv("IEP_SHARED_DATA", str(tmp_path))
    assert shared.shared_file("real/x.obj") == tmp_path / "real" / "x.obj"


def test_a_missing_file_is_named_with_where_it_was_looked_for(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("IEP_SHARED_DATA", str(tmp_path))
    with pytest.raises(FileNotFoundError, match=r"real/y\.obj is absent.*IEP_SHARED_DATA"):
        shared.shared_file("real/y.obj")


def test_without_the_variable_it_is_beside_the_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("IEP_SHARED_DATA", raising=False)
    assert shared.shared_data() == shared.ROOT.parent / "shared" / "data"
    assert (shared.ROOT / "python-train" / "pyproject.toml").is_file()
