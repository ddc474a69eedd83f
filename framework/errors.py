"""Errors that are the user's to fix: reported as one line and a non-zero exit, no traceback."""


class UserError(Exception):
    """Bad input: a config value, a name, a path. The message says what is wrong and what is
    allowed."""


class ConfigError(UserError):
    """A config value or key that the schemas reject."""


class PluginNotFound(UserError):
    """A config names a plugin that no registered plugin provides."""
