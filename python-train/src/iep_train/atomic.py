"""Writing files so that nothing the user had is lost: every writer of python-train writes to a
temporary file beside the target and renames it over the target only once the write is done."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (hidden, same suffix, so that writers that pick a
    format by suffix still do) to write to; renamed onto ``path`` when the block ends, removed
    if it raises.

    >>> with atomic_path(Path("report.json")) as tmp:  # doctest: +SKIP
    ...     tmp.write_text("{}")
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{path.suffix}")
    try:
        yield tmp
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text(path: Path, text: str) -> None:
    """Writes ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
