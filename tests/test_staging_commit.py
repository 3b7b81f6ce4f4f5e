"""All-or-nothing output folders (agents/benchmark/staging.py): the order in which a commit replaces the previous
evaluation (old index first, new index last), what it removes and keeps, stale staging folders, and the lock."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from agents.benchmark import staging
from agents.benchmark.staging import (INDEX, LOCK_NAME, PLOTS, STAGING_PREFIX, OutputLock, StagedOutput,
                                      output_names, remove_stale_staging)

DEAD_PID = 2 ** 22 + 12345  # above Linux's largest pid_max: no such process


def _old_evaluation(out: Path) -> None:
    out.mkdir(exist_ok=True)
    (out / INDEX).write_text("old index")
    (out / "metrics.csv").write_text("old csv")
    (out / "report.md").write_text("old report")
    (out / "pareto.png").write_text("old plot")
    (out / "traces").mkdir()
    (out / "traces" / "old_seed0.npz").write_text("old trace")
    (out / "notes.txt").write_text("the user's")


def test_output_names():
    assert output_names() == ((INDEX, "metrics.csv", "report.md", "report.html", "traces")
                              + tuple(f"{p}.png" for p in PLOTS))
    assert PLOTS[0] == "pareto" and len(PLOTS) == 7


def test_commit_order_old_index_first_new_index_last(tmp_path, monkeypatch):
    out = tmp_path / "eval"
    _old_evaluation(out)
    moves = []
    real_replace = os.replace

    def spy(src, dst):
        # at every move: no index in the folder until the last move, which brings the new one
        moves.append((Path(src).name, Path(dst), (out / INDEX).exists()))
        real_replace(src, dst)

    monkeypatch.setattr(staging.os, "replace", spy)
    with StagedOutput(out) as stage:
        assert stage.path.parent == out and stage.path.name.startswith(f"{STAGING_PREFIX}{os.getpid()}-")
        (stage.path / "traces").mkdir()
        (stage.path / "traces" / "new_seed0.npz").write_text("new trace")
        (stage.path / "report.md").write_text("new report")
        (stage.path / INDEX).write_text("new index")
        assert (out / INDEX).read_text() == "old index"   # untouched until commit
        stage.commit()
    into_out = [m for m in moves if m[1].parent == out]
    assert [m[0] for m in into_out] == ["report.md", "traces", INDEX]   # sorted, then the index last
    assert [m[2] for m in moves] == [False] * len(moves)             # the old index was deleted first
    assert moves[-1][1] == out / INDEX
    # the old traces/ folder was moved aside as a whole before the new one came in
    aside = [m for m in moves if m[1].parent != out]
    assert [m[0] for m in aside] == ["traces"] and aside[0][1].parent.name.startswith(f"{STAGING_PREFIX}{os.getpid()}-old-")
    assert aside[0][1].parent.parent == out                          # beside the outputs: a rename, never a copy
    assert (out / INDEX).read_text() == "new index"
    assert (out / "report.md").read_text() == "new report"
    assert sorted(p.name for p in (out / "traces").iterdir()) == ["new_seed0.npz"]
    # outputs of the old run that the new one did not produce are gone; the user's file stays
    assert not (out / "metrics.csv").exists() and not (out / "pareto.png").exists()
    assert (out / "notes.txt").read_text() == "the user's"
    assert sorted(p.name for p in out.iterdir()) == sorted([INDEX, "report.md", "traces", "notes.txt"])
    assert stage.committed


def test_commit_needs_an_index_and_leaves_the_old_evaluation(tmp_path):
    out = tmp_path / "eval"
    _old_evaluation(out)
    stage = StagedOutput(out)
    (stage.path / "report.md").write_text("new")
    (stage.path / INDEX).mkdir()  # a folder is not an index
    with pytest.raises(ValueError, match=f"nothing to commit: no {INDEX} in "):
        stage.commit()
    assert (out / INDEX).read_text() == "old index" and (out / "report.md").read_text() == "old report"
    stage.discard()
    assert not stage.path.exists()
    assert sorted(p.name for p in out.iterdir()) == sorted(["metrics.json", "metrics.csv", "report.md", "pareto.png",
                                                            "traces", "notes.txt"])


def test_failure_removes_the_folder_it_created_but_not_one_that_existed(tmp_path):
    new = tmp_path / "a" / "b"
    with pytest.raises(RuntimeError):
        with StagedOutput(new) as stage:
            (stage.path / "x").write_text("x")
            raise RuntimeError("interrupted")
    assert not new.exists() and (tmp_path / "a").exists()
    existing = tmp_path / "c"
    existing.mkdir()
    with StagedOutput(existing) as stage:
        assert not stage.created
    assert existing.is_dir() and list(existing.iterdir()) == []
    # a created folder that got another file meanwhile stays
    other = tmp_path / "d"
    with StagedOutput(other) as stage:
        (other / "keep.txt").write_text("k")
    assert (other / "keep.txt").exists() and not stage.path.exists()
    # committed: the created folder stays with its outputs
    fresh = tmp_path / "e"
    with StagedOutput(fresh) as stage:
        (stage.path / INDEX).write_text("i")
        stage.commit()
    assert sorted(p.name for p in fresh.iterdir()) == [INDEX]


def test_out_must_be_a_folder(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ValueError, match=f"--out {f} exists and is not a folder"):
        StagedOutput(f)
    with pytest.raises(ValueError, match=f"--out {f} exists and is not a folder"):
        OutputLock(f)


def test_stale_staging_of_dead_processes_only(tmp_path):
    out = tmp_path / "eval"
    out.mkdir()
    dead = out / f"{STAGING_PREFIX}{DEAD_PID}-abc"
    dead_old = out / f"{STAGING_PREFIX}{DEAD_PID}-old-xyz"
    mine = out / f"{STAGING_PREFIX}{os.getpid()}-abc"
    odd = out / f"{STAGING_PREFIX}notapid-abc"
    afile = out / f"{STAGING_PREFIX}{DEAD_PID}-file"
    for d in (dead, dead_old, mine, odd):
        d.mkdir()
        (d / "x").write_text("x")
    afile.write_text("a file, not a staging folder")
    # a dead run's entry that cannot be removed (a link to a folder: rmtree refuses links) is left, silently
    target = tmp_path / "linked"
    target.mkdir()
    link = out / f"{STAGING_PREFIX}{DEAD_PID}-link"
    link.symlink_to(target, target_is_directory=True)
    remove_stale_staging(out)
    assert not dead.exists() and not dead_old.exists()
    assert mine.exists() and odd.exists() and afile.exists()
    assert link.is_symlink() and target.is_dir()
    # a new StagedOutput cleans them too
    dead.mkdir()
    StagedOutput(out).discard()
    assert not dead.exists()


def test_a_process_is_probed_with_signal_0(monkeypatch):
    """os.kill(pid, 0) only probes; a process of another user (PermissionError) is alive."""
    calls = []

    def kill(pid, sig):
        calls.append((pid, sig))
        if pid == 11:
            raise ProcessLookupError
        if pid == 12:
            raise PermissionError

    monkeypatch.setattr(staging.os, "kill", kill)
    assert staging._pid_alive(11) is False and staging._pid_alive(12) is True and staging._pid_alive(13) is True
    assert calls == [(11, 0), (12, 0), (13, 0)]


def test_discarding_twice_and_a_commit_without_traces(tmp_path):
    out = tmp_path / "eval"
    _old_evaluation(out)
    with StagedOutput(out) as stage:
        stage.discard()                 # the context's exit discards again: harmless
    assert not stage.path.exists()
    with StagedOutput(out) as stage:
        (stage.path / INDEX).write_text("new")
        (stage.path / "metrics.csv").write_text("new csv")
        stage.commit()
    # the old run's traces/ (a folder) is an output the new run did not produce: removed
    assert not (out / "traces").exists() and (out / "metrics.csv").read_text() == "new csv"
    assert sorted(p.name for p in out.iterdir()) == sorted([INDEX, "metrics.csv", "notes.txt"])


def test_a_failure_to_delete_the_old_outputs_does_not_fail_the_commit(tmp_path, monkeypatch):
    """Fault injection: removing the set-aside old outputs fails (as rmtree does on a file it may not delete);
    the commit has already happened, so the error is ignored."""
    real = staging.shutil.rmtree

    def rmtree(path, ignore_errors=False, **kw):
        if "-old-" in Path(path).name:
            if not ignore_errors:
                raise OSError("cannot delete")
            return None
        return real(path, ignore_errors=ignore_errors, **kw)

    monkeypatch.setattr(staging.shutil, "rmtree", rmtree)
    out = tmp_path / "eval"
    _old_evaluation(out)
    with StagedOutput(out) as stage:
        (stage.path / "traces").mkdir()
        (stage.path / INDEX).write_text("new")
        stage.commit()
    assert (out / INDEX).read_text() == "new" and stage.committed


def test_commit_replaces_symlinked_outputs_without_following_them(tmp_path):
    out = tmp_path / "eval"
    out.mkdir()
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "keep.npz").write_text("k")
    (out / "traces").symlink_to(target, target_is_directory=True)
    (out / "report.html").symlink_to(tmp_path / "missing.html")   # a dangling link is an old output too
    with StagedOutput(out) as stage:
        (stage.path / INDEX).write_text("i")
        stage.commit()
    assert not (out / "traces").exists() and not (out / "traces").is_symlink()
    assert not (out / "report.html").is_symlink()
    assert (target / "keep.npz").read_text() == "k"


def test_output_lock_refuses_a_second_claim_and_cleans_up(tmp_path):
    out = tmp_path / "eval" / "nested"
    lock = OutputLock(out)
    assert lock.created and (out / LOCK_NAME).read_text() == str(os.getpid())
    with pytest.raises(ValueError, match=rf"^another evaluation \(pid {os.getpid()}\) is writing into {out}; wait for it "
                                         r"to end or choose another --out$"):
        OutputLock(out)
    (out / LOCK_NAME).write_text("")    # a holder that has not written its pid yet
    with pytest.raises(ValueError, match=r"^another evaluation \(pid \?\) is writing into "):
        OutputLock(out)
    lock.release()
    lock.release()  # twice is harmless
    assert not out.exists()   # nothing but the claim: no folder left
    # a folder with other files keeps the lock file and the folder
    with OutputLock(out) as lock2:
        (out / "r.md").write_text("r")
    assert (out / "r.md").exists() and (out / LOCK_NAME).exists()
    assert lock2._fh.closed
    # an existing folder is not removed even if empty
    keep = tmp_path / "keep"
    keep.mkdir()
    with OutputLock(keep) as lock3:
        assert not lock3.created
    assert keep.is_dir()
    # a claim after the release works, and rewrites the pid
    (out / LOCK_NAME).write_text("999999")
    with OutputLock(out):
        assert (out / LOCK_NAME).read_text() == str(os.getpid())
    # the claim file removed by someone else meanwhile: the release still cleans up
    gone = tmp_path / "gone"
    lock4 = OutputLock(gone)
    (gone / LOCK_NAME).unlink()
    lock4.release()
    assert not gone.exists()
