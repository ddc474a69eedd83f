"""Errors that are the user's to fix: reported as one line and a non-zero exit, no traceback."""


class UserError(Exception):
    """Bad input: a config value, a name, a path. The message says what is wrong and what is
    allowed."""


class ConfigError(UserError):
    """A config value or key that the schemas reject."""


class PluginNotFound(UserError):
    """A config names a plugin that no registered plugin provides."""


class UnreachableGoal(ConfigError):
    """The view graph leads nowhere near the goal. ``connected``: whether the start and the
    goal are joined by a chain of views sharing the graph's floor of features (when not, the
    task is outside what any strategy could do, and sweeps count it apart)."""

    def __init__(self, message: str, connected: bool):
        super().__init__(message)
        self.connected = connected
