"""An unfinished sweep on disk, so that an interrupted one resumes where it stopped: `parts/` in
the output folder holds manifest.json (what the sweep is: its fingerprint) and one file per
finished chunk (its metrics and kept signals, exactly as computed), each written whole or not
at all (a temporary name in the same folder, fsync, os.replace)."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .._errors import PathfollowError
from ..scenario import to_toml

PARTS = "parts"
MANIFEST = "manifest.json"
_PART = re.compile(r"chunk-(\d{6})\.npz")


#: what a manifest holds (`fingerprint`)
FINGERPRINT_KEYS = ("scenario", "cases", "n_cases", "chunk_size", "tol", "save_trajectories")


class ResumeError(PathfollowError, ValueError):
    """The output folder holds another sweep than the one asked for (one line)."""


def fingerprint(sweep, keep_trajectories: bool) -> dict:
    """What makes two sweeps the same: the resolved base scenario (with --set), the cases
    (from --grid, --samples, --seed), the chunk size (a chunk's cases are one padded solve), the
    tolerance of the metrics and whether trajectories are kept. Where it runs is not part of it."""
    cases = hashlib.sha256()
    for key, values in sweep.cases.items():
        cases.update(key.encode() + b"\0" + np.ascontiguousarray(values, dtype=float).tobytes())
    return {"scenario": hashlib.sha256(to_toml(sweep.scenario).encode()).hexdigest(), "cases": cases.hexdigest(),
            "n_cases": sweep.n_cases, "chunk_size": sweep.chunk_size, "tol": sweep.tol,
            "save_trajectories": keep_trajectories}


def differences(theirs: dict, mine: dict) -> str:
    """What differs between two fingerprints, in words ("" if nothing)."""
    words = []
    if theirs.get("scenario") != mine["scenario"]:
        words.append("the base scenario (SCENARIO or --set)")
    if theirs.get("cases") != mine["cases"]:
        words.append(f"the cases (--grid, --samples, --seed: {theirs.get('n_cases')} cases there, "
                     f"{mine['n_cases']} here)")
    for key, option in (("chunk_size", "--chunk-size"), ("tol", "--tol")):
        if theirs.get(key) != mine[key]:
            words.append(f"{option} ({theirs.get(key)} there, {mine[key]} here)")
    if theirs.get("save_trajectories") != mine["save_trajectories"]:
        words.append("--save-trajectories")
    return ", ".join(words)


def _replace(path: Path, write) -> None:
    """`write(file)` into a temporary file beside `path`, then move it there: all or nothing."""
    fd, tmp = tempfile.mkstemp(prefix=".part-", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class Parts:
    """`out/parts/`: the manifest and the finished chunks of an unfinished sweep."""

    def __init__(self, out: Path):
        self.path = Path(out) / PARTS

    def exists(self) -> bool:
        return self.path.exists()

    def manifest(self) -> dict:
        """The fingerprint of the sweep here, checked: a JSON object with the fingerprint's keys,
        its counts positive integers (ResumeError otherwise)."""
        try:
            m = json.loads((self.path / MANIFEST).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            m = None
        ints = ("n_cases", "chunk_size")
        if not (isinstance(m, dict) and all(isinstance(m.get(k), int) and not isinstance(m.get(k), bool)
                                            and m[k] >= 1 for k in ints)):
            raise ResumeError(f"{self.path} is not an unfinished sweep's (no readable {MANIFEST}: a JSON object with "
                              f"{', '.join(FINGERPRINT_KEYS)}; {', '.join(ints)} integers >= 1); move it away or choose "
                              "another --out")
        return m

    def n_chunks(self) -> int:
        m = self.manifest()
        return -(-m["n_cases"] // m["chunk_size"])

    def chunk_length(self, index: int) -> int:
        """The cases in chunk `index` of the sweep here."""
        m = self.manifest()
        return min(m["chunk_size"], m["n_cases"] - index * m["chunk_size"])

    def _file(self, index: int) -> Path:
        return self.path / f"chunk-{index:06d}.npz"

    def start(self, mine: dict) -> None:
        """Begin a sweep here, or check that the one here is `mine` (ResumeError saying what differs)."""
        if self.exists():
            differ = differences(self.manifest(), mine)
            if differ:
                raise ResumeError(f"--resume: {self.path.parent} holds another unfinished sweep (different: {differ}); "
                                  f"give its own arguments (its fingerprint: {self.path / MANIFEST}) or choose "
                                  "another --out")
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".parts-", dir=self.path.parent))  # parts/ appears with its manifest
        try:
            _replace(tmp / MANIFEST, lambda f: f.write((json.dumps(mine, indent=2) + "\n").encode()))
            os.rename(tmp, self.path)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    def done(self) -> list[int]:
        """The indices of the finished chunks (ResumeError for a chunk file outside the sweep)."""
        try:
            found = sorted(int(m.group(1)) for p in self.path.iterdir() if (m := _PART.fullmatch(p.name)))
        except FileNotFoundError:
            raise self._gone() from None
        n = self.n_chunks() if found else 0
        outside = [i for i in found if i >= n]
        if outside:
            raise ResumeError(f"{self._file(outside[0])}: chunk {outside[0]} is outside this sweep (chunks 0 to {n - 1}); "
                              f"it is not this sweep's: move {self.path} away or choose another --out")
        return found

    def cases_done(self) -> int:
        return sum(self.chunk_length(i) for i in self.done())

    def _gone(self) -> ResumeError:
        return ResumeError(f"{self.path}: removed while the sweep ran; its finished chunks are lost: run the sweep "
                           "again (without --resume)")

    def write(self, index: int, metrics: dict, kept: dict, ts: np.ndarray) -> None:
        if not (self.path / MANIFEST).is_file():
            raise self._gone()
        arrays = {f"metric.{k}": v for k, v in metrics.items()} | {f"signal.{k}": v for k, v in kept.items()}
        try:
            _replace(self._file(index), lambda f: np.savez(f, ts=ts, **arrays))
        except FileNotFoundError:
            raise self._gone() from None

    def read(self, index: int, signals: bool = True) -> tuple[dict, dict, np.ndarray]:
        """A finished chunk's metrics, kept signals (unless `signals` is false: {}) and output times,
        checked: one entry per case of the chunk (ResumeError for a truncated or foreign file)."""
        path, n = self._file(index), self.chunk_length(index)
        try:
            with np.load(path, allow_pickle=False) as z:
                pick = lambda prefix: {k[len(prefix):]: z[k] for k in z.files if k.startswith(prefix)}  # noqa: E731
                metrics, kept, ts = pick("metric."), pick("signal.") if signals else {}, z["ts"]
        except FileNotFoundError:
            raise self._gone() from None
        except Exception as err:  # a truncated zip, a missing array, a pickled object: not a chunk we wrote
            raise ResumeError(f"{path}: not a readable chunk ({type(err).__name__}: {err}); remove it and --resume "
                              "runs that chunk again") from None
        wrong = [k for k, v in (metrics | kept).items() if v.ndim < 1 or v.shape[0] != n]
        if not metrics or "outcome" not in metrics or wrong or ts.ndim != 1:
            what = f"{wrong[0]} has {metrics.get(wrong[0], kept.get(wrong[0])).shape} entries" if wrong else "no metrics"
            raise ResumeError(f"{path}: not a chunk of this sweep ({what}; chunk {index} has {n} cases); remove it and "
                              "--resume runs that chunk again")
        return metrics, kept, ts

    def check(self) -> None:
        """Every finished chunk here read and checked (`read`), before a resumed sweep starts."""
        for i in self.done():
            self.read(i, signals=False)

    def remove(self) -> None:
        """The sweep is written (or failed before any chunk finished): the parts go, the manifest last
        (a removal cut short resumes)."""
        if not self.path.exists():
            return
        for p in self.path.iterdir():
            if p.name != MANIFEST:
                p.unlink()
        (self.path / MANIFEST).unlink(missing_ok=True)
        self.path.rmdir()
