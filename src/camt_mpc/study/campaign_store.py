"""The resumable store of a campaign and the loop that drains rows into it.

:class:`CampaignStore` keeps one Parquet part per finished (run, controller) pair (temporary
name + rename: a part is complete or absent), merges them atomically and refuses a folder that
holds a campaign with another identity; :func:`collect_rows` drains the rows of running tasks
into it, so that an interruption (Ctrl-C, SIGTERM) still leaves every finished pair on disk.
Shared by :mod:`camt_mpc.study.campaign` and :mod:`camt_mpc.study.shift_campaign`.
"""

from __future__ import annotations

import json
import os
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from camt_mpc.errors import ConfigError
from camt_mpc.serialize import (
    atomic_write_json,
    atomic_write_text,
    current_umask,
    jsonable,
    versions,
)


def _pair_name(run: int, kind: str) -> str:
    return f"run{run:07d}-{kind}.parquet"


class CampaignStore:
    """The output folder of a resumable campaign.

    ``campaign.json`` (spec, seed, versions, status, summary), ``parts/`` (one Parquet file per
    finished pair, each written atomically), ``campaign.parquet`` and ``campaign.csv`` (the
    merged rows, sorted by run and controller order).

    Parameters
    ----------
    out_dir : str or Path
    identity : dict
        What must match for a resume: spec, solver and a digest of the base scenario.
    """

    def __init__(self, out_dir: str | Path, identity: dict[str, Any]) -> None:
        self.out = Path(out_dir)
        self.parts = self.out / "parts"
        self.identity = jsonable(identity)
        self._rows: dict[tuple[int, str], dict] = {}

    def open(self) -> None:
        """Create the folder, or check that an existing campaign there is the same one, and
        load the rows it holds."""
        meta_path = self.out / "campaign.json"
        if meta_path.exists():
            try:
                old = json.loads(meta_path.read_text()).get("identity")
            except (OSError, ValueError):
                old = None
            if old != self.identity:
                diff = _diff(old, self.identity)
                raise ConfigError("--out", str(self.out), "a folder without a campaign or with "
                                  f"this same one (it holds one with {diff}; choose another "
                                  "--out or delete it)")
        self.parts.mkdir(parents=True, exist_ok=True)
        self._rows = self._read_rows()

    def write_meta(self, status: str, **extra: Any) -> None:
        """Atomically (re)write ``campaign.json``."""
        atomic_write_json(self.out / "campaign.json",
                          {"identity": self.identity, "spec": self.identity["spec"],
                           "seed": self.identity["spec"]["seed"], "status": status,
                           "versions": versions(), **extra})

    def add(self, row: dict) -> None:
        """Write one finished pair as ``parts/run<k>-<controller>.parquet`` (temp + rename)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.parts / _pair_name(int(row["run"]), str(row["controller"]))
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=self.parts)
        os.close(fd)
        try:
            pq.write_table(pa.Table.from_pylist([row]), tmp)
            os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes it 0600
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        self._rows[(int(row["run"]), str(row["controller"]))] = row

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob("run*.parquet")) if self.parts.exists() else []

    def _read_rows(self) -> dict[tuple[int, str], dict]:
        """Every row on disk (merged file and parts; a pair present in both counted once)."""
        import pyarrow.parquet as pq

        by_key: dict[tuple[int, str], dict] = {}
        merged = self.out / "campaign.parquet"
        if merged.exists():
            for r in pq.read_table(merged).to_pylist():
                by_key[(int(r["run"]), str(r["controller"]))] = r
        for f in self._part_files():
            for r in pq.read_table(f).to_pylist():
                by_key[(int(r["run"]), str(r["controller"]))] = r
        return by_key

    def rows(self) -> list[dict]:
        """The stored rows (those found by :meth:`open` and those added since)."""
        return list(self._rows.values())

    def done(self) -> set[tuple[int, str]]:
        """The (run, controller) pairs already stored."""
        return set(self._rows)

    def consolidate(self, order: tuple[str, ...]) -> list[dict]:
        """Merge the parts into ``campaign.parquet`` and ``campaign.csv`` (atomic writes), then
        remove the merged parts; returns the rows sorted by run and controller order."""
        import pandas as pd

        files = self._part_files()
        rank = {k: i for i, k in enumerate(order)}
        rows = sorted(self.rows(), key=lambda r: (int(r["run"]),
                                                  rank.get(r["controller"], len(rank))))
        df = pd.DataFrame(rows)
        tmp = self.out / ".campaign.parquet.tmp"
        try:
            df.to_parquet(tmp, index=False)
            os.replace(tmp, self.out / "campaign.parquet")
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        atomic_write_text(self.out / "campaign.csv", df.to_csv(index=False, float_format="%.9g"))
        merged = {_pair_name(*key) for key in self._rows}
        for f in files:
            if f.name in merged:
                f.unlink(missing_ok=True)
        return rows


def _diff(old: Any, new: dict) -> str:
    if not isinstance(old, dict):
        return "an unreadable or older campaign.json"
    diffs = []
    for part in ("spec", "solver", "base_digest"):
        o, n = old.get(part), new.get(part)
        if isinstance(o, dict) and isinstance(n, dict):
            diffs += [f"{part}.{k} {o.get(k)!r} (now {n.get(k)!r})"
                      for k in sorted(set(o) | set(n)) if o.get(k) != n.get(k)]
        elif o != n:
            diffs.append(f"{part} {o!r} (now {n!r})")
    return ", ".join(diffs) or "another identity"





class _TerminateAsInterrupt:
    """While active (main thread only), SIGTERM raises KeyboardInterrupt like Ctrl-C."""

    def __enter__(self) -> _TerminateAsInterrupt:
        self.prev = None
        if threading.current_thread() is threading.main_thread():
            self.prev = signal.signal(signal.SIGTERM, self._raise)
        return self

    @staticmethod
    def _raise(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    def __exit__(self, *exc: Any) -> None:
        if self.prev is not None:
            signal.signal(signal.SIGTERM, self.prev)


def collect_rows(rows_iter, store: CampaignStore | None, controllers: Sequence[str],
                 total: int, n_done: int, progress: Callable[[int, int], None] | None,
                 summarise_fn: Callable[[list[dict]], Any]) -> list[dict]:
    """Drain the rows of the running tasks into the store (resumable) and return every row.

    Shared by the campaigns of this module and :mod:`camt_mpc.study.shift_campaign`. Each row
    is added to the store as it arrives; at the end (complete, interrupted or failed) the
    store is consolidated and its meta records the status, the pairs done, the session's
    elapsed time and, when complete, ``summarise_fn(rows)``. Without a store the new rows
    are returned sorted by run and controller order.
    """
    new_rows: list[dict] = []
    status, t0 = "interrupted", time.perf_counter()
    try:
        with _TerminateAsInterrupt():
            for row in rows_iter:
                if store is not None:
                    store.add(row)
                new_rows.append(row)
                n_done += 1
                if progress is not None:
                    progress(n_done, total)
        status = "complete"
    finally:
        rows_iter.close()
        if store is not None:
            rows = store.consolidate(controllers)
            store.write_meta(status, pairs_total=total, pairs_done=len(rows),
                             elapsed_s_this_session=time.perf_counter() - t0,
                             summary=summarise_fn(rows) if status == "complete" else None)
    if store is None:
        rank = {c: i for i, c in enumerate(controllers)}
        rows = sorted(new_rows, key=lambda r: (int(r["run"]), rank[r["controller"]]))
    return rows


# ------------------------------------------------------------------------------ summary


__all__ = ["CampaignStore", "collect_rows"]
