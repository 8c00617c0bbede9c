import os
import shutil

import pytest


@pytest.fixture
def liggghts():
    """Skip without the binary, unless DEMCAL_REQUIRE_LIGGGHTS=1 (CI), where it must exist."""
    if shutil.which("liggghts") is None and not os.environ.get("DEMCAL_LIGGGHTS"):
        if os.environ.get("DEMCAL_REQUIRE_LIGGGHTS") == "1":
            pytest.fail("DEMCAL_REQUIRE_LIGGGHTS=1 but no liggghts binary")
        pytest.skip("liggghts not installed (Debian: apt-get install liggghts)")
