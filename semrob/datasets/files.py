"""Reading the text of a data file, with the two failures every loader reports the same way."""

from __future__ import annotations

from pathlib import Path

from semrob.errors import DatasetError


def read_text(path: Path | str) -> str:
    """The file's text (UTF-8, a byte-order mark dropped), or a DatasetError naming the file."""
    path = Path(path)
    if path.is_dir():
        raise DatasetError("is a folder, not a file", where=str(path))
    if not path.is_file():
        raise DatasetError("missing file", where=str(path))
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DatasetError(f"not UTF-8 text ({exc.reason} at byte {exc.start})",
                           where=str(path)) from None
