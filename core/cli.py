"""What every command-line tool shares: one-line errors, exit codes and logging set-up.

Command bodies stay thin: parse options, build a config, call one library function. ``run_app``
turns a ``TopicsError`` into ``error: <message>`` on stderr with the error's exit code, a usage
error into one line with exit code 2, and an unexpected exception into one line with exit code 1
(set ``TOPICS_DEBUG=1`` to see the traceback instead).
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Sequence

import typer

from topics.errors import ExitCode, TopicsError

TRAINING_PACKAGES = ("torch", "onnx", "onnxscript")
"""What ``pip install 'topics[train]'`` adds to the runtime (training, evaluation, export)."""


def make_app(help_text: str) -> typer.Typer:
    """A Typer app with plain (not boxed) output, so errors stay one line."""
    return typer.Typer(help=help_text, add_completion=False, pretty_exceptions_enable=False, rich_markup_mode=None,
                       no_args_is_help=True)


def run_app(app: typer.Typer, argv: Sequence[str] | None = None, prog_name: str | None = None) -> int:
    """Run ``app`` and return its exit code (the console-script entry points ``sys.exit`` it)."""
    command = typer.main.get_command(app)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    try:
        result = command.main(args=list(argv) if argv is not None else None, prog_name=prog_name, standalone_mode=False)
    except typer.Exit as exc:
        return exc.exit_code
    except (typer.Abort, KeyboardInterrupt):
        return _fail("interrupted", 130)
    except TopicsError as exc:
        return _fail(str(exc), exc.exit_code)
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.split(".")[0] in TRAINING_PACKAGES:
            return _fail(f"{prog_name or 'this command'} needs {exc.name.split('.')[0]}, which the runtime-only install leaves out; "
                         "install the training extra: pip install 'topics[train]'", ExitCode.USAGE)
        raise
    except Exception as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # the tool was called without arguments
            print(exc.format_message())
            return ExitCode.OK
        if _is_usage_error(exc):
            ctx = getattr(exc, "ctx", None)
            hint = f" (see {ctx.command_path} --help)" if ctx is not None else ""
            return _fail(f"{exc.format_message()}{hint}", ExitCode.USAGE)
        if os.environ.get("TOPICS_DEBUG"):
            raise
        # a bug: one line for the user, the traceback with TOPICS_DEBUG=1
        return _fail(f"unexpected {type(exc).__name__}: {exc} (set TOPICS_DEBUG=1 for the traceback)", ExitCode.UNEXPECTED)
    return int(result) if isinstance(result, int) else ExitCode.OK


def _is_usage_error(exc: Exception) -> bool:
    """Click's (or Typer's vendored click's) command-line errors: a message and an exit code."""
    return callable(getattr(exc, "format_message", None)) and isinstance(getattr(exc, "exit_code", None), int)


def toolkit_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("topics")
    except PackageNotFoundError:
        return "unknown (not installed)"


def _print_version(value: bool) -> None:
    if value:
        print(f"topics {toolkit_version()}")
        raise typer.Exit(0)


def version_option():
    """The ``--version`` option every tool's command takes (print the toolkit version and exit)."""
    return typer.Option(False, "--version", callback=_print_version, is_eager=True, help="Print the toolkit version and exit.")


def parse_size(text: str, option: str) -> tuple[int, int]:
    """'HxW' -> (height, width); ``ConfigError`` naming ``option`` otherwise."""
    from topics.errors import ConfigError

    try:
        height, width = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"{option} must look like HxW (e.g. 256x512), got {text!r}") from None
    return height, width


def _fail(message: str, code: int) -> int:
    first_line = " ".join(message.split())
    print(f"error: {first_line}", file=sys.stderr)
    return int(code)
