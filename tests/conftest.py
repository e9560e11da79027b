"""Hypothesis profiles, and the scan of every error message the suite produces for NumPy reprs.

Hypothesis: random exploration on a developer's machine; under CI (CI=true) the same examples every run
(derandomized), so a landing never hangs on a new random draw.  HYPOTHESIS_PROFILE=deep hunts longer: 2000
examples where a test sets none, and the fuzz tests 20 times theirs.

Messages: every error roadheader builds passes through ``roadheader.errors._message``.  The suite sets
``errors.STRICT_ENV`` (so a message showing ``np.float64(`` / ``array(`` / ``np.int64(`` raises AssertionError
where it is built, here and in every CLI subprocess, which inherits the environment) and records every message
built in this process; a NumPy repr among them fails the session even where a test swallowed the error.  The
scan proves itself working at start-up, and the session fails if it was switched off on the way.  Under
pytest-xdist each worker scans its own tests and hands what it found to the controller (``workeroutput``),
which fails the session.

Kernels: under xdist the controller compiles the numba kernels once (tests/warm_kernels.py, two processes) while the
workers start and collect, and hands out the first tests when it is done, so that no two processes compile the same
kernel (``RH_TEST_KERNELS_WARM`` tells a nested session, and the warm-up's own children, that it is done).
"""

import fcntl
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import settings

from roadheader import errors

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("deep", max_examples=2000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "default"))

MESSAGES = {"built": 0, "numpy": [], "workers": []}
_build = errors._message


def _recorded(text):
    line = errors.one_line(str(text))
    MESSAGES["built"] += 1
    if errors.NUMPY_REPR.search(line):
        MESSAGES["numpy"].append(line)
    return _build(text)


def pytest_configure(config):
    os.environ[errors.STRICT_ENV] = "1"
    errors._message = _recorded
    # the scan works: a NumPy repr is caught where the message is built, and recorded
    with pytest.raises(AssertionError, match="NumPy repr"):
        errors.InputError("probe np.float64(1.5)")
    assert MESSAGES["numpy"] == ["probe np.float64(1.5)"]
    MESSAGES["numpy"].clear()


@pytest.fixture
def numpy_repr_probe():
    """For the test of the scan itself: the NumPy reprs it builds on purpose are not held against the session."""
    before = len(MESSAGES["numpy"])
    yield
    del MESSAGES["numpy"][before:]


#: The modules' relative cost: the seconds of their tests among the 120 slowest of a whole run (2026-12-21, 2 workers,
#: a loaded machine).  Only the order of the run depends on it (:func:`pytest_collection_modifyitems`).
WEIGHTS = {"tests/test_sweep.py": 1025, "tests/test_control.py": 788, "tests/test_readme.py": 724,
           "tests/test_benchmarks.py": 467, "tests/test_cut_wire.py": 393, "tests/test_view.py": 295,
           "tests/test_section_plan.py": 276, "tests/test_docs.py": 242, "tests/test_costs_cli.py": 235,
           "tests/test_cli.py": 209, "tests/test_guide_secure.py": 141, "tests/test_guide_opcua.py": 131,
           "tests/test_twin.py": 126, "tests/test_calibrate.py": 117, "tests/test_outputs.py": 62,
           "tests/test_errors.py": 58, "tests/test_cut_inputs.py": 48, "tests/test_guide_mqtt.py": 45,
           "tests/test_derivatives.py": 45}

