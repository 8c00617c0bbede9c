import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def examples_dir() -> Path:
    return ROOT / "examples" / "measurements"


@pytest.fixture(scope="session")
def tiny_chain(tmp_path_factory) -> Path:
    """The tiny whole-chain campaign, run once, serially (read it, or copy it to change it)."""
    from tests.campaign_cases import run_campaign, tiny_config

    root = tmp_path_factory.mktemp("tiny_chain")
    run_campaign(tiny_config(root, wall_only=False), root / "out")
    return root / "out"


# Tests that take seconds, not milliseconds: `pytest -m "not slow"` is the inner loop.
SLOW_FIXTURES = {"tiny_chain"}  # a whole campaign, built once per session


def pytest_collection_modifyitems(config, items):
    """Markers by where a test lives and what it uses: ``liggghts`` for tests/liggghts/,
    ``slow`` for the tests that need the tiny campaign."""
    for item in items:
        if "liggghts" in Path(str(item.fspath)).parts:
            item.add_marker(pytest.mark.liggghts)
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """With DEMCAL_NO_SKIPS=1 (CI, which installs every optional tool) a skipped test
    fails: a green run there means every test ran."""
    report = yield
    if (report.skipped and os.environ.get("DEMCAL_NO_SKIPS") == "1"
            and not hasattr(report, "wasxfail")):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped where no test may skip (DEMCAL_NO_SKIPS=1): {reason}"
    return report


def pytest_terminal_summary(terminalreporter):
    """The engine's compile in this test process (CI starts from a cold cache): its
    seconds, the specialisations compiled and where numba cached them. Subprocesses a test
    starts compile (or load) on their own."""
    import sys

    jit = sys.modules.get("demcal.engine.jit")
    if jit is None:
        return
    terminalreporter.write_line(
        f"demcal engine: {jit.COMPILE.seconds:.0f} s compiling {jit.COMPILE.kernels} "
        f"specialisations in the test process (0: all loaded from the cache); cache: "
        f"{jit.cache_folder()}")
