"""Notes on exceptions (PEP 678), which say where an error arose or what it left behind."""

import sys


def add_note(exc: BaseException, text: str) -> None:
    """``text`` as a note on ``exc``: Python 3.11 and later print it after the error, and
    the command line prints each on a line of its own; before 3.11, nothing."""
    if hasattr(exc, "add_note"):
        exc.add_note(text)


def print_notes(exc: BaseException, stream=None) -> None:
    """Each note of ``exc`` on a line of its own, indented, on ``stream`` (default
    ``sys.stderr``): how the command line shows them under its one-line error."""
    for note in getattr(exc, "__notes__", ()):
        print(f"  {note}", file=stream or sys.stderr)
