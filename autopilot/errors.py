"""Exception hierarchy.  Each subclasses a builtin so callers may catch either."""


class AutopilotError(Exception):
    """Base of every error the project raises on purpose."""


class ConfigError(AutopilotError, ValueError):
    """A configuration file or field is wrong; the message names the file/field."""


class ParameterError(AutopilotError, ValueError):
    """A parameter name is unknown or its value is outside its bounds."""
