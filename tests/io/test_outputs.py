"""Outputs: checked before any work, never over an input, written all or nothing."""

import os
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hardpoints.errors import OutputError
from hardpoints.io import STDOUT, check_outputs, write_outputs
from hardpoints.io._outputs import _UNKNOWN_SPACE, STALE_AFTER_S, _owner, _space


def write_all(outputs, contents):
    write_outputs((outputs[label], data) for label, data in contents.items())


# ------------------------------------------------------------------ refused before any work
def test_an_empty_path_is_refused():
    with pytest.raises(OutputError, match=r"^--output '': an empty path; give a file name$"):
        check_outputs({"--output": ""})


def test_a_missing_folder_is_named_as_the_user_wrote_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(OutputError, match=r"^cannot write results/r\.json: no such folder 'results'; create"):
        check_outputs({"--output": "results/r.json"})


def test_a_file_as_the_folder_is_refused(tmp_path):
    (tmp_path / "a").write_text("x")
    with pytest.raises(OutputError, match=r"a/r\.json: '.*/a' is not a folder$"):
        check_outputs({"--output": tmp_path / "a" / "r.json"})


def test_a_folder_is_refused(tmp_path):
    with pytest.raises(OutputError, match=r"it is a folder, not a regular file; name a file in it"):
        check_outputs({"--output": tmp_path})


def test_a_character_device_is_refused():
    with pytest.raises(
        OutputError, match=r"^cannot write /dev/null: it is a character device, not a regular"
    ):
        check_outputs({"--output": "/dev/null"})


def test_a_fifo_is_refused(tmp_path):
    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(OutputError, match="it is a FIFO"):
        check_outputs({"--csv": tmp_path / "pipe"})


def test_a_socket_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a short path: AF_UNIX paths are limited to about 100 bytes
    server = socket.socket(socket.AF_UNIX)
    try:
        server.bind("sock")
        with pytest.raises(OutputError, match="it is a socket"):
            check_outputs({"--csv": "sock"})
    finally:
        server.close()


def test_a_symlink_to_a_device_is_refused(tmp_path):
    (tmp_path / "link").symlink_to("/dev/null")
    with pytest.raises(OutputError, match="link: it is a character device"):
        check_outputs({"--output": tmp_path / "link"})


@pytest.mark.parametrize("spelling", ["marks.csv", "./marks.csv", "sub/../marks.csv", "link.csv", "hard.csv"])
def test_an_output_that_is_an_input_is_refused_however_it_is_spelt(tmp_path, monkeypatch, spelling):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    (tmp_path / "marks.csv").write_text("data")
    (tmp_path / "link.csv").symlink_to("marks.csv")
    os.link(tmp_path / "marks.csv", tmp_path / "hard.csv")
    with pytest.raises(OutputError) as error:
        check_outputs({"--output": spelling}, {"the measurement": ["marks.csv"]})
    assert str(error.value) == (
        f"--output {Path(spelling)} is the measurement marks.csv: hardpoints never writes over its inputs; "
        "choose another output path"
    )
    assert (tmp_path / "marks.csv").read_text() == "data"


def test_two_outputs_on_one_file_are_refused(tmp_path):
    (tmp_path / "other").symlink_to(tmp_path / "r.json")  # a dangling link to the first output
    with pytest.raises(OutputError, match=r"--output .*r\.json and --csv .*r\.json are the same file"):
        check_outputs({"--output": tmp_path / "r.json", "--csv": tmp_path / "r.json"})
    with pytest.raises(OutputError, match="are the same file"):
        check_outputs({"--output": tmp_path / "r.json", "--csv": tmp_path / "other"})


def test_standard_output_only_where_allowed_and_once():
    checked = check_outputs({"--output": STDOUT}, stdout=("--output",))
    assert checked["--output"].is_stdout
    with pytest.raises(OutputError, match="standard output is not available for this output"):
        check_outputs({"--iges": STDOUT}, stdout=("--output",))
    with pytest.raises(OutputError, match="--output and --csv both write to standard output"):
        check_outputs({"--output": "-", "--csv": "-"}, stdout=("--output", "--csv"))


def test_none_outputs_are_skipped(tmp_path):
    assert list(check_outputs({"--output": None, "--csv": tmp_path / "j.csv"})) == ["--csv"]


