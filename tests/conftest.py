import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

#: The file that says the kernels compiled for the generic x86-64 CPU are in numba's cache, for the
#: test that runs them (``tests/report/test_reproduce.py``).
GENERIC_READY_ENV = "ADPILOT_TEST_GENERIC_READY"
_generic: subprocess.Popen | None = None
_generic_dir: str | None = None


def wait_for_generic_kernels(timeout_s: float = 600.0) -> None:
    """Wait until the session's generic-CPU compile (if it started one) has ended, however it ended."""
    import time

    ready = os.environ.get(GENERIC_READY_ENV)
    t0 = time.monotonic()
    while ready and not Path(ready).exists() and time.monotonic() - t0 < timeout_s:
        time.sleep(0.2)


def pytest_sessionstart(session):
    """Before any test worker starts: numba's cache warmed once, for this CPU (in this process), then
    for the generic x86-64 CPU in a second process that runs beside the tests.

    Without it every worker, and every process a test starts before the cache holds the kernels,
    compiles them again (≈ 70 s of CPU each on a fresh clone). The generic compile starts after this
    CPU's, not beside it: the two share numba's index files.
    """
    global _generic, _generic_dir
    if hasattr(session.config, "workerinput"):  # an xdist worker: its controller did this
        return
    from adpilot.sim import compiled_available
    from adpilot.sim.warm import warm_up

    if not compiled_available():
        return
    warm_up()
    _generic_dir = tempfile.mkdtemp(prefix="adpilot-generic-kernels-")
    ready = Path(_generic_dir) / "done"
    os.environ[GENERIC_READY_ENV] = str(ready)  # the workers inherit it
    code = (  # the file is written however it ends: the test then compiles what is missing itself
        "import pathlib, sys\nfrom adpilot.sim.warm import warm_up\n"
        "try:\n    warm_up(('linear',))\nfinally:\n    pathlib.Path(sys.argv[1]).write_text('done')\n"
    )
    _generic = subprocess.Popen(
        [sys.executable, "-c", code, str(ready)],
        env={**os.environ, "NUMBA_CPU_NAME": "generic"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def pytest_sessionfinish(session, exitstatus):
    if _generic is not None and _generic.poll() is None:
        _generic.kill()
        _generic.wait()
    if _generic_dir is not None:
        shutil.rmtree(_generic_dir, ignore_errors=True)


@pytest.fixture(scope="session")
def paper_bounds(tmp_path_factory):
    """A function that puts the reproduction's time-optimal bounds (``bounds.json``) into an output folder.

    They are computed once per test process by the reproduction's own :func:`compute_bounds` (≈ 4 s of
    LPs), so a test of something else that runs ``reproduce`` finds them cached, as a resumed run does.
    The ``quick`` reproduction in ``tests/report/test_reproduce.py`` computes its own from scratch.
    """
    from adpilot.experiments.paper import MODE_RUDDER, MODE_SCENARIOS, compute_bounds

    src = tmp_path_factory.mktemp("paper-bounds")
    compute_bounds(src, MODE_SCENARIOS["realistic"], MODE_RUDDER["realistic"], quiet=True)

    def put(out: Path) -> Path:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src / "bounds.json", out / "bounds.json")
        return out

    return put
