"""The one exception type for input a user can get wrong (a model name, a file, a value)."""


class ModelInputError(ValueError):
    """Bad user input; the message names the value and what was expected, in one line."""