#: The tests that run a twin in real time against a wall clock (a stall of a second fails them), on the worker of
#: the study's tests, after them: those start Dask clusters of two worker processes, which beside a real-time twin
#: on the other core left it without CPU for a second (the wire tests failed so at load 15).
REAL_TIME, BESIDE = ("tests/test_twin.py", "tests/test_cut_wire.py"), "tests/test_sweep.py"


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """The heavy modules first, spread over the workers (longest first to the least loaded), each module's tests
    together and in their order (its module fixtures are made once); the light modules after them, in their order.
    xdist's worksteal hands worker k the next ``len(rest) // (workers - k)`` tests, then lets an idle worker take
    the second half of another's queue: each worker's share starts with its heavy modules and ends with light
    tests, so none is left with a long test while the other has nothing to do."""
    workers = config.workerinput["workercount"] if hasattr(config, "workerinput") else 1
    modules: dict[str, list] = {}
    for item in items:
        modules.setdefault(item.nodeid.split("::")[0], []).append(item)
    weights = dict(WEIGHTS)
    for name in REAL_TIME:                 # after the study's tests, on their worker
        if name in modules and BESIDE in modules:
            modules[BESIDE] += modules.pop(name)
            weights[BESIDE] += weights.pop(name)
    shares, load = [[] for _ in range(workers)], [0.0] * workers
    for name in sorted((m for m in modules if m in weights), key=weights.get, reverse=True):
        k = load.index(min(load))
        shares[k] += modules[name]
        load[k] += weights[name]
    light = [item for name, group in modules.items() if name not in WEIGHTS for item in group]
    left = len(items)
    for k, share in enumerate(shares):
        room = max(0, left // (workers - k) - len(share)) if k < workers - 1 else len(light)
        share += light[:room]
        del light[:room]
        left -= len(share)
    items[:] = [item for share in shares for item in share]


WARM = {"procs": [], "start": 0.0}
WARM_ENV = "RH_TEST_KERNELS_WARM"


def pytest_sessionstart(session):
    """The xdist controller (before its workers start): the kernels' warm-up, in the background."""
    config = session.config
    script = Path(__file__).with_name("warm_kernels.py")
    if (hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None)
            or os.environ.get(WARM_ENV) or not script.is_file()):
        return
    os.environ[WARM_ENV] = "1"                     # the workers (spawned after this) and their children see it
    WARM["start"] = time.perf_counter()
    WARM["procs"] = [subprocess.Popen([sys.executable, str(script), part], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.PIPE, text=True) for part in ("hydraulic", "others")]


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_node_collection_finished(node, ids):
    """The controller, as each worker has collected: no test is handed out before the warm-up is done.  A failed
    warm-up is only reported (the kernels then compile where first called, as without it)."""
    procs, WARM["procs"] = WARM["procs"], []
    if not procs:
        return
    errs = [p.communicate()[1] for p in procs]             # communicate: a full pipe never blocks the child
    failed = [e.strip()[-300:] for p, e in zip(procs, errs) if p.returncode != 0]
    reporter = node.config.pluginmanager.get_plugin("terminalreporter")
    line = (f"numba kernels compiled once for the workers in {time.perf_counter() - WARM['start']:.0f} s"
            + (f"; the warm-up FAILED (the tests compile them): {failed}" if failed else ""))
    (reporter.write_line if reporter else print)(line)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """xdist's controller: a worker's problems become the session's."""
    MESSAGES["workers"].extend(getattr(node, "workeroutput", {}).get("message_problems", []))


def pytest_sessionfinish(session, exitstatus):
    problems = [f"an error message shows a NumPy repr: {m}" for m in MESSAGES["numpy"]]
    if errors._message is not _recorded or os.environ.get(errors.STRICT_ENV) != "1":
        problems.append("the scan of error messages for NumPy reprs was switched off during the session")
    problems += MESSAGES["workers"]
    if hasattr(session.config, "workeroutput"):  # an xdist worker: the controller reports and fails
        session.config.workeroutput["message_problems"] = problems
        return
    if problems:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        for p in problems:
            (reporter.write_line if reporter else print)(f"FAILED (conftest): {p}")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture
def broker(tmp_path):
    """A real MQTT broker on a free 127.0.0.1 port (tests/brokers.py: Mosquitto, else amqtt, else a skip)."""
    from brokers import Broker

    with Broker.start(tmp_path) as b:
        yield b


@pytest.fixture(scope="session")
def shared_dir(tmp_path_factory):
    """A directory every xdist worker of this run shares (their base temporary directory's parent), for what
    :func:`once` makes."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def once(directory: Path, name: str, make) -> Path:
    """``directory / name``, made by ``make(path)`` once in a run whichever worker asks first (the others wait for
    it, under a lock); a ``make`` that raised leaves nothing made, and the next to ask tries again."""
    path = directory / name
    with open(directory / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (path / ".made").exists():
            shutil.rmtree(path, ignore_errors=True)
            path.mkdir()
            make(path)
            (path / ".made").touch()
    return path
