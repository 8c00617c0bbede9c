"""The ``demcal`` command line: thin commands that load input, call the library, print.
One module per command group, each registering its commands on ``common.app`` in the
order of the chain (the help lists them so). Every ``DemcalError`` becomes one line on
stderr and exit code 2; no traceback."""

# isort: off
from demcal.cli import materials, experiment, doe, campaign, measure, engine  # noqa: F401
# isort: on
from demcal.cli.common import app
from demcal.cli.experiment import MAX_REPLICATES

__all__ = ["MAX_REPLICATES", "app", "main"]


def main() -> None:
    """Console-script entry point."""
    app(prog_name="demcal")
