"""The Textual TUI: chat with the robot and watch its belief, its map and its decisions.

One consumer of the session loop, like the headless printer: the loop runs in a thread
worker and its events reach the screen as messages (``bridge``); stale belief updates
are dropped by ``can_replace`` instead of queued. ``deixis`` (no arguments) and
``deixis run DOMAIN`` open it through ``run_tui`` in ``app``.
"""
