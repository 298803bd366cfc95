"""The built-in plugins. Each module is registered exactly as a third-party plugin is."""

BUILTIN = (
    "plugins.language",
    "plugins.response",
    "plugins.pointing",
    "plugins.transitions",
    "plugins.context_models",
    "plugins.feedback",
    "plugins.solvers",
    "plugins.sim_input",
    "plugins.text_input",
    "plugins.speech_input",
    "plugins.speech_pocketsphinx",
    "plugins.speech_vosk",
    "plugins.bridge",
)
