"""The temporaries outputs are written into (``io.temporaries``): their names record the
writer's host, PID and start time for every output name up to 255 bytes; a run removes only
those of writers provably gone (a dead process of this host), never a live writer's or
another host's; runs writing one output at once all succeed; a Dask worker killed while it
writes leaves no temporary, whatever the length of the output's name."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, examples, write_obj
from hypothesis import given, settings
from hypothesis import strategies as st
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.io.temporaries import (
    FIELDS_LENGTH,
    NAME_MAX,
    Writer,
    dead_temporaries,
    host_id,
    process_start,
    remove_dead_temporaries,
    temporary_path,
    temporary_writer,
    this_writer,
    writer_gone,
)


def named(length: int, char: str, suffix: str) -> str:
    """A file name of exactly ``length`` bytes in UTF-8: ``char`` repeated, ASCII ``x`` to
    make up the bytes, then ``suffix`` (the whole suffix when the name has room for it)."""
    suffix = suffix if length > len(suffix) else ""
    room = length - len(suffix)
    count = room // len(char.encode())
    return char * count + "x" * (room - count * len(char.encode())) + suffix


def a_dead_writer() -> Writer:
    """The writer of a process of this host that has exited (and been reaped)."""
    child = subprocess.Popen(["sleep", "30"])
    start, _ = process_start(child.pid)
    child.kill()
    child.wait()
    return Writer(host_id(), child.pid, start)


@pytest.mark.parametrize("char", ["a", "é", "日", "🙂"])
@pytest.mark.parametrize("suffix", [".png", ".EXR", ".d", ".dependencies-of-the-render"])
def test_every_name_length_round_trips_through_the_pattern(tmp_path, char, suffix):
    """Output names of every length 1..255 bytes, of 1- to 4-byte characters: the temporary's
    name fits in 255 bytes, the file system takes it, it records its writer, and the dead
    writer's temporary is what the clean-up finds (and removes)."""
    writer = a_dead_writer()
    for length in range(1, NAME_MAX + 1):
        path = tmp_path / named(length, char, suffix)
        assert len(os.fsencode(path.name)) == length
        tmp = temporary_path(path, writer)
        assert len(os.fsencode(tmp.name)) <= NAME_MAX and tmp.parent == tmp_path
        assert temporary_writer(path, tmp.name) == writer
        tmp.touch()
        assert dead_temporaries([path]) == [tmp]
        remove_dead_temporaries([path])
        assert not tmp.exists()
    assert list(tmp_path.iterdir()) == []


NAMES = st.text(st.characters(codec="utf-8", exclude_characters="/\0"), min_size=1).filter(
    lambda name: name not in (".", "..") and len(name.encode()) <= NAME_MAX)


@settings(max_examples=examples(200), deadline=None)
@given(name=NAMES)
def test_any_output_name_gives_a_temporary_that_records_its_writer(name):
    """Any file name up to 255 bytes of UTF-8: its temporary's name fits in 255 bytes,
    is hidden, lies beside it and gives back its writer; the temporary of a longer name
    (both within the length kept whole) is not taken for one of it."""
    path = Path("/folder") / name
    tmp = temporary_path(path)
    assert len(os.fsencode(tmp.name)) <= NAME_MAX and tmp.name.startswith(".")
    assert tmp.parent == path.parent and "/" not in tmp.name
    assert temporary_writer(path, tmp.name) == this_writer()
    if len(name.encode()) < 150:
        assert temporary_writer(path.with_name(name + "x"), tmp.name) is None
        assert temporary_writer(path, temporary_path(path.with_name(name + "x")).name) is None


def test_names_that_are_not_temporaries_are_not_taken(tmp_path):
    path = tmp_path / "a.png"
    tmp = temporary_path(path)
    assert temporary_writer(path, "a.png") is None
    assert temporary_writer(path, tmp.name.replace(".tmp.png", ".tmp.exr")) is None
    assert temporary_writer(path, tmp.name[:-1]) is None
    fields = tmp.name[len(".a.png."):-len(".tmp.png")]
    assert temporary_writer(path, f".a.png.{fields.upper()}.tmp.png") is None
    assert temporary_writer(tmp_path / "b.png", tmp.name) is None
    assert temporary_writer(tmp_path / "a.png.b.png", tmp.name) is None


