"""SIGINT and SIGTERM at random moments of ``polyshade render``, ``batch`` and ``batch
--workers 2``: the generator of issue 24's signal findings (a SIGTERM during the local
cluster's start exited 2, "cannot reach the Dask scheduler"; Ctrl-C printed the workers'
tracebacks; an interrupted PNG made libpng print "No IDATs written into file").

Each moment is drawn from a seeded ``random.Random`` (``moments``): the signal, and its delay
after the process has its handlers in place (polyshade's first statements; before them the
interpreter's own handling applies, docs/usage.md "The JSON report and exit status"), uniform
over the length of a complete run. SIGINT goes to the process group, as the terminal's Ctrl-C
does; SIGTERM to the process. Every run must end with 130 or 143 (or 0, when the signal came
after the end) and exactly one line on stderr, leave no partial or hidden file, only images
identical to a complete run's, and no process of its local cluster. ``POLYSHADE_SIGNAL_RUNS``
(default 4) sets the runs of each test, for a longer campaign."""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from conftest import write_obj
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.errors import Terminated, handle_signals, raise_interrupted, signals_held
from polyshade_cli.io import image as image_module
from polyshade_cli.io.image import write_image

RUNS = int(os.environ.get("POLYSHADE_SIGNAL_RUNS", "4"))
MESSAGES = {"SIGINT": (130, "polyshade: interrupted\n"),
            "SIGTERM": (143, "polyshade: terminated\n")}
MANIFEST = ('[defaults]\nresolution = [320, 320]\nsamples = 2\n'
            '[[job]]\ninput = ["ball.obj", "box.obj"]\n'
            'output = "out/{model}-{shading}-{view}.png"\nshading = ["flat", "phong"]\n'
            'turntable = 2\n')


def moments(seed: int, runs: int, length: float) -> list[tuple[str, float]]:
    """``runs`` (signal name, delay in seconds) drawn from ``random.Random(seed)``: SIGINT
    or SIGTERM, the delay uniform over ``length``."""
    rng = random.Random(seed)
    return [(rng.choice(sorted(MESSAGES)), rng.uniform(0.0, length)) for _ in range(runs)]


