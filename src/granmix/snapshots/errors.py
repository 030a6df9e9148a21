"""Errors of the snapshot layer: a file that is not (or no longer) a readable granmix file."""

from __future__ import annotations

from granmix.core.errors import InputError


class SnapshotFormatError(InputError):
    """A file cannot be read as granmix snapshots: names the file and what is wrong.

    It is an :class:`~granmix.core.errors.InputError` (the file is the user's input), so the CLI
    prints it as one line; ``field`` is ``"snapshot_file"`` and ``value`` the path.
    """

    def __init__(self, path, problem: str):
        super().__init__("snapshot_file", str(path), "a complete granmix snapshot file")
        self.problem = problem
        # One readable line: the path first, then the diagnosis (replaces InputError's wording).
        self.args = (f"{path}: {problem}",)

    def __str__(self) -> str:
        return self.args[0]


class OutputPathError(InputError):
    """An output location cannot be written (read-only folder, a file in place of a folder,
    disk full); names the path and the reason."""

    def __init__(self, path, problem: str):
        super().__init__("output_path", str(path), "a writable folder with free space")
        self.problem = problem
        self.args = (f"{path}: {problem}",)

    def __str__(self) -> str:
        return self.args[0]
