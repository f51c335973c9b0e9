"""What the hindcast readers share: the error, file checks and pandas text chunks.

Chunks hold at most ``chunk_size`` records, so memory does not grow with
the file. Errors name the file and, where it can be known, the line.
"""

from __future__ import annotations

import codecs
from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd

DEFAULT_CHUNK = 500_000


class HindcastError(ValueError):
    """A hindcast file is missing, malformed or lacks the columns it needs."""


def check_file(path: Path) -> Path:
    """``path`` as a Path; HindcastError when it is not a file or is empty."""
    path = Path(path)
    if not path.is_file():
        raise HindcastError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise HindcastError(f"{path}: empty file")
    return path


def check_text_file(path: Path, sniff: int = 65536) -> Path:
    """:func:`check_file`, and the start of the file must be UTF-8 text without NUL bytes."""
    path = check_file(path)
    with open(path, "rb") as f:
        head = f.read(sniff)
    nul = head.find(b"\0")
    try:
        codecs.getincrementaldecoder("utf-8")().decode(head, final=len(head) < sniff)
    except UnicodeDecodeError as e:
        nul = e.start if nul < 0 else min(nul, e.start)
    if nul >= 0:
        raise HindcastError(f"{path}: byte {nul}: not a text file (binary data); a text hindcast "
                            f"(SWAN, NDBC, WPTO, CSV) is UTF-8, a binary one is NetCDF (--format netcdf)")
    return path


def _locate(path: Path, token: str, skip: int = 0) -> str:
    """'line N' of the first field equal to ``token`` (for error messages)."""
    with open(path, errors="replace") as f:
        for i, line in enumerate(f, start=1):
            if i > skip and token in line.replace(",", " ").split():
                return f"line {i}"
    return "somewhere"


def text_chunks(path: Path, skip_header: int, **kwargs) -> Iterator[tuple[int, pd.DataFrame]]:
    """pandas text chunks with the file line of each chunk's first row; clear errors."""
    line = skip_header + 1
    try:
        for chunk in pd.read_csv(path, **kwargs):
            yield line, chunk
            line += len(chunk)
    except ValueError as e:
        msg = str(e)
        token = msg.rsplit(":", 1)[-1].strip().strip("'\"") if "could not convert" in msg else ""
        where = _locate(path, token, skip_header) if token else f"after line {line}"
        raise HindcastError(f"{path}: {where}: {msg}") from None
    except pd.errors.ParserError as e:
        raise HindcastError(f"{path}: malformed table after line {line}: {e}") from None
    except UnicodeDecodeError as e:
        raise HindcastError(f"{path}: after line {line}: not UTF-8 text (binary data?): {e.reason}") from None


def require_complete(path: Path, chunk: pd.DataFrame, first_line: int) -> None:
    """A row with fewer fields than the header (a truncated file) is an error."""
    short = chunk.isna().to_numpy().any(axis=1)
    if short.any():
        i = int(np.flatnonzero(short)[0])
        raise HindcastError(f"{path}: line {first_line + i}: fewer fields than the header "
                            f"(truncated file?)")
