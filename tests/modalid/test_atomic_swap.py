"""Atomic folder swap: a run killed at any step leaves the old or the new folder, and the next
run cleans what the killed one left."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from modalid.errors import OutputPathError
from modalid.io import atomic
from modalid.io.atomic import (
    MARKER,
    atomic_directory,
    atomic_write_text,
    clean_stale_temporaries,
)

HAS_EXCHANGE = atomic._renameat2() is not None

# Each step kills the child (os._exit, as SIGKILL would: no cleanup runs) at one point of the
# swap of out/ from content "old" to content "new".
KILLS = {
    # while the new folder is being built
    "building": """
        with atomic_directory(target) as folder:
            (folder / "content").write_text("new")
            os._exit(9)
    """,
    # right after the two folders traded names, before the old one is renamed .old
    "exchanged": """
        original = atomic._exchange
        def exchange(a, b):
            done = original(a, b)
            os._exit(9)
        atomic._exchange = exchange
        with atomic_directory(target) as folder:
            (folder / "content").write_text("new")
    """,
    # while the old folder is being removed (one file gone)
    "removing": """
        def rmtree(path, ignore_errors=False):
            next(Path(path).iterdir()).unlink()
            os._exit(9)
        atomic.shutil.rmtree = rmtree
        with atomic_directory(target) as folder:
            (folder / "content").write_text("new")
    """,
}

# Without renameat2: killed between moving the old folder aside and moving the new one in.
FALLBACK_KILL = """
    atomic._exchange = lambda a, b: False
    calls = []
    original = os.rename
    def rename(a, b):
        original(a, b)
        calls.append(b)
        if len(calls) == 1:
            os._exit(9)
    atomic.os.rename = rename
    with atomic_directory(target) as folder:
        (folder / "content").write_text("new")
"""


def _child(tmp_path, body):
    script = "import os\nfrom pathlib import Path\nfrom modalid.io import atomic\n" \
             "from modalid.io.atomic import atomic_directory\n" \
             f"target = Path({str(tmp_path / 'out')!r})\n" + textwrap.dedent(body)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, check=False)


def _old_output(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / MARKER).write_text("an earlier output")
    (out / "content").write_text("old")
    (out / "extra").write_text("only in the old folder")
    return out


def _hidden(tmp_path):
    return sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".out."))


@pytest.mark.skipif(not HAS_EXCHANGE, reason="no renameat2 on this system")
@pytest.mark.parametrize("step", list(KILLS))
def test_killed_swap_leaves_old_or_new_and_next_run_cleans(tmp_path, step):
    out = _old_output(tmp_path)
    child = _child(tmp_path, KILLS[step])
    assert child.returncode == 9, child.stderr
    # the output folder is there, whole: the old content or the new
    assert out.is_dir()
    content = (out / "content").read_text()
    assert content in ("old", "new")
    if content == "old":
        assert (out / "extra").exists()
    else:
        assert not (out / "extra").exists()
    assert _hidden(tmp_path), "the killed run left its temporaries"
    with atomic_directory(out) as folder:
        (folder / "content").write_text("third")
    assert (out / "content").read_text() == "third"
    assert _hidden(tmp_path) == []


def test_fallback_swap_killed_between_renames_is_restored(tmp_path):
    out = _old_output(tmp_path)
    child = _child(tmp_path, FALLBACK_KILL)
    assert child.returncode == 9, child.stderr
    assert not out.exists()  # the documented gap of the two-rename fallback
    assert [name[-4:] for name in _hidden(tmp_path)] == [".old", ".tmp"]  # old aside, new
    restored = clean_stale_temporaries(out)
    assert (out / "content").read_text() == "old" and (out / "extra").exists()
    assert restored and _hidden(tmp_path) == []


def test_fallback_swap_completes(tmp_path, monkeypatch):
    out = _old_output(tmp_path)
    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    with atomic_directory(out) as folder:
        (folder / "content").write_text("new")
    assert (out / "content").read_text() == "new" and not (out / "extra").exists()
    assert _hidden(tmp_path) == []


@pytest.mark.skipif(not HAS_EXCHANGE, reason="no renameat2 on this system")
def test_folder_exists_at_every_instant_of_repeated_swaps(tmp_path):
    out = _old_output(tmp_path)
    script = """
        for i in range(300):
            with atomic_directory(target) as folder:
                (folder / "content").write_text(str(i))
    """
    code = "import os\nfrom pathlib import Path\nfrom modalid.io.atomic import " \
           f"atomic_directory\ntarget = Path({str(out)!r})\n" + textwrap.dedent(script)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    child = subprocess.Popen([sys.executable, "-c", code], env=env)
    missing = looks = 0
    while child.poll() is None:
        looks += 1
        missing += not out.is_dir()
    assert child.wait() == 0
    assert looks > 0 and missing == 0
    assert (out / "content").read_text() == "299"


def test_live_and_foreign_temporaries_are_kept(tmp_path):
    out = _old_output(tmp_path)
    mine = tmp_path / f".out.{os.getpid()}.{'a' * 12}.tmp"  # this (running) process
    parent = tmp_path / f".out.{os.getppid()}.{'b' * 12}.old"  # a running process
    foreign = tmp_path / ".out.backup.tmp"  # not our naming scheme
    other = tmp_path / f".other.999999999.{'c' * 12}.tmp"  # another output's
    for path in (mine, parent, foreign, other):
        path.mkdir()
    dead = tmp_path / f".out.999999999.{'d' * 12}.tmp"
    dead.mkdir()
    legacy = tmp_path / ".out.999999998.old"  # the naming of earlier versions
    legacy.mkdir()
    assert sorted(clean_stale_temporaries(out)) == sorted([dead, legacy])
    assert all(p.exists() for p in (mine, parent, foreign, other))


def test_stale_file_temporaries_are_cleaned(tmp_path):
    target = tmp_path / "pods.csv"
    stale = tmp_path / f".pods.csv.999999999.{'e' * 12}.tmp"
    stale.write_text("half")
    atomic_write_text(target, "done")
    assert target.read_text() == "done" and not stale.exists()


@pytest.mark.parametrize("where", ["target", "parent"])
def test_a_file_where_a_folder_is_wanted_is_refused_untouched(tmp_path, where):
    existing = tmp_path / "afile"
    existing.write_text("keep me")
    target = existing if where == "target" else existing / "sub"
    with pytest.raises(OutputPathError, match="afile"), atomic_directory(target):
        raise AssertionError("not reached")
    assert existing.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_new_folder_mode_follows_umask(tmp_path):
    with atomic_directory(tmp_path / "new") as folder:
        (folder / "x").write_text("1")
    umask = os.umask(0)
    os.umask(umask)
    assert Path(tmp_path / "new").stat().st_mode & 0o777 == 0o777 & ~umask


def test_a_folder_not_written_by_us_is_never_replaced(tmp_path):
    mine = tmp_path / "documents"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work")
    with pytest.raises(OutputPathError, match=r"documents: output folder exists and was not "
                       r"written by modalid"), atomic_directory(mine) as folder:
        (folder / "report.html").write_text("new")
    assert (mine / "thesis.tex").read_text() == "years of work"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["documents"]  # nothing left aside
    empty = tmp_path / "empty"
    empty.mkdir()
    with atomic_directory(empty) as folder:
        (folder / "report.html").write_text("new")
    assert (empty / MARKER).is_file() and (empty / "report.html").read_text() == "new"
    with atomic_directory(empty) as folder:  # our own folder: replaced whole
        (folder / "second.html").write_text("again")
    assert sorted(p.name for p in empty.iterdir()) == [MARKER, "second.html"]
