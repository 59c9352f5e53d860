"""One writer per results folder: a second drake-el process writing the
same folder is refused in one line, the folder left as it was."""

import os
import subprocess
import sys
import textwrap

import pytest

from drake_el.files import LOCK_NAME, holds_folder_locks, lock_folder
from drake_el.scenario import ScenarioError

HOLDER = textwrap.dedent(
    """
    import sys
    from drake_el.files import holds_folder_locks, lock_folder

    @holds_folder_locks
    def hold():
        lock_folder(sys.argv[1])
        print("locked", flush=True)
        sys.stdin.readline()  # until the test closes our stdin

    hold()
    """
)


@pytest.fixture
def held_folder(tmp_path):
    """A folder another process holds (the lock released at the end)."""
    folder = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(folder)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "locked"
        yield folder, proc.pid
    finally:
        proc.stdin.close()
        proc.wait(timeout=30)


def test_lock_folder_needs_a_scope(tmp_path):
    with pytest.raises(RuntimeError, match="holds_folder_locks"):
        lock_folder(tmp_path)


def test_a_lock_is_held_until_its_function_returns_and_is_reentrant(tmp_path):
    @holds_folder_locks
    def outer():
        lock_folder(tmp_path / "out")
        inner()  # the same process: not locked twice
        return (tmp_path / "out" / LOCK_NAME).read_text().strip()

    @holds_folder_locks
    def inner():
        lock_folder(tmp_path / "out", "outdir")

    assert outer() == str(os.getpid())
    # Released: another process takes it now.
    proc = subprocess.run(
        [sys.executable, "-c", HOLDER, str(tmp_path / "out")],
        input="\n",
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "locked", proc.stderr


def test_a_folder_another_process_writes_is_refused_naming_it(held_folder):
    folder, pid = held_folder

    @holds_folder_locks
    def write():
        lock_folder(folder, "outdir")

    with pytest.raises(ScenarioError) as e:
        write()
    assert str(e.value).startswith(f"outdir: {folder} is being written by another drake-el run")
    assert f"(process {pid})" in str(e.value)


def test_the_cli_refuses_a_held_folder_in_one_line_and_leaves_it(held_folder, run_cli):
    folder, pid = held_folder
    before = sorted(os.listdir(folder))
    code, out, err = run_cli("simulate", "--output", folder, "--t-final", "0.01")
    assert code == 2
    assert err == [
        f"drake-el: --output: {folder} is being written by another drake-el run "
        f"(process {pid}); wait for it to end or choose another folder"
    ]
    assert sorted(os.listdir(folder)) == before  # no summary.json: untouched


@pytest.mark.parametrize("kind", ["folder", "link"])
def test_a_lock_file_that_is_not_a_file_is_refused(tmp_path, kind):
    folder = tmp_path / "out"
    folder.mkdir()
    if kind == "folder":
        (folder / LOCK_NAME).mkdir()
    else:
        (folder / LOCK_NAME).symlink_to(tmp_path / "elsewhere")

    @holds_folder_locks
    def write():
        lock_folder(folder)

    with pytest.raises(ScenarioError, match=rf"^--output: cannot lock {folder}: "):
        write()
    assert not (tmp_path / "elsewhere").exists()  # a link is not followed


def test_a_second_study_on_a_held_folder_is_refused_before_any_case(held_folder):
    from support import EXAMPLES

    from drake_el.study_runs import run_study

    folder, pid = held_folder
    with pytest.raises(ScenarioError, match=rf"^--output: {folder} is being written .*{pid}"):
        run_study(EXAMPLES / "sigma_study.yaml", folder, t_final=0.01)
    assert sorted(os.listdir(folder)) == [LOCK_NAME]  # no study.json, no case
