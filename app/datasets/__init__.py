"""Demonstrations as Minari datasets: a world's record exported, and learners taught from any dataset.

Minari (the Farama Foundation's successor of D4RL) is the field's format for Gymnasium-style episodes:
per episode ``observations`` (one more row than actions: the last is where the episode ended),
``actions``, ``rewards``, ``terminations``, ``truncations`` and ``infos``, with the dataset's spaces and
metadata. Here:

- :mod:`.export`: a world's recorded episodes (from the store) as a dataset, one Minari episode per
  recorded episode (:func:`export_world`);
- :mod:`.teach`: fresh learners taught from every episode of a dataset, ours or anyone's (one made with
  Minari's ``DataCollector`` over a Gymnasium environment) (:func:`teach_dataset`);
- :mod:`.spaces`: how a kind's signals and learners become the dataset's spaces, and back;
- :mod:`.cli`: ``alex-dataset export`` and ``alex-dataset teach``.

Minari is an optional dependency (``pip install -e ".[datasets]"``: minari with its HDF5 storage); without
it every entry point says how to install it (:func:`require_minari`). Where datasets live: Minari's data
root, ``MINARI_DATASETS_PATH`` or ``~/.minari/datasets``, or a directory given (:func:`data_root`).
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

INSTALL = 'pip install -e ".[datasets]"'


class DatasetError(ValueError):
    """A dataset that cannot be made or read as asked: the message says what is wrong; nothing was written."""


class DatasetExists(DatasetError):
    """A dataset of that id is already there (Minari never overwrites one)."""


class NothingToExport(DatasetError):
    """The world has no recorded episode (nothing taught yet, or all discarded)."""


class MissingDataset(DatasetError):
    """No dataset of that id under the data root."""


class MinariMissing(DatasetError):
    """Minari is not installed."""


def require_minari() -> ModuleType:
    """The ``minari`` module, or :class:`MinariMissing` saying how to install it."""
    try:
        import minari
    except ImportError:
        raise MinariMissing(f"datasets need Minari, an optional dependency: {INSTALL} "
                            "(installs minari, h5py and typer, about 13 MB)") from None
    return minari


_root_lock = threading.RLock()


@contextlib.contextmanager
def data_root(directory: str | os.PathLike[str] | None) -> Iterator[Path]:
    """Minari's data root for the block: ``directory`` if given (Minari reads it from
    ``MINARI_DATASETS_PATH`` only, so it is set for the block and put back after; one block at a time in a
    process), else the one configured. Yields the root."""
    with _root_lock:
        before = os.environ.get("MINARI_DATASETS_PATH")
        if directory is not None:
            os.environ["MINARI_DATASETS_PATH"] = str(Path(directory).resolve())
        try:
            # Minari's own default, said here: its get_dataset_path() makes the directory as it answers, and
            # a refused request writes nothing.
            root = os.environ.get("MINARI_DATASETS_PATH") or str(Path.home() / ".minari" / "datasets")
            yield Path(root)
        finally:
            if directory is not None:
                if before is None:
                    os.environ.pop("MINARI_DATASETS_PATH", None)
                else:
                    os.environ["MINARI_DATASETS_PATH"] = before


from .export import Exported, Now, export_world  # noqa: E402
from .teach import Taught, teach_dataset  # noqa: E402

__all__ = ["DatasetError", "DatasetExists", "MissingDataset", "MinariMissing", "NothingToExport", "Exported", "Now",
           "Taught", "data_root",
           "export_world", "require_minari", "teach_dataset"]