# ------------------------------------------------------------------ written all or nothing
def test_a_symlink_is_followed_and_stays_a_link(tmp_path):
    (tmp_path / "real.json").write_text("old")
    (tmp_path / "link.json").symlink_to("real.json")
    outputs = check_outputs({"--output": tmp_path / "link.json"})
    write_all(outputs, {"--output": "new"})
    assert (tmp_path / "link.json").is_symlink()
    assert (tmp_path / "real.json").read_text() == "new"


def test_the_mode_of_a_replaced_file_is_kept(tmp_path):
    path = tmp_path / "r.json"
    path.write_text("old")
    path.chmod(0o640)
    write_all(check_outputs({"o": path}), {"o": "new"})
    assert stat.S_IMODE(path.stat().st_mode) == 0o640 and path.read_text() == "new"


def test_text_is_written_as_utf8_and_bytes_as_they_are(tmp_path):
    outputs = check_outputs({"a": tmp_path / "a.txt", "b": tmp_path / "b.bin"})
    write_all(outputs, {"a": "é\n", "b": b"\x00\xff"})
    assert (tmp_path / "a.txt").read_bytes() == "é\n".encode() and (
        tmp_path / "b.bin"
    ).read_bytes() == b"\x00\xff"


def _earlier(tmp_path):
    """Two earlier outputs and a path that does not exist yet."""
    (tmp_path / "one.json").write_text("earlier one")
    (tmp_path / "two.csv").write_text("earlier two")
    outputs = check_outputs(
        {"one": tmp_path / "one.json", "two": tmp_path / "two.csv", "three": tmp_path / "three.igs"}
    )
    return outputs, {"one": "new one", "two": "new two", "three": "new three"}


def test_a_failed_rename_restores_every_earlier_file(tmp_path, monkeypatch, snapshot):
    outputs, contents = _earlier(tmp_path)
    before = snapshot(tmp_path)
    real_replace = os.replace
    calls = []

    def replace(source, target):
        calls.append(target)
        if len(calls) == 3:  # the third output: the first two are already in place
            raise OSError(28, "No space left on device")
        return real_replace(source, target)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(OutputError, match=r"^cannot write .*three\.igs: No space left on device$") as error:
        write_all(outputs, contents)
    assert ".tmp" not in str(error.value) and ".bak" not in str(error.value)
    monkeypatch.setattr(os, "replace", real_replace)
    assert snapshot(tmp_path) == before


def test_an_interrupt_while_writing_leaves_every_file_as_it_was(tmp_path, monkeypatch, snapshot):
    outputs, contents = _earlier(tmp_path)
    before = snapshot(tmp_path)
    real_fdopen = os.fdopen
    opened = []

    def fdopen(fd, *args, **kwargs):
        opened.append(fd)
        if len(opened) == 2:
            os.close(fd)
            raise KeyboardInterrupt
        return real_fdopen(fd, *args, **kwargs)

    monkeypatch.setattr(os, "fdopen", fdopen)
    with pytest.raises(KeyboardInterrupt):
        write_all(outputs, contents)
    assert snapshot(tmp_path) == before


def test_a_folder_removed_after_the_check_fails_naming_the_users_path(tmp_path, snapshot):
    (tmp_path / "out").mkdir()
    outputs = check_outputs({"one": tmp_path / "one.json", "two": tmp_path / "out" / "two.csv"})
    (tmp_path / "out").rmdir()
    before = snapshot(tmp_path)
    with pytest.raises(OutputError, match=r"^cannot write .*out/two\.csv: No such file or directory$"):
        write_all(outputs, {"one": "1", "two": "2"})
    assert snapshot(tmp_path) == before


def test_a_complete_run_leaves_no_temporary_or_backup(tmp_path):
    outputs, contents = _earlier(tmp_path)
    write_all(outputs, contents)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.json", "three.igs", "two.csv"]
    assert [(tmp_path / n).read_text() for n in ("one.json", "two.csv", "three.igs")] == [
        "new one",
        "new two",
        "new three",
    ]


# ------------------------------------------------------------------ the rules, fuzzed
NAMES = ["a", "b", "c", "d/e", "d/f", "d", "g/h"]


