"""The one error type the CLI turns into a single clear line and exit status 2."""


class BmoInputError(ValueError):
    """Bad user input: a mission file, a flag or a parameter. The message is the whole story.

    Raise it with a message that names where (file, field or flag) and what was expected; the CLI
    prints ``bmo3d: <message>`` and exits 2, with no traceback.
    """
