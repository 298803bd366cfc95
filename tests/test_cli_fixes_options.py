"""``--modalities`` that names no modality is refused in one line naming the domain's own, by every command
that has the option; the DOMAIN help names the domains ``domains/`` ships."""

from __future__ import annotations

import pytest

from dialog.commands import build_parser, main
from domains import DIRECTORY

NO_MODALITY = (
    "deixis: error: --modalities {text!r} names no modality: give one or more, a comma list "
    "(the domain's: {own}), or leave it out for all of them\n"
)
FETCH = "language, response, gesture"
PVD = "language, response, gesture, gaze"


@pytest.mark.parametrize("text", ["", ",", " , ", "none"])
@pytest.mark.parametrize(
    ("argv", "own"),
    [
        (["script", "tabletop", "the saw"], "language, gesture"),
        (["simulate", "fetch", "--trials", "3"], FETCH),
        (["study", "pvd", "--trials", "3"], PVD),
        (["run", "pvd", "--headless"], PVD),
        (["solve", "pvd", "-o", "{tmp}/policy.json"], PVD),
    ],
)
def test_modalities_that_name_none_are_refused_naming_the_domain_s(argv, own, text, tmp_path, capsys):
    assert main([*(a.format(tmp=tmp_path) for a in argv), "--modalities", text]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == NO_MODALITY.format(text=text, own=own)


def test_an_unknown_modality_still_names_the_domain_s_and_the_installed_ones(capsys):
    assert main(["script", "fetch", "--modalities", "language,bogus", "x"]) == 1
    assert capsys.readouterr().err.startswith(
        f"deixis: error: unknown modality 'bogus' (the domain's: {FETCH}; installed: "
    )


def test_the_help_says_an_installed_modality_the_domain_lacks_may_be_added():
    """``--modalities language,tap`` on a shipped domain is a feature (docs/plugins.md): the help says so."""
    for name in ("script", "simulate", "run", "solve"):
        action = next(a for a in build_parser(name)[1][name]._actions if "--modalities" in a.option_strings)
        assert "installed ones it lacks" in action.help and "only these of the domain's" not in action.help


@pytest.mark.parametrize("command", ["script", "simulate", "run", "solve"])
def test_the_domain_help_names_every_shipped_domain(command):
    shipped = sorted(path.stem for path in DIRECTORY.glob("*.yaml"))
    assert "kitchen" in shipped
    domain = next(a for a in build_parser(command)[1][command]._actions if a.dest == "domain")
    assert domain.help.startswith(f"a domain YAML file, or a shipped name: {', '.join(shipped)}")
