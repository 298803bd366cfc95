"""Cold start (issue 14): ``deixis script`` imports what it uses, and a process's imports are frozen for the collector.

Each check runs a fresh interpreter, since what a command imports is only visible in a process
that has imported nothing else. Nothing here is timed (``benchmarks/bench_coldstart.py`` times
it): a module the script path does not need is named when it creeps back in.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = """
import contextlib, io
from dialog.commands import main
with contextlib.redirect_stdout(io.StringIO()):
    assert main(["script", "pvd", "the glass"]) == 0
"""
# what the dependencies alone import (numpy's random generator is the planner's; pydantic builds a model
# and validates with it): a module they load is not the command's doing, on any version of them
DEPENDENCIES = """
import numpy, numpy.random, pluggy, pydantic, rich.console, yaml
class Model(pydantic.BaseModel):
    x: int
Model.model_validate({"x": 1})
"""
REPORT = "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"

# modules ``deixis script`` has no use for: other commands', optional extras', the simulator's and the fit's
NOT_USED = {
    "scipy",  # the fit's optimiser
    "textual",  # the TUI
    "vosk",
    "pocketsphinx",
    "sounddevice",
    "matplotlib",
    "ray",
    "websockets",  # the bridge's server
    "pomdp_py",  # deixis bench's peer
    "multiprocessing",  # the simulator's workers
    "subprocess",  # espeak-ng, only when the robot asks aloud
    "difflib",  # only to suggest the name of a misspelled hook
    "numpy.ma",  # np.unique's masked-array check, avoided in plugins.utterances
    "dialog.session",
    "dialog.speech.out",
    "dialog.speech.audio",
    "plugins.tui",
}
# packages of which the script path needs one module: the simulation section's schema (validated with
# the domain), the fitting hook's types (the built-in modalities declare them), the bridge's input source
ONLY = {
    "dialog.sim": {"dialog.sim", "dialog.sim.config"},
    "dialog.fit": {"dialog.fit", "dialog.fit.terms"},
    "plugins.bridge": {"plugins.bridge", "plugins.bridge.source"},
    "dialog.commands": {
        "dialog.commands",
        "dialog.commands.script",
        "dialog.commands.common",
        "dialog.commands.options",
    },
}


def run_python(code: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    return done.stdout


def modules_after(code: str) -> set[str]:
    return set(json.loads(run_python(code + REPORT)))


def within(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def test_the_script_command_imports_only_what_it_uses():
    imported = modules_after(SCRIPT)
    assert "dialog.script" in imported and "plugins.language" in imported  # the probe ran the command
    ours = imported - modules_after(DEPENDENCIES)
    unused = sorted(name for name in ours if any(within(name, package) for package in NOT_USED))
    assert unused == []
    for package, allowed in ONLY.items():
        assert sorted(name for name in ours if within(name, package) and name not in allowed) == [], package


def test_the_probe_sees_what_a_command_imports():
    # the same probe on a command that simulates: the check above can fail
    imported = modules_after(
        SCRIPT.replace('["script", "pvd", "the glass"]', '["simulate", "fetch", "--trials", "2", "--workers", "1"]')
    )
    assert "dialog.sim.trial" in imported


FREEZE = """
import gc, sys
sys.argv = ["deixis", "script", "pvd", "the glass"]
from dialog.commands import main
{call}
print(gc.isenabled(), gc.get_freeze_count() > 0)
"""


def test_a_process_started_by_main_freezes_its_imports_and_collects_afterwards():
    assert run_python(FREEZE.format(call="main()")).splitlines()[-1] == "True True"


def test_main_called_with_arguments_freezes_nothing_of_its_caller():
    call = 'main(["script", "pvd", "the glass"])'
    assert run_python(FREEZE.format(call=call)).splitlines()[-1] == "True False"
