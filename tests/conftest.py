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
