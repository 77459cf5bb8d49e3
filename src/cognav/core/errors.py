"""Errors that are the user's to fix: the CLI prints them as one line and exits with code 2."""

from __future__ import annotations


class CognavError(Exception):
    """A problem with the user's input (a file, a field, a spec); the message names it."""


class InputFileError(CognavError):
    """A missing, unreadable or malformed input file.

    The message always starts with the file's path, e.g. ``"houses.pbz2: not a bz2 file"``.
    """

    def __init__(self, path: object, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = str(path)
        self.problem = problem


class SpecError(CognavError):
    """A scene/episode/agent SPEC string that cannot be understood."""


class UnknownCategoryError(CognavError):
    """An object category that cognav does not know."""


class ExtentError(CognavError):
    """A grid or scene larger than the configured bound (see :mod:`cognav.core.frames`),
    or with non-finite coordinates; refused before any array is allocated."""
