"""The one exception type the CLI turns into a one-line message and exit code 2."""


class CliError(Exception):
    """A problem with the user's input (a bad value, a missing file), stated in one line."""
