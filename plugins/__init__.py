"""The built-in plugins. Each module is registered exactly as a third-party plugin is."""

BUILTIN = (
    "plugins.language",
    "plugins.response",
    "plugins.pointing",
    "plugins.transitions",
)
