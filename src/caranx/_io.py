"""Atomic file output: a file is either complete or absent, never half-written."""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write_text", "load_npz", "save_npz"]


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path`` and move it into place on success.

    On any exception the temporary file is removed and ``path`` is left as it was.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".part")
    try:
        if "b" in mode:
            fh_ctx: IO = os.fdopen(fd, mode)
        else:
            fh_ctx = os.fdopen(fd, mode, encoding="utf-8", newline="")
        with fh_ctx as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path."""
    with atomic_open(path, "w") as fh:
        fh.write(text)
    return Path(path)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def save_npz(
    path: str | Path,
    arrays: Mapping[str, Any],
    meta: Mapping[str, Any],
    *,
    compressed: bool = False,
) -> Path:
    """Write ``arrays`` and a JSON ``meta`` dict to an ``.npz`` file atomically."""
    import numpy as np

    buf = io.BytesIO()
    save = np.savez_compressed if compressed else np.savez
    save(buf, meta=np.array(json.dumps(meta)), **arrays)
    return atomic_write_bytes(path, buf.getvalue())


def load_npz(path: str | Path, keys: Iterable[str] | None, *, what: str) -> tuple[dict, dict]:
    """Read the arrays ``keys`` (``None``: all of them) and the JSON meta dict written by
    :func:`save_npz`.

    Raises
    ------
    ParameterError
        If the file is missing or is not ``what`` (e.g. "a tracking result").
    """
    import numpy as np

    from caranx.errors import ParameterError

    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            names = [k for k in z.files if k != "meta"] if keys is None else list(keys)
            arrays = {k: np.array(z[k]) for k in names}
    except (OSError, KeyError, ValueError) as exc:
        raise ParameterError(f"{str(path)!r} is not {what}: {exc}") from None
    return arrays, meta