def test_the_temporaries_of_many_outputs_are_found_in_one_listing(tmp_path):
    """Outputs of several folders and suffixes at once (the client after a cluster run):
    each dead writer's temporary found, a live one's and an unrelated hidden file not."""
    dead, me = a_dead_writer(), this_writer()
    outputs = [tmp_path / "a.png", tmp_path / "b.exr", tmp_path / "sub" / "a.png",
               tmp_path / ("c" * 250 + ".tif")]
    (tmp_path / "sub").mkdir()
    left = [temporary_path(path, dead) for path in outputs]
    for path in [*left, temporary_path(outputs[0], me), tmp_path / ".hidden"]:
        path.touch()
    assert dead_temporaries(outputs) == sorted(left)
    assert dead_temporaries(outputs[1:2]) == [left[1]]
    remove_dead_temporaries(iter(outputs))
    assert not any(path.exists() for path in left)


def test_names_of_other_bytes_have_other_temporaries_in_utf_8(tmp_path):
    """Names that differ in a byte that is not UTF-8 (``a\\xffb.png``, ``ab.png``, and
    ``a%FFb.png``, its escape) and names cut inside a character or after such a byte:
    each temporary's name is UTF-8 (as OpenImageIO takes names), fits in 255 bytes and
    round-trips through the file system, and one output's clean-up finds its own dead
    temporaries and none of the others'."""
    writer = a_dead_writer()
    names = [b"a\xffb.png", b"ab.png", b"a%FFb.png", b"a%25FFb.png", b"a\xc3.png",
             *(b"x" * k + "\u00e9\u65e5".encode() * 40 + b".png" for k in range(4)),
             *(b"x" * k + b"\xff" * 200 + b".png" for k in range(4)),
             b"\xe6\x97" * 100 + b".png"]  # a character cut in the name itself, repeated
    paths = [tmp_path / os.fsdecode(name) for name in names]
    temporaries = [temporary_path(path, writer) for path in paths]
    for tmp in temporaries:
        assert len(tmp.name.encode()) <= NAME_MAX  # UTF-8: encode() would raise if not
        tmp.touch()
    heads = {tmp.name[:-len(".tmp.png") - FIELDS_LENGTH] for tmp in temporaries}
    assert len(heads) == len(names)
    for path, tmp in zip(paths, temporaries, strict=True):
        assert dead_temporaries([path]) == [tmp]
    listed = {os.fsencode(name) for name in os.listdir(tmp_path)}
    assert listed == {os.fsencode(tmp.name) for tmp in temporaries}