def handles_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a handler for SIGTERM (its /proc status' SigCgt)."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        pass
    return False


@dataclass
class Run:
    """What one signalled run did: its exit status and stderr, and the processes it
    started (``psutil.Process`` by its command line, as seen while the run ran)."""

    status: int
    stderr: str
    children: dict


def signalled(args: list[str], signame: str, delay: float) -> Run:
    """Run ``polyshade ARGS`` in a session of its own and send it ``signame`` ``delay`` s
    after its handlers are in place: SIGINT to its process group, SIGTERM to it alone."""
    import psutil

    # SIGINT as the default: a background job inherits it ignored, which polyshade respects
    proc = subprocess.Popen([sys.executable, "-m", "polyshade_cli", *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    start = time.monotonic()
    while not handles_sigterm(proc.pid) and proc.poll() is None:
        assert time.monotonic() - start < 60, "no handler within 60 s"
        time.sleep(0.001)
    children: dict[object, str] = {}

    def note_children() -> None:
        try:
            for child in psutil.Process(proc.pid).children(recursive=True):
                children[child] = " ".join(child.cmdline())  # after its exec, at last
        except psutil.Error:  # the run, or a child, has just ended
            pass

    sent = time.monotonic() + delay
    while proc.poll() is None and time.monotonic() < sent:
        note_children()
        time.sleep(min(0.02, max(0.0, sent - time.monotonic())))
    if proc.poll() is None:
        if signame == "SIGINT":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
    while proc.poll() is None:
        note_children()
        time.sleep(0.02)
    _, err = proc.communicate(timeout=120)
    return Run(proc.returncode, err, children)


def check_run(run: Run, signame: str, folder: Path, complete: dict[str, bytes],
              context: str) -> None:
    """The run ended with one line and its signal's status (or 0 having made every image),
    left only images identical to ``complete`` (name: bytes) and no hidden file, and none
    of its processes outlives it (multiprocessing's resource tracker, which ends on the
    client's exit, is given 5 s)."""
    status, line = MESSAGES[signame]
    made = {p.name: p.read_bytes() for p in folder.iterdir()} if folder.is_dir() else {}
    if run.status == 0:
        assert (run.stderr, made) == ("", complete), context
    else:
        assert (run.status, run.stderr) == (status, line), context
    assert all(name in complete and data == complete[name] for name, data in made.items()), \
        (context, sorted(made))
    import psutil

    trackers = [p for p, line in run.children.items() if "resource_tracker" in line]
    left = {p.pid: line for p, line in run.children.items()
            if p not in trackers and running(p)}
    assert not left, (context, left)
    _, alive = psutil.wait_procs(trackers, timeout=5)
    assert not alive, context


def running(process) -> bool:
    """Whether a ``psutil.Process`` still runs (a zombie has ended)."""
    import psutil

    try:
        return process.is_running() and process.status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> tuple[Path, float, dict[str, bytes]]:
    """A folder with two meshes and the manifest ``m.toml`` (8 images at 320 x 320), the
    seconds a complete one-process batch of it takes from its handlers on, and its images
    (name: bytes)."""
    folder = tmp_path_factory.mktemp("signals")
    v, f, n = shapes.icosphere(3)
    write_obj(folder / "ball.obj", v, f, n)
    v, f = shapes.cube()
    write_obj(folder / "box.obj", v, f)
    (folder / "m.toml").write_text(MANIFEST)
    start = time.monotonic()
    complete = subprocess.run([sys.executable, "-m", "polyshade_cli", "batch",
                               str(folder / "m.toml"), "--quiet"], capture_output=True,
                              text=True, timeout=300)
    assert (complete.returncode, complete.stderr) == (0, "")
    images = {p.name: p.read_bytes() for p in (folder / "out").iterdir()}
    assert len(images) == 8
    return folder, time.monotonic() - start, images


def fresh_output(folder: Path) -> Path:
    """The folder's ``out``, emptied."""
    out = folder / "out"
    for path in out.iterdir() if out.is_dir() else ():
        path.unlink()
    return out


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
def test_signals_at_random_moments_of_render(scene):
    """``render`` of the manifest's first job (8 images in one command)."""
    folder, length, images = scene
    pytest.importorskip("psutil")
    args = ["render", str(folder / "ball.obj"), str(folder / "box.obj"), "-o",
            str(folder / "out" / "{model}-{shading}-{view}.png"), "--shading", "flat,phong",
            "--turntable", "2", "--resolution", "320,320", "--samples", "2", "--quiet"]
    for k, (signame, delay) in enumerate(moments(1, RUNS, length)):
        out = fresh_output(folder)
        check_run(signalled(args, signame, delay), signame, out, images,
                  f"render, {signame} after {delay:.3f} s (run {k})")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
def test_signals_at_random_moments_of_batch(scene):
    folder, length, images = scene
    pytest.importorskip("psutil")
    for k, (signame, delay) in enumerate(moments(2, RUNS, length)):
        out = fresh_output(folder)
        check_run(signalled(["batch", str(folder / "m.toml"), "--quiet"], signame, delay),
                  signame, out, images, f"batch, {signame} after {delay:.3f} s (run {k})")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
def test_signals_at_random_moments_of_batch_on_a_local_cluster(scene):
    """Half as many runs, two at least (a cluster starts slowly), over three times the
    one-process run's length: about a cluster run's here, its start, tasks and shutdown."""
    pytest.importorskip("distributed")
    folder, length, images = scene
    for k, (signame, delay) in enumerate(moments(3, max(2, RUNS // 2), 3 * length)):
        out = fresh_output(folder)
        run = signalled(["batch", str(folder / "m.toml"), "--workers", "2", "--quiet"],
                        signame, delay)
        check_run(run, signame, out, images,
                  f"batch --workers 2, {signame} after {delay:.3f} s (run {k})")


@pytest.mark.slow
def test_a_held_dashboard_port_changes_nothing_under_quiet(scene, tmp_path):
    """Dask's default dashboard port 8787 held by another process (another cluster's):
    nothing on stderr under --quiet (Dask warned on 4 lines that it took another port)."""
    pytest.importorskip("distributed")
    folder, _, images = scene
    holder = socket.socket()
    try:
        holder.bind(("", 8787))
        holder.listen()
    except OSError:  # held already, by another process: as good
        pass
    try:
        (tmp_path / "one.toml").write_text(MANIFEST.replace("ball.obj", str(folder / "ball.obj"))
                                           .replace('"box.obj"', f'"{folder / "box.obj"}"'))
        proc = run_cli("batch", str(tmp_path / "one.toml"), "--workers", "1", "--quiet",
                       "--allow-outside")
    finally:
        holder.close()
    assert (proc.returncode, proc.stderr) == (0, "")
    assert {p.name: p.read_bytes() for p in (tmp_path / "out").iterdir()} == images


@pytest.fixture
def handlers():
    """polyshade's handlers in place for the test, the previous ones back after it."""
    previous = [signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)]
    handle_signals()
    yield
    for signum, handler in zip((signal.SIGTERM, signal.SIGINT), previous, strict=True):
        signal.signal(signum, handler)


def test_a_signal_in_a_held_block_is_raised_at_its_end_and_later_ones_ignored(handlers):
    done = []
    with pytest.raises(Terminated), signals_held():
        with signals_held():
            signal.raise_signal(signal.SIGTERM)
            done.append("inner")
        done.append("outer")  # the signal waits for the outermost block
    assert done == ["inner", "outer"]
    signal.raise_signal(signal.SIGTERM)  # the run is unwinding: a second one changes nothing
    if signal.getsignal(signal.SIGINT) is raise_interrupted:  # not if pytest's is ignored
        signal.raise_signal(signal.SIGINT)


def flat_image(height: int = 3000, width: int = 2000) -> np.ndarray:
    """A linear RGBA render of one flat colour: its PNG rows compress to almost nothing."""
    image = np.zeros((height, width, 4), np.float32)
    image[..., 3] = 1.0
    return image


def test_a_png_cancelled_after_its_first_band_prints_nothing(tmp_path, capfd, monkeypatch):
    """Cancelled once its file is open (a flat image, whose first bands libpng has not yet
    flushed): nothing written, no temporary left, nothing on stderr (libpng printed "No
    IDATs written into file"); cancelled before: no file is even made."""
    cancelled = threading.Event()
    quantize = image_module.png_pixels

    def quantize_then_cancel(*args, **kwargs):
        cancelled.set()
        return quantize(*args, **kwargs)

    monkeypatch.setattr(image_module, "png_pixels", quantize_then_cancel)
    assert not write_image(tmp_path / "a.png", flat_image(), None, None, cancelled=cancelled)
    made = []
    monkeypatch.setattr(image_module, "temporary_path",
                        lambda path: made.append(path) or tmp_path / ".t.png")
    assert not write_image(tmp_path / "b.png", flat_image(), None, None, cancelled=cancelled)
    assert made == [] and list(tmp_path.iterdir()) == []
    assert capfd.readouterr().err == ""


def test_a_signal_while_a_png_is_written_leaves_nothing_and_prints_nothing(tmp_path, capfd,
                                                                            monkeypatch):
    """Terminated raised in the thread writing (the main one, for a single image) between
    two bands: it propagates, and the file is closed and removed without libpng's line."""
    quantize = image_module.png_pixels
    bands = []

    def second_band_terminated(*args, **kwargs):
        bands.append(1)
        if len(bands) == 2:
            raise Terminated
        return quantize(*args, **kwargs)

    monkeypatch.setattr(image_module, "png_pixels", second_band_terminated)
    with pytest.raises(Terminated):
        write_image(tmp_path / "a.png", flat_image(), None, None)
    assert list(tmp_path.iterdir()) == []
    assert capfd.readouterr().err == ""
