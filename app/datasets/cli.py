"""``alex-dataset``: a world's record as a Minari dataset, and learners taught from one.

    alex-dataset export --db PATH --world ID DATASET_ID [--dir DIR]
    alex-dataset teach DATASET_ID --out FILE [--dir DIR] [--seed N]
    alex-dataset list [--dir DIR]

``export`` reads the server's SQLite database (it may be running: SQLite lets a reader in beside it; what
the server has not flushed yet, at most a quarter second, is not in it). ``teach`` writes ``{learner:
snapshot}`` as JSON, each one what ``PUT /api/worlds/{id}/learners/{name}/snapshot`` takes. A refused
command prints what is wrong and exits with 2, writing nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sqlite3
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from . import DatasetError, data_root, export_world, require_minari, teach_dataset
from .export import sweep_partials


def check_database(path: str) -> None:
    """``DatasetError`` unless ``path`` is a server's database (read only: a wrong file is left as it was)."""
    if not Path(path).is_file():
        raise DatasetError(f"no database at {path}")
    try:
        with contextlib.closing(sqlite3.connect(f"{Path(path).resolve().as_uri()}?mode=ro", uri=True)) as db:
            tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    except sqlite3.DatabaseError as e:
        raise DatasetError(f"{path} is not a SQLite database ({e})") from None
    if not {"worlds", "steps"} <= tables:
        raise DatasetError(f"{path} is not an ALEX server's database (it has no worlds and steps tables)")


def _export(args: argparse.Namespace) -> str:
    from ..store import Store

    check_database(args.db)
    store = Store(args.db)
    try:
        out = export_world(store, args.world, args.dataset_id, args.dir)
    finally:
        store.close()
    return (f"exported world {args.world}: dataset {out.dataset_id}, {out.episodes} episodes, {out.steps} steps\n"
            f"  at {out.path}")


def _teach(args: argparse.Namespace) -> str:
    out = Path(args.out)
    if not out.parent.is_dir():
        raise DatasetError(f"--out {args.out}: no directory {out.parent} to write it in")
    taught = teach_dataset(args.dataset_id, args.dir, seed=args.seed)
    # Written whole or not at all: a temporary file beside it, renamed.
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.")
    with os.fdopen(fd, "w") as f:
        json.dump(taught.snapshots(), f)
    os.replace(tmp, out)
    names = f"the names of kind {taught.kind!r}" if taught.kind else "generic names"
    lines = [f"taught from {args.dataset_id}: {taught.episodes} episodes, {taught.steps} steps ({names})"]
    for name, learner in taught.learners.items():
        lines.append(f"  {name}: {len(learner.agents)} Context agents from {taught.labels[name]} labelled steps")
    lines.append(f"  snapshots written to {out}")
    return "\n".join(lines)


def _list(args: argparse.Namespace) -> str:
    minari = require_minari()
    with data_root(args.dir) as root:
        sweep_partials(root)  # what an export killed while it wrote left behind
        found = sorted(minari.list_local_datasets()) if root.exists() else []
    return "\n".join([f"datasets under {root}:", *(f"  {d}" for d in found)] if found else [f"no dataset under {root}"])


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="alex-dataset", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("export", help="a world's recorded episodes as a Minari dataset")
    ex.add_argument("--db", required=True, help="the server's SQLite database (ALEX_DB)")
    ex.add_argument("--world", required=True, help="the world's id")
    ex.add_argument("dataset_id", help="Minari's (namespace/)name-v(version), such as alex/car-v0")
    te = sub.add_parser("teach", help="fresh learners taught from every episode of a Minari dataset")
    te.add_argument("dataset_id")
    te.add_argument("--out", required=True, help="the JSON file of {learner: snapshot} to write")
    te.add_argument("--seed", type=int, default=0, help="seed of learners the dataset does not carry")
    ls = sub.add_parser("list", help="the datasets under the data root")
    for p in (ex, te, ls):
        p.add_argument("--dir", help="Minari's data root (default: MINARI_DATASETS_PATH, or ~/.minari/datasets)")
    args = parser.parse_args(argv)
    try:
        print({"export": _export, "teach": _teach, "list": _list}[args.command](args))
    except DatasetError as e:
        print(f"alex-dataset {args.command}: {e}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
