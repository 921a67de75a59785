"""``inprocess.run_cli``, which most command-line tests use instead of a subprocess, reports
what a fresh interpreter would print: a warning or a logged warning is one more stderr line
(so the tests' one-line checks still see it), the status is ``main``'s, a hang fails, and no
signal handler or warning filter is left behind."""

from __future__ import annotations

import logging
import signal
import time
import warnings

import numpy as np
import pytest
from inprocess import CliTimeout, run_cli

import polyshade_cli.library.compose as render_module
from polyshade_cli import shapes
from polyshade_cli.errors import InputError


@pytest.fixture
def mesh(tmp_path):
    from conftest import write_obj

    v, f, _ = shapes.icosphere(1)
    return write_obj(tmp_path / "ico.obj", v, f)


def test_warnings_and_logged_warnings_are_lines_on_stderr_in_order(tmp_path, mesh,
                                                                   monkeypatch):
    def noisy(*args, **kwargs):
        warnings.warn("simulated warning", UserWarning, stacklevel=1)
        np.float32(1e38) * np.float32(10)  # an overflow: shown, as the interpreter shows it
        warnings.warn("simulated deprecation", DeprecationWarning, stacklevel=1)  # hidden
        logging.getLogger("trimesh").warning("simulated log record")
        logging.getLogger("trimesh").info("below the last-resort level")
        raise InputError(f"{mesh}: simulated")

    monkeypatch.setattr(render_module, "shade_view", noisy)
    filters = list(warnings.filters)
    proc = run_cli("render", str(mesh), "-o", str(tmp_path / "x.png"))
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert "UserWarning: simulated warning" in lines[0]
    assert any("RuntimeWarning: overflow" in line for line in lines)
    assert "simulated log record" in lines
    assert lines[-1] == f"polyshade: error: {mesh}: simulated"
    assert "deprecation" not in proc.stderr and "below" not in proc.stderr
    assert warnings.filters == filters  # pytest's own (error::RuntimeWarning) are back


def test_the_status_output_and_handlers_are_those_of_one_run(tmp_path, mesh):
    handlers = (signal.SIGTERM, signal.SIGINT, signal.SIGALRM)
    before = [signal.getsignal(signum) for signum in handlers]
    proc = run_cli("render", str(mesh), "-o", str(tmp_path / "x.png"), "--json",
                   "--resolution", "16,12", "--quiet")
    assert (proc.returncode, proc.stderr) == (0, "") and '"width": 16' in proc.stdout
    assert [signal.getsignal(signum) for signum in handlers] == before
    assert run_cli("--version").returncode == 0
    assert run_cli("render").returncode == 2
    assert [signal.getsignal(signum) for signum in handlers] == before  # after a failure too


def test_a_hang_fails_after_the_timeout(tmp_path, mesh, monkeypatch):
    monkeypatch.setattr(render_module, "shade_view", lambda *a, **k: time.sleep(30))
    start = time.monotonic()
    with pytest.raises(CliTimeout, match="no exit within 0.3 s"):
        run_cli("render", str(mesh), "-o", str(tmp_path / "x.png"), timeout=0.3)
    assert time.monotonic() - start < 5
    assert not (tmp_path / "x.png").exists()
