"""Dataset ids and where they live: checked before anything is read or written under Minari's data root.

Minari names a dataset ``(namespace/)name-v(version)`` and keeps it in the folder of that path under its
data root (``<root>/<namespace>/<name>-v<version>/data/``). An id is a path, so it is checked here as one
before it is used:

- it is of Minari's form, with the version in ASCII digits (Minari's pattern takes any Unicode digit,
  so ``x-v٣`` and ``x-v3`` were two datasets of one version);
- it fits a file system: at most :data:`MAX_ID_BYTES` bytes of UTF-8 in all and :data:`MAX_PART_BYTES` a
  part (``"字" * 90 + "-v0"`` is 273 bytes: ``File name too long`` was a 500);
- no part of its namespace is a dataset's folder (``ns/y-v0/inner-v0`` would be written inside dataset
  ``ns/y-v0``, where nobody lists it).

Each refusal is a :class:`app.datasets.DatasetError` naming what is wrong.
"""

from __future__ import annotations

import re
from pathlib import Path

from . import DatasetError, require_minari

#: Bytes of UTF-8 an id may take in all, and each of its parts (a folder name; file systems allow 255).
MAX_ID_BYTES = 200
MAX_PART_BYTES = 100
_VERSION = re.compile(r"-v[0-9]+\Z")
FORM = "(namespace/)name-v(version), such as 'alex/mountain-car-v0'"


def check_id(dataset_id: object) -> str:
    """``dataset_id`` if it is a usable Minari id (the module docstring), else ``DatasetError``."""
    require_minari()
    from minari.dataset.minari_dataset import parse_dataset_id

    if not isinstance(dataset_id, str):
        raise DatasetError(f"a dataset id is a string, not {dataset_id!r}")
    shown = dataset_id if len(dataset_id) <= 80 else dataset_id[:80] + "..."
    size = len(dataset_id.encode("utf-8", "surrogatepass"))
    if size > MAX_ID_BYTES:
        raise DatasetError(f"dataset id {shown!r} is {size} bytes of UTF-8; an id may take at most {MAX_ID_BYTES}")
    long = [p for p in dataset_id.split("/") if len(p.encode("utf-8", "surrogatepass")) > MAX_PART_BYTES]
    if long:
        raise DatasetError(f"dataset id {shown!r} has a part of {len(long[0].encode('utf-8', 'surrogatepass'))} bytes "
                           f"of UTF-8; each part between slashes may take at most {MAX_PART_BYTES}")
    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):  # Minari 0.5.4 takes an id without a version, then fails reading it
        raise DatasetError(f"dataset id {shown!r} is not of Minari's form {FORM}") from None
    if not _VERSION.search(dataset_id):
        raise DatasetError(f"dataset id {shown!r}: its version must be written in the digits 0-9 ({FORM})")
    return dataset_id


def dataset_path(root: Path, dataset_id: str) -> Path:
    """Where dataset ``dataset_id`` (checked: :func:`check_id`) lives under ``root``; ``DatasetError`` if a
    part of its namespace is another dataset's folder. Nothing is created (Minari's own
    ``get_dataset_path`` makes the root as it answers)."""
    path = root.joinpath(*dataset_id.split("/"))
    parts = dataset_id.split("/")[:-1]
    for i in range(1, len(parts) + 1):
        folder = root.joinpath(*parts[:i])
        if (folder / "data").is_dir():
            raise DatasetError(f"dataset id {dataset_id!r} would be inside dataset {'/'.join(parts[:i])!r}'s folder: "
                               "a namespace cannot be a dataset (choose another namespace)")
    return path
