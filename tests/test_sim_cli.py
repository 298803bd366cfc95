"""``deixis simulate`` and ``deixis study``: their JSON, their plot, one-line errors; the live ``sim`` source."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dialog.actions import Action
from dialog.commands import main
from dialog.domain import load_domain
from dialog.inputs import SourceContext
from dialog.model import compile_model
from plugins.sim_input import SimInput

DOMAINS = Path(__file__).resolve().parent.parent / "domains"


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_simulate_json_has_the_summary_fields(capsys):
    status, out, _ = run(
        capsys,
        "simulate",
        "fetch",
        "--layout",
        "ambiguous",
        "--trials",
        "12",
        "--workers",
        "1",
        "--json",
    )
    assert status == 0
    result = json.loads(out)
    for key in (
        "accuracy",
        "accuracy_ci95",
        "mean_time_s",
        "sd_time_s",
        "mean_questions",
        "trials",
    ):
        assert key in result
    assert result["trials"] == 12 and result["layout"] == "ambiguous" and result["policy"] == "sparse-sampling"
    low, high = result["accuracy_ci95"]
    assert low <= result["accuracy"] <= high


def test_a_modality_the_simulated_person_makes_nothing_for_is_named(capsys):
    """FETCH has no eye tracker: a robot given gaze plans for it (the thesis's model) and is told why it waits."""
    status, _, err = run(capsys, "simulate", "fetch", "--modalities", "language,gaze", "--trials", "4", "--json")
    assert status == 0
    assert err.splitlines() == [
        "deixis: note: the simulated person makes no gaze (simulation.gaze.enabled is false), but the robot "
        "plans for modality gaze at every step, as the thesis's robots did, and may wait for it: track it "
        "(simulation.gaze.enabled: true) or leave gaze out (--modalities)"
    ]
    assert run(capsys, "simulate", "pvd", "--trials", "4", "--json")[2] == ""  # PVD's person is tracked


def test_study_json_has_one_object_per_condition(capsys):
    status, out, _ = run(capsys, "study", "pvd", "--trials", "6", "--workers", "1", "--json")
    assert status == 0
    rows = json.loads(out)
    assert [r["condition"] for r in rows] == ["control", "physical", "mr"]
    assert all(r["layout"] == "table" and r["trials"] == 6 for r in rows)
    assert rows[0]["mean_questions"] == 0  # the control robot asks nothing


def test_a_condition_of_the_domain_s_own_layout_and_feedback_says_which(capsys):
    """PVD's conditions keep the domain's layout, FETCH's its feedback: the table and the JSON name
    them (they said '—' and null)."""
    status, out, _ = run(capsys, "study", "pvd", "--trials", "6", "--workers", "1", "--conditions", "control")
    assert status == 0
    assert [line.split()[:2] for line in out.splitlines() if "control" in line.split()[:2]] == [["table", "control"]]
    status, out, _ = run(capsys, "study", "fetch", "--trials", "6", "--workers", "1", "--conditions", "pomdp", "--json")
    assert status == 0 and [r["feedback"] for r in json.loads(out)] == [["point"], ["point"]]


def test_study_plot_writes_a_png(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    target = tmp_path / "fetch.png"
    status, out, _ = run(capsys, "study", "fetch", "--trials", "36", "--workers", "1", "--plot", str(target))
    assert status == 0 and "wrote" in out
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


BROKEN = (DOMAINS / "fetch.yaml").read_text().split("\nsimulation:")[0] + "\nsimulation:\n  speech: {words_per_s: -2}\n"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["study", "bakery"], "unknown study 'bakery'"),
        (["study", "fetch", "--conditions", "pomdp,sometimes"], "unknown condition 'sometimes'"),
        (["simulate", "no-such-domain", "--trials", "5"], "no-such-domain"),
        (["simulate", "fetch", "--trials", "5", "--layout", "round"], "unknown layout 'round'"),
        (["simulate", "BROKEN", "--trials", "5"], "simulation.speech.words_per_s"),
    ],
)
def test_bad_input_is_one_line_without_a_traceback(capsys, tmp_path, argv, message):
    if "BROKEN" in argv:
        path = tmp_path / "broken.yaml"
        path.write_text(BROKEN)
        argv = [str(path) if a == "BROKEN" else a for a in argv]
    status, out, err = run(capsys, *argv)
    assert status == 1 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in err


@pytest.mark.parametrize("command", ["study", "simulate"])
def test_a_trial_count_out_of_bounds_is_a_one_line_usage_error(capsys, command):
    with pytest.raises(SystemExit) as exit:
        main([command, "fetch", "--trials", "0"])
    assert exit.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"deixis {command}: error: argument --trials: expected an integer from 1 to"
    )


def test_the_live_sim_source_asks_and_answers_on_the_session_clock():
    """The source is polled in every step of the session: it gives what the person made by then."""
    model = compile_model(load_domain("fetch"), "unambiguous")
    source = SimInput().open("5", SourceContext(model, lambda: 0.0))
    assert source.polled and source.delivers["*"].streamed
    got: list = []
    source.trial_started(1, 0.0)
    ticks = [k / 20 for k in range(20 * 9 + 1)]
    asked = 3.0
    for now in ticks:
        if now == asked:
            source.robot_acted(Action("point", source.person.desired), "points", asked)
        made = source.poll(now)
        assert all(o.time <= now for o in made)
        got.extend(made)
    assert got and all(o.source == "sim" for o in got)
    times = [o.time for o in got]
    assert times == sorted(times)
    words = [w for o in got if o.kind == "speech" for w in o.data["words"]]
    assert words and set(words) <= {w.heard for w in source.person.transcript}
    answers = [w for w in source.person.transcript if w.role == "answer"]
    assert answers and answers[0].start >= asked + model.feedback["point"].duration_s


def test_simulate_takes_the_studies_clock(capsys):
    """``--clock heard``: PVD's study's clock (the trial opens at the first word the robot hears)."""
    assert main(["simulate", "pvd", "--trials", "6", "--workers", "1", "--clock", "heard"]) == 0
    assert "times from the first word the robot hears, which opens the trial" in capsys.readouterr().out
    assert main(["simulate", "pvd", "--trials", "6", "--workers", "1", "--clock", "heard", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["clock"] == "heard"
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "pvd", "--trials", "6", "--clock", "later"])
    assert stop.value.code == 2
