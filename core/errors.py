"""The toolkit's exception hierarchy and process exit codes.

Every error a user can cause is a ``TopicsError`` whose message names the culprit (file, node,
value), what is allowed, and the fix. The command-line tools turn it into one line on stderr and
the exit code of its class; anything else is a bug and exits with ``ExitCode.UNEXPECTED``.
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    OK = 0
    UNEXPECTED = 1
    USAGE = 2  # bad command line, config, or input file
    CHECK_FAILED = 3  # a parity, threshold or numerical check failed
    PARTIAL = 4  # done, but some inputs were skipped (listed in the command's summary)


class TopicsError(Exception):
    """Base class of every error caused by the user's input or environment."""

    exit_code: ExitCode = ExitCode.USAGE


class ConfigError(TopicsError):
    """A configuration value is out of range or unknown."""


class TaxonomyError(TopicsError):
    """A taxonomy file or tree is malformed."""


class ProtocolError(TopicsError):
    """A protocol file is malformed or does not fit the taxonomy."""


class DataError(TopicsError):
    """A dataset folder, image or label file is missing, unreadable or inconsistent."""


class CheckpointError(TopicsError):
    """A checkpoint is missing, truncated, of another kind, or does not fit the run."""


class ExportError(TopicsError):
    """An ONNX export cannot be produced."""


class MetadataError(TopicsError):
    """An ONNX model lacks our metadata or carries broken metadata."""


class CheckFailedError(TopicsError):
    """A numerical or quality check failed (parity gate, NaN loss, threshold)."""

    exit_code = ExitCode.CHECK_FAILED


class NonFiniteError(CheckFailedError):
    """A tensor that must be finite holds NaN or infinity."""
