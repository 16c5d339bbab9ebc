"""Persistence in SQLite: worlds, learner snapshots and every recorded step survive a restart.

The database runs in WAL mode. Records never wait for snapshots: a background thread flushes every
:data:`FLUSH_S` seconds, one transaction per batch, the new step records of every world (and what changed
of them: mode, steps, simulation, endings), so a ``kill -9`` loses at most the last quarter second of
what was acknowledged, however large the learners. Each world's steps are numbered (``seq``) from 0 for
its life.

The learners' snapshots (costly: every agent) are written apart, by a second thread
(:meth:`Store.start`'s ``save``, which the worlds' owners answer: :meth:`app.ownership.recording.Recording.save_learners`),
each with ``upto``, the ``seq`` of the first record its learners have not learned from. At a restart the
learners are their snapshot and then every record from ``upto`` on, learned again in order (what the
learners did with them is deterministic), so a snapshot written less often than the records loses
nothing the records hold. An 18,000-agent learner takes half a second to write: when snapshots went with
the records in one transaction, 21-42 acknowledged steps up to 2.9 s old were lost at each ``kill -9``.

Each step also carries, in columns of its own (so that a world's episodes are summed by the database, not
by reading every record), its episode (:meth:`app.ownership.owner.WorldOwner.end_episode`), whether a tutor acted
and the mode it was taken in. A database from before these columns gets them at opening, filled from the
records.

**A database removed or replaced under a running server.** SQLite keeps writing to the file it has open,
even when that file is no longer at its path: what it acknowledged would be gone at the next start. So the
store checks, before every write and whenever it is asked whether it can write (:meth:`Store.failing`),
that the file at its path is the one it opened. If it is not, the store reports failing (the API's 503,
with the reason), refuses every write (the batches wait in memory, as for a read-only database), and at
every probe (:data:`PROBE_S`) tries to put its database back: when nothing is at the path any more, it
writes a copy of the file it still has open there (SQLite's backup API: everything acknowledged before the
removal), reopens it and carries on, the waiting batches going with the next flush. Another file at the
path is never overwritten: the store waits until it is moved away (a clean stop then saves its copy
beside it, as ``<path>.kept-<time>``). To start afresh, stop the server before removing the database.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from .worlds.step import Step

FLUSH_S = 0.25
#: How often the snapshot thread asks the worlds whether their learners are due to be saved.
SNAPSHOT_PASS_S = 0.5
#: A snapshot's agents are encoded this many at a time: each piece holds the interpreter's lock for a few
#: milliseconds (one ``json.dumps`` of 18,000 agents held it half a second, the records' flush waiting).
ENCODE_AGENTS = 1000
#: While writes fail, how often :meth:`Store.failing` tries one again (a fixed disk is found within it).
PROBE_S = 1.0
log = logging.getLogger(__name__)


class StoreFailing(RuntimeError):
    """The database cannot be written: what a request would change would not be kept (the API's 503)."""

SCHEMA = """
CREATE TABLE IF NOT EXISTS worlds (
    id TEXT PRIMARY KEY, kind TEXT NOT NULL, seed INTEGER NOT NULL, realtime INTEGER NOT NULL,
    mode TEXT NOT NULL, steps INTEGER NOT NULL, env TEXT, created REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS snapshots (
    world_id TEXT NOT NULL REFERENCES worlds(id) ON DELETE CASCADE, learner TEXT NOT NULL,
    snapshot TEXT NOT NULL, PRIMARY KEY (world_id, learner)
);
CREATE TABLE IF NOT EXISTS steps (
    world_id TEXT NOT NULL REFERENCES worlds(id) ON DELETE CASCADE, seq INTEGER NOT NULL,
    record TEXT NOT NULL, PRIMARY KEY (world_id, seq)
);
CREATE TABLE IF NOT EXISTS endings (
    world_id TEXT NOT NULL REFERENCES worlds(id) ON DELETE CASCADE, episode INTEGER NOT NULL,
    observations TEXT NOT NULL, PRIMARY KEY (world_id, episode)
);
"""
#: Columns of ``steps`` added since the first schema, with what fills them in an older database.
STEP_COLUMNS = {
    "episode": ("INTEGER NOT NULL DEFAULT 0", "COALESCE(json_extract(record, '$.episode'), 0)"),
    "tutored": ("INTEGER NOT NULL DEFAULT 0",
                "EXISTS (SELECT 1 FROM json_each(record, '$.tutor') WHERE json_each.type != 'null')"),
    "mode": ("TEXT", "json_extract(record, '$.mode')"),
}


@dataclass
class Batch:
    """What one world hands to a flush: its new records, and its mode, step count and simulation if they
    changed (:mod:`app.ownership.batching`). Its learners' snapshots go apart (:meth:`Store.write_snapshots`)."""

    world_id: str
    first_seq: int
    records: list[Step]
    mode: str | None = None
    steps: int | None = None
    env: dict[str, Any] | None = None
    #: Episodes that ended, with the observations they ended on (what their last record led to).
    endings: list[tuple[int, dict[str, float]]] = field(default_factory=list)
    #: Records written before, again (completed since: a real-time decision's outcome), by ``seq``.
    rewrites: list[tuple[int, Step]] = field(default_factory=list)


@dataclass
class SavedWorld:
    """A world as found in the database at start-up."""

    id: str
    kind: str
    seed: int
    realtime: bool
    mode: str
    steps: int
    env: dict[str, Any] | None
    snapshots: dict[str, dict[str, Any]]
    next_seq: int
    devices: bool = False
    #: Steps its record holds (fewer than ``next_seq`` once episodes were discarded).
    records: int = 0
    marks: dict[str, Any] | None = None
    #: Per learner, the ``seq`` of the first record its snapshot has not learned from (``None``: a
    #: snapshot from before this was kept, which holds everything: nothing is learned again).
    uptos: dict[str, int | None] = field(default_factory=dict)


def _file_identity(path: str) -> tuple[int, int] | None:
    """Which file is at ``path`` (device and inode); ``None``: none is."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return st.st_dev, st.st_ino


class Store:
    """One SQLite database; thread-safe (one connection, one lock). ``clock`` (monotonic seconds) paces
    the probes of a database that cannot be written."""

    def __init__(self, path: str, clock: Callable[[], float] = time.monotonic) -> None:
        self.path = path
        self.clock = clock
        self._lock = threading.Lock()
        # Reentrant, and always taken before any world's lock (the flusher holds it while it collects).
        self._flush_lock = threading.RLock()
        with self._lock:
            self._db = self._open(path)
            self._add_columns()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._saver: threading.Thread | None = None
        self._save: Callable[[bool], None] | None = None
        #: Why the last write failed (``None``: it went through), and when writing was last tried.
        self._failure: str | None = None
        self._tried = 0.0
        #: Whether the file at the path is not the one open (said once in the log, until it is back).
        self._lost = False
        #: Per (world, learner): the memory of demonstrations last encoded and its JSON (:meth:`_encoded`).
        self._memories: dict[tuple[str, str], tuple[Any, str]] = {}
        self._probe()

    def _open(self, path: str) -> sqlite3.Connection:
        db = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")
        db.execute("PRAGMA foreign_keys=ON")
        db.executescript(SCHEMA)
        #: The file this connection has open (``None`` in memory): what must still be at the path.
        self._identity = None if path == ":memory:" else _file_identity(path)
        return db

    def _add_columns(self) -> None:
        """Columns added since a database was made: filled for what it already holds."""
        worlds = {row[1] for row in self._db.execute("PRAGMA table_info(worlds)")}
        if "devices" not in worlds:  # every world of an older database learns in the server's process
            self._db.execute("ALTER TABLE worlds ADD COLUMN devices INTEGER NOT NULL DEFAULT 0")
        if "marks" not in worlds:  # an older database kept no marks: its worlds start with none
            self._db.execute("ALTER TABLE worlds ADD COLUMN marks TEXT")
        snapshots = {row[1] for row in self._db.execute("PRAGMA table_info(snapshots)")}
        if "upto" not in snapshots:  # an older database's snapshots were written with every record
            self._db.execute("ALTER TABLE snapshots ADD COLUMN upto INTEGER")
        have = {row[1] for row in self._db.execute("PRAGMA table_info(steps)")}
        for name, (decl, fill) in STEP_COLUMNS.items():
            if name not in have:
                self._db.execute(f"ALTER TABLE steps ADD COLUMN {name} {decl}")
                self._db.execute(f"UPDATE steps SET {name} = {fill}")
        self._db.execute("CREATE INDEX IF NOT EXISTS steps_episode ON steps (world_id, episode)")

    # -- health -----------------------------------------------------------------------------------------

    def failing(self) -> str | None:
        """Why the database cannot be written now (``None``: it can). While it cannot, a small write is
        tried again at most every :data:`PROBE_S` seconds, so that a fixed disk is noticed (and a removed
        database is written back: the module docstring)."""
        if self._failure is None and self._moved() is not None:
            with contextlib.suppress(StoreFailing), self._writing():
                pass  # a write that finds it: the failure said, the time of the try kept
        elif self._failure is not None and self.clock() - self._tried >= PROBE_S:
            self._probe()
        return self._failure

    def _moved(self) -> str | None:
        """How the file at the path is not the one open, if it is not: ``"removed"``, ``"replaced"``."""
        if self._identity is None:
            return None
        now = _file_identity(self.path)
        return None if now == self._identity else "removed" if now is None else "replaced"

    def _probe(self) -> None:
        """A real, committed write that changes nothing we keep: the database header's ``user_version``;
        first, a database no longer at its path is put back if it can be."""
        with self._lock:
            if self._moved() == "removed":
                with contextlib.suppress(sqlite3.Error, OSError):
                    self._put_back(self.path)
        with contextlib.suppress(StoreFailing), self._writing():
            db = self._db
            (v,) = db.execute("PRAGMA user_version").fetchone()
            db.execute("BEGIN IMMEDIATE")
            try:
                db.execute(f"PRAGMA user_version = {(int(v) + 1) % 1000}")
                db.execute("COMMIT")
            finally:
                if db.in_transaction:
                    db.execute("ROLLBACK")

    @contextlib.contextmanager
    def _writing(self) -> Iterator[None]:
        """One write under the lock: its failure is remembered (and raised as :class:`StoreFailing`), its
        success clears the last one. Nothing is written to a file that is no longer at the path."""
        with self._lock:
            moved = self._moved()
            if moved is not None:  # not a try: the probe's pace is kept from when it was found
                self._failure = (f"the database {self.path} cannot be written: the file was {moved} while the "
                                 "server had it open; nothing is written until the server's own is back there"
                                 + (" (move the other file away)" if moved == "replaced" else ""))
                if not self._lost:
                    log.error("%s; what was acknowledged is kept and written back as soon as it can be",
                              self._failure)
                    self._tried = self.clock()
                self._lost = True
                raise StoreFailing(self._failure)
            self._tried = self.clock()
            try:
                yield
            except sqlite3.Error as e:
                self._failure = f"the database {self.path} cannot be written ({type(e).__name__}: {e})"
                raise StoreFailing(self._failure) from e
            self._failure = None

    def _put_back(self, target: str) -> None:
        """Under the lock: a copy of the open database (read from the file still open, wherever its path
        went) written to ``target``, which then becomes the store's database. ``sqlite3.Error`` or
        ``OSError`` (the folder is gone too, the disk is full): nothing changed, tried again later."""
        folder = os.path.dirname(os.path.abspath(target))
        partial = os.path.join(folder, f".{os.path.basename(target)}.restoring")
        copy = sqlite3.connect(partial)
        try:
            self._db.backup(copy)
        finally:
            copy.close()
        self._db.close()
        for suffix in ("-wal", "-shm"):  # the removed database's own, if they were left at its path
            with contextlib.suppress(FileNotFoundError):
                os.remove(target + suffix)
        os.replace(partial, target)
        self._db = self._open(target)
        self.path = target
        if self._lost:
            log.warning("the database %s is back, with everything acknowledged; what waited is written next",
                        target)
        self._lost = False

    # -- the flusher ------------------------------------------------------------------------------------

    def start(self, collect: Callable[[], list[Batch]], requeue: Callable[[Batch], None] | None = None,
              save: Callable[[bool], None] | None = None) -> None:
        """Flush what ``collect()`` returns every :data:`FLUSH_S` seconds, in a background thread; and, in a
        second one, call ``save(False)`` every :data:`SNAPSHOT_PASS_S` (the worlds write the snapshots that
        are due: :meth:`write_snapshots`), ``save(True)`` once at :meth:`close` (every one)."""
        self._collect = collect
        self._requeue = requeue
        self._save = save

        def loop() -> None:
            failed = False
            while not self._stop.wait(FLUSH_S):
                try:
                    self.flush(collect, requeue)
                except StoreFailing as e:  # said once; the batch waits for the next flush
                    if not failed:
                        log.error("%s: the server keeps its worlds in memory and tries again", e)
                    failed = True
                    self.failing()  # the probe: a fixed disk, or a removed database written back
                    continue
                except Exception:  # keep flushing: a failed batch must not end persistence
                    log.exception("could not write a batch to %s", self.path)
                failed = False

        self._thread = threading.Thread(target=loop, name="alex-store", daemon=True)
        self._thread.start()
        if save is not None:
            self._saver = threading.Thread(target=self._save_loop, args=(save,), name="alex-snapshots", daemon=True)
            self._saver.start()

    def _save_loop(self, save: Callable[[bool], None]) -> None:
        while not self._stop.wait(SNAPSHOT_PASS_S):
            try:
                save(False)
            except StoreFailing:  # said by the records' flusher; the snapshots wait for the next pass
                continue
            except Exception:  # keep saving: one world's failure must not end the others' snapshots
                log.exception("could not write snapshots to %s", self.path)

    def close(self) -> None:
        """Stop the flusher after a last flush and close the database. A database removed meanwhile is
        written back first (beside the file that replaced it, if one did: ``<path>.kept-<time>``)."""
        self._stop.set()
        with self._lock:
            moved = self._moved()
            if moved is not None:
                target = self.path if moved == "removed" else f"{self.path}.kept-{int(time.time())}"
                try:
                    self._put_back(target)
                except (sqlite3.Error, OSError) as e:
                    log.error("the database %s was %s and cannot be written back (%s): what was not saved "
                              "before is lost", self.path, moved, e)
                else:
                    if moved == "replaced":
                        log.error("the database %s was replaced by another file: the server's is saved as %s",
                                  self.path, target)
        if self._thread is not None:
            self._thread.join()
            if self._saver is not None:
                self._saver.join()
            self.flush(self._collect, self._requeue)
            if self._save is not None:
                self._save(True)  # a clean stop writes every learner as it is
        with self._lock:
            self._db.close()

    def flush(self, collect: Callable[[], list[Batch]], requeue: Callable[[Batch], None] | None = None) -> None:
        """Collect and write as one: batches reach the database in the order they were collected (an
        older snapshot never overwrites a newer one). Batches that cannot be written go to ``requeue``."""
        with self._flush_lock:
            batches = collect()
            try:
                self.write(batches)
            except Exception:
                if requeue is not None:
                    for b in reversed(batches):
                        requeue(b)
                raise

    def flushing(self) -> threading.RLock:
        """Hold off every flush (``with store.flushing(): ...``); take it before a world's lock, never inside."""
        return self._flush_lock

    def write(self, batches: list[Batch]) -> None:
        """Write ``batches`` in one transaction."""
        batches = [b for b in batches if b.records or b.env is not None or b.endings or b.rewrites]
        if not batches:
            return
        with self._writing():
            db = self._db
            db.execute("BEGIN")
            try:
                for b in batches:
                    if db.execute("SELECT 1 FROM worlds WHERE id = ?", (b.world_id,)).fetchone() is None:
                        continue  # deleted meanwhile
                    db.executemany(
                        "INSERT OR REPLACE INTO steps (world_id, seq, record, episode, tutored, mode) "
                        "VALUES (?, ?, ?, ?, ?, ?)",
                        [(b.world_id, seq, json.dumps(r.to_json()), r.episode, r.tutored, r.mode)
                         for seq, r in enumerate(b.records, b.first_seq)])
                    # A completed record goes over the one written, never in place of one discarded since.
                    db.executemany("UPDATE steps SET record = ?, episode = ?, tutored = ?, mode = ? "
                                   "WHERE world_id = ? AND seq = ?",
                                   [(json.dumps(r.to_json()), r.episode, r.tutored, r.mode, b.world_id, seq)
                                    for seq, r in b.rewrites])
                    db.executemany("INSERT OR REPLACE INTO endings (world_id, episode, observations) VALUES (?, ?, ?)",
                                   [(b.world_id, e, json.dumps(obs)) for e, obs in b.endings])
                    if b.env is not None:
                        db.execute("UPDATE worlds SET mode = ?, steps = ?, env = ? WHERE id = ?",
                                   (b.mode, b.steps, json.dumps(b.env), b.world_id))
                db.execute("COMMIT")
            except BaseException:
                if db.in_transaction:
                    db.execute("ROLLBACK")
                raise

    def write_snapshots(self, world_id: str, snapshots: Mapping[str, Mapping[str, Any]], upto: int,
                        marks: Mapping[str, Any] | None = None) -> None:
        """A world's learners' snapshots (and its marks: what the UI draws over it, saved with them, not at
        every change), learned from every record before ``upto`` (see the module docstring). Encoded before
        the database is held, written in one transaction; a world deleted meanwhile is left out."""
        encoded = [(world_id, n, self._encoded(world_id, n, snap), upto) for n, snap in snapshots.items()]
        drawn = None if marks is None else json.dumps(marks)
        with self._writing():
            db = self._db
            db.execute("BEGIN")
            try:
                if db.execute("SELECT 1 FROM worlds WHERE id = ?", (world_id,)).fetchone() is not None:
                    db.executemany("INSERT OR REPLACE INTO snapshots (world_id, learner, snapshot, upto) "
                                   "VALUES (?, ?, ?, ?)", encoded)
                    if drawn is not None:
                        db.execute("UPDATE worlds SET marks = ? WHERE id = ?", (drawn, world_id))
                db.execute("COMMIT")
            except BaseException:
                if db.in_transaction:
                    db.execute("ROLLBACK")
                raise

    def _encoded(self, world_id: str, learner: str, snapshot: Mapping[str, Any]) -> str:
        """``snapshot`` as JSON, its memory of demonstrations encoded again only when it changed, its agents
        a piece at a time (:data:`ENCODE_AGENTS`).

        A learner acting on its own changes its agents' counters but not its memory, which is most of a
        taught learner's snapshot: with 200 taught worlds saved every few seconds, encoding their
        memories again was a third of the server's time. An unchanged memory is told by its ``x`` list,
        which :meth:`alex.memory.Demonstrations.to_dict` gives again until the memory changes (the list
        is kept here, so its identity cannot be reused)."""
        parts = {k: v for k, v in snapshot.items() if k not in ("memory", "agents")}
        rest = json.dumps(parts)
        out = [rest[:-1]]
        agents = snapshot.get("agents")
        if isinstance(agents, list):
            pieces = [json.dumps(agents[i:i + ENCODE_AGENTS])[1:-1] for i in range(0, len(agents), ENCODE_AGENTS)]
            out.append(f'{", " if parts else ""}"agents": [{", ".join(p for p in pieces if p)}]')
        memory = snapshot.get("memory")
        if isinstance(memory, dict) and isinstance(memory.get("x"), list):
            key = (world_id, learner)
            kept = self._memories.get(key)
            if kept is None or kept[0] is not memory["x"]:
                kept = self._memories[key] = (memory["x"], json.dumps(memory))
            out.append(f'{", " if parts or isinstance(agents, list) else ""}"memory": {kept[1]}')
        elif "memory" in snapshot:
            out.append(f'{", " if parts or isinstance(agents, list) else ""}"memory": {json.dumps(snapshot["memory"])}')
        return "".join(out) + "}"

    # -- worlds -----------------------------------------------------------------------------------------

    def add_world(self, meta: dict[str, Any], mode: str, created: float) -> None:
        with self._writing():
            self._db.execute("INSERT INTO worlds (id, kind, seed, realtime, mode, steps, env, created, devices) "
                             "VALUES (?, ?, ?, ?, ?, 0, NULL, ?, ?)",
                             (meta["id"], meta["kind"], meta["seed"], int(meta["realtime"]), mode, created,
                              int(meta.get("devices", False))))

    def delete_world(self, world_id: str) -> None:
        with self._writing():
            self._db.execute("DELETE FROM worlds WHERE id = ?", (world_id,))
            self._memories = {k: v for k, v in self._memories.items() if k[0] != world_id}

    def load(self, world_id: str | None = None) -> list[SavedWorld]:
        """Every saved world, oldest first (or only ``world_id``: none if there is no such world)."""
        where, args = ("WHERE id = ? ", (world_id,)) if world_id is not None else ("", ())
        with self._lock:
            rows = self._db.execute("SELECT id, kind, seed, realtime, mode, steps, env, devices, marks FROM worlds "
                                    f"{where}ORDER BY created", args).fetchall()
            out = []
            for wid, kind, seed, realtime, mode, steps, env, devices, marks in rows:
                snaps, uptos = {}, {}
                for n, snap, upto in self._db.execute("SELECT learner, snapshot, upto FROM snapshots WHERE world_id = ?",
                                                      (wid,)):
                    snaps[n], uptos[n] = json.loads(snap), upto
                (count, held) = self._db.execute("SELECT COALESCE(MAX(seq) + 1, 0), COUNT(*) FROM steps "
                                                 "WHERE world_id = ?", (wid,)).fetchone()
                out.append(SavedWorld(wid, kind, seed, bool(realtime), mode, steps,
                                      None if env is None else json.loads(env), snaps, count, bool(devices), held,
                                      None if marks is None else json.loads(marks), uptos))
        return out

    # -- the record -------------------------------------------------------------------------------------

    def count(self, world_id: str) -> int:
        with self._lock:
            return self._db.execute("SELECT COUNT(*) FROM steps WHERE world_id = ?", (world_id,)).fetchone()[0]

    def page(self, world_id: str, offset: int, limit: int) -> list[dict[str, Any]]:
        """Recorded steps ``offset`` to ``offset + limit`` (in order), each with its ``seq``."""
        with self._lock:
            rows = self._db.execute("SELECT seq, record FROM steps WHERE world_id = ? ORDER BY seq LIMIT ? OFFSET ?",
                                    (world_id, limit, offset)).fetchall()
        return [{"seq": seq, **json.loads(r)} for seq, r in rows]

    def episodes(self, world_id: str) -> list[dict[str, Any]]:
        """A world's episodes, in order: number, steps recorded, the first and last step, how many were
        demonstrated and corrected (a tutor acted in demonstration, in autonomy), and the first and last
        record's tally (what the kind counts, such as boxes)."""
        with self._lock:
            rows = self._db.execute(
                # A record from before modes were kept counts as demonstrated.
                "SELECT episode, COUNT(*), MIN(seq), MAX(seq), TOTAL(tutored AND COALESCE(mode, 'demonstration') = "
                "'demonstration'), TOTAL(tutored AND mode = 'autonomy') FROM steps "
                "WHERE world_id = ? GROUP BY episode ORDER BY episode", (world_id,)).fetchall()
            out = []
            for episode, n, first, last, demonstrated, corrected in rows:
                ends = dict(self._db.execute("SELECT seq, record FROM steps WHERE world_id = ? AND seq IN (?, ?)",
                                             (world_id, first, last)).fetchall())
                a, b = json.loads(ends[first]), json.loads(ends[last])
                out.append({"episode": episode, "steps": n, "first_step": a["step"], "last_step": b["step"],
                            "demonstrated": int(demonstrated), "corrected": int(corrected),
                            "tally_first": a.get("tally", {}), "tally_last": b.get("tally", {})})
        return out

    def discard(self, world_id: str, episode: int) -> int:
        """Remove an episode's steps from the record; returns how many there were (0: no such episode)."""
        with self._writing():
            self._db.execute("DELETE FROM endings WHERE world_id = ? AND episode = ?", (world_id, episode))
            return self._db.execute("DELETE FROM steps WHERE world_id = ? AND episode = ?",
                                    (world_id, episode)).rowcount

    def endings(self, world_id: str) -> dict[int, dict[str, float]]:
        """Per ended episode, the observations it ended on (none for an episode ended before they were kept)."""
        with self._lock:
            rows = self._db.execute("SELECT episode, observations FROM endings WHERE world_id = ?",
                                    (world_id,)).fetchall()
        return {episode: json.loads(obs) for episode, obs in rows}

    def records(self, world_id: str, chunk: int = 2000, after: int = 0) -> Iterator[tuple[int, Step]]:
        """Every recorded step of a world, in order, each after its ``seq`` (``after``: from that ``seq`` on;
        an episode discarded leaves a gap in the numbers)."""
        last = after - 1
        while True:
            with self._lock:
                rows = self._db.execute("SELECT seq, record FROM steps WHERE world_id = ? AND seq > ? ORDER BY seq "
                                        "LIMIT ?", (world_id, last, chunk)).fetchall()
            if not rows:
                return
            for seq, r in rows:
                yield seq, Step.from_json(json.loads(r))
            last = rows[-1][0]
