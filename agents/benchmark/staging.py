"""All-or-nothing evaluation folders: everything is written into a staging folder, then swapped into place.

>>> with StagedOutput(Path("reports/eval")) as stage:
...     (stage.path / "traces").mkdir()
...     ...                                   # traces, metrics.json, the report, all into stage.path
...     stage.commit()                        # now they are in reports/eval/; metrics.json arrives last

Contract (docs/reliability.md):

* until :meth:`StagedOutput.commit`, the output folder is not touched: an evaluation that fails, is interrupted
  (Ctrl-C) or killed leaves the previous evaluation there exactly as it was (a kill leaves a hidden
  ``.staging-<pid>-*`` folder beside it, removed by the next evaluation into that folder);
* :meth:`commit` first deletes the old ``metrics.json`` (so from then on the folder never holds an old index beside
  new traces), then removes the evaluation outputs of the old run that the new one did not produce
  (:func:`output_names`: ``traces/``, ``metrics.csv``, ``report.md``, ``report.html``, the plots), moves the new ones
  in (``os.replace``; ``traces/`` swapped as a whole) and moves ``metrics.json`` in LAST. A folder with a
  ``metrics.json`` is therefore always one complete evaluation. Other files in the folder are left alone.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from types import TracebackType

STAGING_PREFIX = ".staging-"
INDEX = "metrics.json"
# the figures of a scenario folder (agents/benchmark/figures.py), pareto first
PLOTS = ("pareto", "board", "lon_lat_time", "window", "dv", "range", "arcs")


def output_names() -> tuple[str, ...]:
    """Every file or folder an evaluation writes into its output folder (what a new one replaces)."""
    return (INDEX, "metrics.csv", "report.md", "report.html", "traces") + tuple(f"{p}.png" for p in PLOTS)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_staging(out: Path) -> None:
    """Remove the staging folders in ``out`` left by killed evaluations (their process is gone)."""
    for p in out.glob(f"{STAGING_PREFIX}*"):
        pid = p.name[len(STAGING_PREFIX):].split("-", 1)[0]
        if p.is_dir() and pid.isdigit() and not _pid_alive(int(pid)):
            shutil.rmtree(p, ignore_errors=True)


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()


class StagedOutput:
    """A staging folder inside ``out`` (same file system: every move is a rename), swapped in by :meth:`commit`."""

    def __init__(self, out: Path):
        self.out = Path(out)
        if self.out.exists() and not self.out.is_dir():
            raise ValueError(f"--out {self.out} exists and is not a folder")
        self.created = not self.out.exists()  # a failed run leaves no folder it made
        self.out.mkdir(parents=True, exist_ok=True)
        remove_stale_staging(self.out)
        self.path = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-", dir=self.out))
        self.committed = False

    def __enter__(self) -> "StagedOutput":
        return self

    def __exit__(self, exc_type: type | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if not self.committed:
            self.discard()

    def discard(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
        if not self.committed and self.created:
            try:
                self.out.rmdir()  # only if empty: nothing else was written there meanwhile
            except OSError:
                pass

    def commit(self) -> None:
        """Swap the staged outputs into ``out`` (module docstring); ``metrics.json`` must be among them."""
        staged_index = self.path / INDEX
        if not staged_index.is_file():
            raise ValueError(f"nothing to commit: no {INDEX} in {self.path}")
        (self.out / INDEX).unlink(missing_ok=True)  # first: no old index beside new files from here on
        staged = {p.name for p in self.path.iterdir()}
        for name in output_names():
            if name not in staged and name != INDEX:
                _remove(self.out / name)  # an output of the previous evaluation this one did not produce
        old = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-old-", dir=self.out))
        for name in sorted(staged - {INDEX}):
            dest = self.out / name
            if dest.is_dir() and not dest.is_symlink():
                os.replace(dest, old / name)  # a folder (traces/) is swapped as a whole
            os.replace(self.path / name, dest)
        os.replace(staged_index, self.out / INDEX)  # last, atomic
        self.committed = True
        shutil.rmtree(old, ignore_errors=True)
        self.discard()


LOCK_NAME = ".geosk.lock"


class OutputLock:
    """An exclusive claim on an output folder for one evaluation (``fcntl.flock`` on ``out/.geosk.lock``): a second
    evaluation writing into the same folder is refused at once with a ValueError naming the folder and the holder's
    pid, instead of both writing a mixed folder. The lock ends with the process (a killed run leaves no stale claim);
    a folder this claim created is removed again if nothing else was written into it."""

    def __init__(self, out: Path):
        import fcntl

        self.out = Path(out)
        if self.out.exists() and not self.out.is_dir():
            raise ValueError(f"--out {self.out} exists and is not a folder")
        self.created = not self.out.exists()
        self.out.mkdir(parents=True, exist_ok=True)
        self.path = self.out / LOCK_NAME
        self._fh = open(self.path, "a+")
        try:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._fh.seek(0)
            holder = self._fh.read().strip() or "?"
            self._fh.close()
            raise ValueError(f"another evaluation (pid {holder}) is writing into {self.out}; wait for it to end or "
                             "choose another --out") from None
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(str(os.getpid()))
        self._fh.flush()

    def __enter__(self) -> "OutputLock":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def release(self) -> None:
        if self._fh.closed:
            return
        if self.created and {p.name for p in self.out.iterdir()} <= {LOCK_NAME}:
            self.path.unlink(missing_ok=True)  # nothing but the claim: leave no folder behind
            self._fh.close()
            try:
                self.out.rmdir()
            except OSError:
                pass
            return
        self._fh.close()  # closing releases the flock; the file stays (unlinking it would race a new claim)
