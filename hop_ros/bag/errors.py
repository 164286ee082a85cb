"""The one exception a user can cause with a bag: a missing directory, a damaged file, a bad option."""


class BagError(ValueError):
    """A one-line, user-facing problem with a bag; the message names the file and what is wrong."""
