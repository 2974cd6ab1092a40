"""The storage layer's exceptions: one base class, three kinds of failure.

Every message names what failed and what to do; none contains a password.
"""

from __future__ import annotations


class StorageError(RuntimeError):
    """Base class: the database could not do what was asked."""


class StoreUnavailable(StorageError):
    """The database cannot be opened: unreachable server, unwritable path, missing driver,
    or a schema newer than this program."""


class NotFound(StorageError, LookupError):
    """No trainee, session, trial or ROM profile with that id or name."""


class Conflict(StorageError, ValueError):
    """The change would break a rule: a duplicate name, a built-in profile, an ended session."""
