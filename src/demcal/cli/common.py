"""What every command shares: the typer app whose usage errors are one line, the
console, ``user_errors`` (a ``DemcalError`` as one ``error:`` line and exit code 2),
number formats and range checks, and the engine's compile notice."""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated

import typer
from rich.console import Console
from typer.core import TyperGroup

from demcal import __version__
from demcal.errors import ConfigError, DemcalError

# typer's usage errors, whether it vendors click or uses it: found from its public class
_USAGE_ERROR, _CLICK_EXCEPTION = (
    next(c for c in typer.BadParameter.__mro__ if c.__name__ == name)
    for name in ("UsageError", "ClickException"))


class _OneLineErrors(TyperGroup):
    """The command line's usage errors (a missing option, a value of the wrong type) as
    one ``error:`` line and exit code 2, like every other bad input."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        try:
            code = super().main(*args, standalone_mode=False, **kwargs)
        except _USAGE_ERROR as err:
            if type(err).__name__ == "NoArgsIsHelpError":  # bare `demcal`: the help
                err.show()
                code = err.exit_code
            else:
                where = f" (see {err.ctx.command_path} --help)" if err.ctx else ""
                typer.echo(f"error: {err.format_message()}{where}", err=True)
                code = 2
        except _CLICK_EXCEPTION as err:
            err.show()
            code = err.exit_code
        except typer.Abort:
            typer.echo("Aborted.", err=True)
            code = 1
        if not standalone_mode:
            return code
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(
    help="Calibrate DEM parameters of granular agricultural materials. Default case: "
         "soybean SN29 (Chen et al. 2024, doi:10.35633/inmateh-74-26).",
    no_args_is_help=True, pretty_exceptions_enable=False, add_completion=False,
    cls=_OneLineErrors,
)
# A pipe gets 120 columns, not 80, so the tables stay one line per row.
console = Console(width=None if sys.stdout.isatty() else 120)


@contextmanager
def user_errors() -> Iterator[None]:
    try:
        yield
    except DemcalError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=2) from None


def _version(value: bool) -> None:
    if value:
        typer.echo(f"demcal {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """demcal: DEM calibration of granular agricultural materials."""


def fmt(value: float | None, digits: int = 4) -> str:
    return "—" if value is None else f"{value:.{digits}g}"


MAX_SEED = 2**63 - 1  # numpy's SeedSequence takes any integer >= 0; this keeps it in int64


def in_range(option: str, value: int | float, low: float, high: float,
              unit: str = "") -> None:
    """Refuse an option's value outside [low, high] (or a float that is not finite)."""
    if not (math.isfinite(value) and low <= value <= high):
        raise ConfigError(f"{option} {value}: must be a number from {low:g} to "
                          f"{high:g}{' ' + unit if unit else ''}")

COMPILING = ("compiling the DEM engine for this machine: once per demcal version, up to a "
             "minute; later runs load it from numba's cache (demcal engine warm-up does it "
             "ahead)")

@contextmanager
def compile_notice(say, status=None):
    """While the engine's kernels compile: ``COMPILING`` said once (``say``), and
    ``status(text)`` (a spinner's line) told when a compile begins and ends."""
    from demcal.engine.jit import COMPILE

    said = False

    def herald(starting: bool) -> None:
        nonlocal said
        if starting and not said:
            said = True
            say(COMPILING)
        if status is not None:
            status(f"compiling the engine ({COMPILE.seconds:.0f} s so far)" if starting
                   else "running")

    COMPILE.heralds.append(herald)
    try:
        yield
    finally:
        COMPILE.heralds.remove(herald)