def test_an_output_name_that_is_not_utf_8_is_written_and_cleans_up_only_its_own(tmp_path):
    """``polyshade render -o a\\xffb.png`` beside dead writers' temporaries of it and of
    ``ab.png``: the image is written (OpenImageIO writes its UTF-8 temporary) and only its
    own dead temporary removed."""
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    output, other = tmp_path / os.fsdecode(b"a\xffb.png"), tmp_path / "ab.png"
    writer = a_dead_writer()
    mine, theirs = temporary_path(output, writer), temporary_path(other, writer)
    mine.touch()
    theirs.touch()
    proc = run_cli("render", str(tmp_path / "t.obj"), "-o", str(output), "--resolution",
                   "8,8", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert sorted(tmp_path.iterdir()) == sorted([tmp_path / "t.obj", output, theirs])


def test_a_live_writers_temporary_is_kept_and_a_dead_ones_removed(tmp_path):
    """A child process alive: its temporary kept; once it is a zombie (killed, not yet
    reaped) and once reaped: removed. This process's own are kept too."""
    path = tmp_path / "x.exr"
    child = subprocess.Popen(["sleep", "30"])
    try:
        writer = Writer(host_id(), child.pid, process_start(child.pid)[0])
        theirs, mine = temporary_path(path, writer), temporary_path(path)
        theirs.touch()
        mine.touch()
        remove_dead_temporaries([path])
        assert theirs.exists() and mine.exists()
        child.kill()
        deadline = time.monotonic() + 10
        while not process_start(child.pid)[1] and time.monotonic() < deadline:
            time.sleep(0.01)
        assert writer_gone(writer)  # a zombie
    finally:
        child.kill()
        child.wait()
    assert writer_gone(writer) and dead_temporaries([path]) == [theirs]
    remove_dead_temporaries([path])
    assert sorted(tmp_path.iterdir()) == [mine]


def test_a_real_writer_killed_leaves_a_temporary_the_next_run_removes(tmp_path):
    """A fresh process makes its temporary and is killed: the name it made records it, and
    its writer is gone."""
    path = tmp_path / "x.png"
    script = ("import sys, time; from pathlib import Path; "
              "from polyshade_cli.io.temporaries import temporary_path; "
              "tmp = temporary_path(Path(sys.argv[1])); tmp.touch(); print(tmp, flush=True); "
              "time.sleep(30)")
    child = subprocess.Popen([sys.executable, "-c", script, str(path)], stdout=subprocess.PIPE,
                             text=True)
    try:
        tmp = Path(child.stdout.readline().strip())
        assert temporary_writer(path, tmp.name).pid == child.pid
        assert dead_temporaries([path]) == []  # alive
    finally:
        child.kill()
        child.wait()
        child.stdout.close()
    assert dead_temporaries([path]) == [tmp]


def test_a_writer_whose_main_thread_ended_is_alive_while_another_thread_runs(tmp_path):
    """The main thread gone (a zombie leader) while a thread that may write still runs: the
    temporary is kept; once the process is killed and reaped, removed."""
    path = tmp_path / "x.png"
    script = ("import ctypes, sys, threading, time; from pathlib import Path; "
              "from polyshade_cli.io.temporaries import temporary_path; "
              "threading.Thread(target=time.sleep, args=(30,)).start(); "
              "tmp = temporary_path(Path(sys.argv[1])); tmp.touch(); print(tmp, flush=True); "
              "ctypes.CDLL(None).pthread_exit(None)")
    child = subprocess.Popen([sys.executable, "-c", script, str(path)], stdout=subprocess.PIPE,
                             text=True)
    try:
        tmp = Path(child.stdout.readline().strip())
        deadline = time.monotonic() + 10
        while (Path(f"/proc/{child.pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
               and time.monotonic() < deadline):
            time.sleep(0.01)
        assert not process_start(child.pid)[1] and dead_temporaries([path]) == []
    finally:
        child.kill()
        child.wait()
        child.stdout.close()
    assert dead_temporaries([path]) == [tmp]


def test_other_hosts_and_unknown_processes_are_taken_to_be_alive():
    dead = a_dead_writer()
    assert writer_gone(dead)
    assert not writer_gone(dead._replace(host="0" * 12))  # another machine's: never removed
    me = this_writer()
    assert not writer_gone(me)
    assert writer_gone(me._replace(start=me.start + 1))  # this PID, another process's start
    assert not writer_gone(me._replace(start=0))  # the start unknown: the PID lives
    for pid in (0, -1, 1 << 31, (1 << 32) - 1):  # never a signal to a process group
        assert not writer_gone(me._replace(pid=pid))


def test_the_host_id_is_stable_and_covers_the_boot_and_pid_namespace():
    assert host_id() == host_id() and len(host_id()) == 12
    boot = Path("/proc/sys/kernel/random/boot_id")
    if not boot.exists():
        pytest.skip("no /proc/sys/kernel/random/boot_id (not Linux)")
    script = "from polyshade_cli.io.temporaries import host_id; print(host_id())"
    other = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           check=True).stdout.strip()
    assert other == host_id()  # another process of this host agrees


# a hook that pauses every image write of a process after its first band of 16 rows (the
# temporary then exists) until the file "go" appears in POLYSHADE_TEST_PAUSE's folder; each
# paused writer first touches "paused-PID" there. Installed through PYTHONPATH, it runs in
# every interpreter started with it: `polyshade render`, a batch and its Dask workers.
PAUSE_HOOK = '''
import os

if os.environ.get("POLYSHADE_TEST_PAUSE"):
    import time
    from pathlib import Path

    import polyshade_cli.io.image as image

    folder = Path(os.environ["POLYSHADE_TEST_PAUSE"])
    write = image._write_atomically
    image.BAND_PIXELS = 1

    def paused(path, spec, band, cancelled=None):
        def later_band(top, bottom):
            if top > 0:
                (folder / f"paused-{os.getpid()}").touch()
                deadline = time.monotonic() + 60
                while not (folder / "go").exists() and time.monotonic() < deadline:
                    time.sleep(0.01)
            return band(top, bottom)
        return write(path, spec, later_band, cancelled)

    image._write_atomically = paused
'''


def paused_env(tmp_path: Path) -> tuple[dict[str, str], Path]:
    """The environment of a process whose image writes pause (``PAUSE_HOOK``), and the
    folder of its "paused-PID" and "go" files."""
    hook, control = tmp_path / "hook", tmp_path / "control"
    hook.mkdir()
    control.mkdir()
    (hook / "sitecustomize.py").write_text(PAUSE_HOOK)
    env = {**os.environ, "POLYSHADE_TEST_PAUSE": str(control),
           "PYTHONPATH": os.pathsep.join([str(hook), str(REPO)])}
    return env, control


def wait_for(found, what: str, process: subprocess.Popen, timeout: float = 60):
    """Poll ``found()`` until it gives something true (returned), ``process`` ends or
    ``timeout`` passes (failing the test)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        if result := found():
            return result
        time.sleep(0.02)
    raise AssertionError(f"no {what}: {process.poll()=}, {process.stderr.read()}")


def write_meshes(folder: Path) -> None:
    v, f, n = shapes.icosphere(2)
    write_obj(folder / "ball.obj", v, f, n)


@pytest.mark.slow
@pytest.mark.parametrize("slow", ["render", "batch"])
def test_runs_writing_one_output_while_another_writes_it_all_succeed(tmp_path, slow):
    """A writer paused in the middle of ``out/x.png`` (its temporary on disk) while
    ``render``, a one-process ``batch --force`` and ``batch --force --workers 1`` write the
    same file: all exit 0, the paused writer's temporary is left alone, and once it goes on
    the file is its own, byte for byte (its rename came last)."""
    write_meshes(tmp_path)
    out = tmp_path / "out" / "x.png"
    (tmp_path / "m.toml").write_text('[[job]]\ninput = "ball.obj"\noutput = "out/x.png"\n'
                                     'resolution = [40, 32]\nshading = "flat"\n')
    env, control = paused_env(tmp_path)
    command = (["render", str(tmp_path / "ball.obj"), "-o", str(out), "--resolution", "40,32",
                "--shading", "phong"] if slow == "render"
               else ["batch", str(tmp_path / "m.toml"), "--force"])
    writer = subprocess.Popen([sys.executable, "-m", "polyshade_cli", *command, "--quiet"],
                              env=env, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: list(control.glob("paused-*")), "paused writer", writer)
        live = [p for p in out.parent.iterdir() if p.name.startswith(".")]
        assert len(live) == 1 and temporary_writer(out, live[0].name).pid == writer.pid
        theirs = tmp_path / "theirs.png"
        for args in (["render", str(tmp_path / "ball.obj"), "-o", str(out), "--resolution",
                      "40,32", "--shading", "flat"],
                     ["batch", str(tmp_path / "m.toml"), "--force", "--quiet"],
                     ["batch", str(tmp_path / "m.toml"), "--force", "--quiet", "--workers",
                      "1"]):
            proc = run_cli(*args)
            assert proc.returncode == 0, (args, proc.stderr)
            assert live[0].exists(), args  # the live writer's temporary is kept
        theirs.write_bytes(out.read_bytes())
        (control / "go").touch()
        assert writer.wait(timeout=60) == 0, writer.stderr.read()
    finally:
        (control / "go").touch()
        writer.kill()
        writer.wait()
        writer.stderr.close()
    assert sorted(p.name for p in out.parent.iterdir()) == ["x.png"]
    reference = tmp_path / "reference.png"
    shading = "phong" if slow == "render" else "flat"
    assert run_cli("render", str(tmp_path / "ball.obj"), "-o", str(reference), "--resolution",
                   "40,32", "--shading", shading).returncode == 0
    assert out.read_bytes() == reference.read_bytes()
    assert slow == "batch" or theirs.read_bytes() != reference.read_bytes()


@pytest.mark.slow
@pytest.mark.parametrize("length", [233, 255])
def test_a_worker_killed_while_it_writes_a_long_name_leaves_no_temporary(tmp_path, length):
    """The Dask worker writing an output of ``length`` bytes' name is killed (SIGKILL) with
    its temporary on disk: Dask runs the task again, the output is written, and no
    temporary is left."""
    write_meshes(tmp_path)
    name = named(length, "é", ".png")
    (tmp_path / "k.toml").write_text(f'[[job]]\ninput = "ball.obj"\noutput = "k/{name}"\n'
                                     'resolution = [40, 32]\n')
    env, control = paused_env(tmp_path)
    batch = subprocess.Popen([sys.executable, "-m", "polyshade_cli", "batch",
                              str(tmp_path / "k.toml"), "--workers", "2", "--quiet"],
                             env=env, stderr=subprocess.PIPE, text=True)
    out = tmp_path / "k" / name
    try:
        tmp = wait_for(lambda: out.parent.is_dir() and [
            p for p in out.parent.iterdir() if temporary_writer(out, p.name)], "temporary",
            batch)[0]
        wait_for(lambda: list(control.glob("paused-*")), "paused writer", batch)
        os.kill(temporary_writer(out, tmp.name).pid, signal.SIGKILL)
        (control / "go").touch()
        assert batch.wait(timeout=120) == 0, batch.stderr.read()
    finally:
        (control / "go").touch()
        batch.kill()
        batch.wait()
        batch.stderr.close()
    assert not tmp.exists()
    assert sorted(p.name for p in out.parent.iterdir()) == [name]
    reference = tmp_path / "reference.png"
    assert run_cli("render", str(tmp_path / "ball.obj"), "-o", str(reference), "--resolution",
                   "40,32").returncode == 0
    assert out.read_bytes() == reference.read_bytes()