@st.composite
def layouts(draw):
    """A small folder: regular files, a folder, symlinks (some dangling), hard links, a FIFO."""
    kinds = {}
    for name in ["a", "b", "c"]:
        kinds[name] = draw(st.sampled_from(["file", "missing", "link", "hard", "fifo"]))
    return kinds, draw(st.sampled_from(["a", "b", "c"]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    layout=layouts(),
    outputs=st.lists(st.sampled_from(NAMES + ["-", ""]), min_size=1, max_size=3),
    inputs=st.lists(st.sampled_from(NAMES), max_size=2),
)
def test_the_rules_hold_for_any_layout(tmp_path_factory, layout, outputs, inputs):
    root = tmp_path_factory.mktemp("fuzz")
    kinds, link_target = layout
    (root / "d").mkdir()
    (root / "d" / "e").write_text("e")
    for name, kind in kinds.items():
        path = root / name
        if kind == "file":
            path.write_text(name)
        elif kind == "link":
            path.symlink_to(root / link_target)
        elif kind == "hard" and name != link_target and (root / link_target).is_file():
            os.link(root / link_target, path)
        elif kind == "fifo":
            os.mkfifo(path)
    state = {
        p: (p.read_bytes() if p.is_file() and not stat.S_ISFIFO(p.stat().st_mode) else None)
        for p in root.rglob("*")
    }
    labels = {f"out{k}": (name if name in ("-", "") else root / name) for k, name in enumerate(outputs)}
    input_paths = [root / name for name in inputs]
    try:
        checked = check_outputs(labels, {"an input": input_paths}, stdout=tuple(labels))
    except OutputError as error:
        assert str(error) and "\n" not in str(error)
        return
    files = [o for o in checked.values() if not o.is_stdout]
    targets = [os.path.realpath(o.target) for o in files]
    assert len(set(targets)) == len(targets)  # no two outputs on one file
    for output in files:
        assert (
            not output.target.exists()
            or output.target.is_file()
            and not stat.S_ISFIFO(output.target.stat().st_mode)
        )
        for path in input_paths:
            assert os.path.realpath(path) != os.path.realpath(output.target)
            if path.exists() and output.target.exists():
                assert not os.path.samefile(path, output.target)
    write_outputs((o, f"{o.label}\n") for o in files)
    for output in files:
        assert output.path.read_text() == f"{output.label}\n"
    for path in input_paths:  # inputs untouched
        if state.get(path) is not None:
            assert path.read_bytes() == state[path]
    for name, kind in kinds.items():  # links stay links
        if kind == "link":
            assert (root / name).is_symlink()
    assert not [p for p in root.rglob(".*") if p.name.endswith((".tmp", ".bak"))]


# ------------------------------------------------------------------ leftovers of killed writers
def _dead_owner() -> str:
    """The owner part (``<space>.<pid>.<start>``) of temporary names written by a process now ended."""
    code = "from hardpoints.io._outputs import _owner; print(_owner())"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return done.stdout.strip()


def _write_one(folder: Path, name: str = "new.csv", text: str = "new") -> None:
    write_outputs([(check_outputs({"--csv": folder / name})["--csv"], text)])


@pytest.mark.skipif(_space() == _UNKNOWN_SPACE, reason="no /proc: a writer is judged by age alone")
def test_the_leftovers_of_an_ended_writer_are_removed_by_the_next_write(tmp_path):
    owner = _dead_owner()
    leftovers = [tmp_path / f".report.html.{owner}.k3j_9xq0.tmp", tmp_path / f".result.json.{owner}.0.bak"]
    for path in leftovers:
        path.write_text("half a file")
    _write_one(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.csv"]


@pytest.mark.skipif(_space() == _UNKNOWN_SPACE, reason="no /proc: a writer is judged by age alone")
def test_a_leftover_whose_process_id_was_reused_is_removed(tmp_path):
    space, pid, start = _owner().split(".")  # this process is running, but started at another time
    (tmp_path / f".r.json.{space}.{pid}.{int(start) + 1}.abcdefgh.tmp").write_text("half")
    _write_one(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.csv"]


def test_a_temporary_file_of_this_process_is_never_removed(tmp_path):
    # while the first output is half written (its temporary in the folder), a second write, as from
    # another thread, goes into the same folder: the first one's temporary must survive it
    seen = []

    def first(handle):
        handle.write(b"first, ")
        handle.flush()
        seen.extend(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp"))
        _write_one(tmp_path, "second.csv", "second")
        handle.write(b"whole")

    write_outputs([(check_outputs({"--output": tmp_path / "first.json"})["--output"], first)])
    assert len(seen) == 1 and seen[0].startswith(f".first.json.{_owner()}.")
    assert (tmp_path / "first.json").read_text() == "first, whole"
    assert (tmp_path / "second.csv").read_text() == "second"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["first.json", "second.csv"]


WRITER = """
import sys
from hardpoints.io import check_outputs, write_outputs

def content(handle):
    handle.write(b"begun, ")
    handle.flush()
    print("writing", flush=True)
    sys.stdin.readline()  # hold the temporary open until told to go on
    handle.write(b"finished")

write_outputs([(check_outputs({"--output": sys.argv[1]})["--output"], content)])
"""


def test_a_live_concurrent_writer_keeps_its_temporary_file(tmp_path):
    writer = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(tmp_path / "theirs.json")],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert writer.stdout.readline() == "writing\n"
        (theirs,) = [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
        _write_one(tmp_path)
        assert theirs.read_text() == "begun, "
        writer.stdin.write("go on\n")
        writer.stdin.close()
        assert writer.wait(timeout=60) == 0
    finally:
        writer.kill()
        writer.wait()
    assert (tmp_path / "theirs.json").read_text() == "begun, finished"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.csv", "theirs.json"]


def test_files_that_only_look_like_leftovers_are_left(tmp_path):
    owner = _dead_owner()
    space, pid, start = owner.split(".")
    names = [
        ".r.json.k3j_9xq0.tmp",  # an older hardpoints, or another program using mkstemp
        ".r.json.12345.0.bak",
        f"r.json.{owner}.k3j_9xq0.tmp",  # not hidden
        f".r.json.{owner}.k3j_9xq0.tmpx",
        f".r.json.{owner}.K3J_9XQ0.tmp",  # mkstemp writes lower case
        f".r.json.{owner}.k3j_9xq.tmp",  # 7 characters
        f".r.json.{space.upper()}.{pid}.{start}.k3j_9xq0.tmp",
        f".r.json.{space}.0{pid}.{start}.k3j_9xq0.tmp",
        f".r.json.{owner}.100.bak",
        f".{owner}.k3j_9xq0.tmp",  # no name before the owner
    ]
    for name in names:
        (tmp_path / name).write_text("theirs")
    (tmp_path / f".d.{owner}.k3j_9xq0.tmp").mkdir()  # a folder
    (tmp_path / f".l.{owner}.k3j_9xq0.tmp").symlink_to(tmp_path / names[0])  # a link
    _write_one(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [*names, f".d.{owner}.k3j_9xq0.tmp", f".l.{owner}.k3j_9xq0.tmp", "new.csv"]
    )


@pytest.mark.parametrize("space", [_UNKNOWN_SPACE, "0123abcd"])
def test_a_leftover_that_cannot_be_checked_is_removed_after_a_day(tmp_path, space):
    # written where its process id cannot be checked here (no /proc, another machine or container):
    # judged by its age
    fresh = tmp_path / f".fresh.json.{space}.{os.getpid() + 1}.0.abcdefgh.tmp"
    old = tmp_path / f".old.json.{space}.{os.getpid() + 1}.0.abcdefgh.tmp"
    for path in (fresh, old):
        path.write_text("half")
    two_days_ago = time.time() - 2 * STALE_AFTER_S
    os.utime(old, (two_days_ago, two_days_ago))
    _write_one(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [fresh.name, "new.csv"]


def test_a_name_as_long_as_a_file_name_can_be_is_written(tmp_path):
    # the temporary's name holds the start of the target's name only: it fits in 255 bytes too
    name = "é" * 100 + "r" * 46 + ".json"  # 251 bytes
    _write_one(tmp_path, name, "whole")
    assert [p.name for p in tmp_path.iterdir()] == [name]
    _write_one(tmp_path, name, "again")  # replacing it: the backup's name fits too
    assert (tmp_path / name).read_text() == "again"
