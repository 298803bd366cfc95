"""``deixis fit`` on hand-made logs whose maximum-likelihood values are worked out on paper, and
on bad input: each mistake one clear line and its exit status; the input log never changes."""

from __future__ import annotations

import hashlib
import json
import math

import pytest

from dialog.commands import main
from dialog.domain import load_domain
from dialog.fit.fitting import fit_logs
from dialog.session.replay import replay

# two items around the hand (the origin): a at angle 0, b at 0.5 rad, so a ray in the table's
# plane at angle psi is |psi| from a and |psi - 0.5| from b
DOMAIN = f"""\
name: pair
items:
  - {{id: a, words: [left]}}
  - {{id: b, words: [right]}}
layouts:
  table:
    items:
      a: [1.0, 0.0, 0.0]
      b: [{math.cos(0.5)}, {math.sin(0.5)}, 0.0]
    person: {{head: [0.0, 0.0, 0.0], hand: [0.0, 0.0, 0.0]}}
    robot: {{face: [3.0, 0.0, 0.5]}}
modalities:
  language: {{model: unigram}}
  response: {{model: pvd}}
  gesture: {{sigma: 0.06, p_g: 0.3, origin: hand, threshold: 0.6}}
feedback:
  highlight: {{enabled: true}}
"""
SENSORS = {"language": "streamed", "response": "streamed", "gesture": "streamed"}


def header(text: str = DOMAIN, layout: str = "table") -> dict:
    return {
        "event": "session",
        "t": 0.0,
        "format": "deixis-session",
        "version": 1,
        "domain": "pair",
        "domain_text": text,
        "layout": layout,
        "feedback": ["highlight"],
        "modalities": ["language", "response", "gesture"],
        "policy": "sparse-sampling",
        "seed": 0,
        "rate_hz": 14.0,
        "timeout_s": None,
        "inputs": ["sim"],
        "sensors": SENSORS,
    }


class Trial:
    """The events of one trial, step by step."""

    def __init__(self, number: int, events: list, step: int = 0, t: float = 0.0):
        self.number, self.events, self.step = number, events, step  # steps go on across a session's trials
        events.append({"event": "trial", "trial": number, "status": "started", "t": t})

    def at(self, t: float, *observations: dict, action: dict) -> None:
        self.step += 1
        for o in observations:
            self.events.append({"event": "observation", "step": self.step, "t": t, "observation": o})
        self.events.append(
            {"event": "belief", "step": self.step, "trial": self.number, "t": t, "belief": {"a": 0.5, "b": 0.5}}
        )
        self.events.append({"event": "action", "step": self.step, "trial": self.number, "t": t, "action": action})

    def picked(self, item: str, t: float, desired: str | None = None) -> None:
        more = {} if desired is None else {"desired": desired}
        self.events.append({"event": "trial", "trial": self.number, "status": "picked", "item": item, "t": t, **more})


def ray(psi: float) -> dict:
    return {"kind": "gesture", "data": {"origin": [0, 0, 0], "direction": [math.cos(psi), math.sin(psi), 0]}, "time": 0}


def said(*words: str) -> dict:
    return {"kind": "speech", "data": {"words": list(words)}, "time": 0}


WAIT = {"kind": "wait"}


def ask(item: str) -> dict:
    return {"kind": "highlight", "item": item}


def pick(item: str) -> dict:
    return {"kind": "pick", "item": item}


def session_events(desired: str | None = "a") -> list:
    """Trial 1: rays 0.1 and 0.2 rad from a; three questions, the first two answered "yes" (one right
    for a, one wrong), the third not; picks a. Trial 2: one ray 0.3 rad from a; picks a."""
    events = [header()]
    one = Trial(1, events)
    one.at(0.0, ray(0.1), action=WAIT)  # wait epoch 1 ...
    one.at(0.5, ray(-0.2), action=ask("a"))  # ... brought a ray; question epoch 2 ...
    one.at(1.3, said("yes"), action=ask("b"))  # ... answered (right); question epoch 3 ...
    one.at(2.1, said("yes"), action=ask("b"))  # ... answered (wrong for a); question epoch 4 ...
    one.at(4.9, action=WAIT)  # ... not answered; wait epoch 5 ...
    one.at(5.4, action=pick("a"))  # ... brought nothing
    one.picked("a", 5.4, desired)
    two = Trial(2, events, one.step, 6.0)
    two.at(6.0, ray(0.3), action=pick("a"))
    two.picked("a", 6.0, desired)
    events.append({"event": "end", "reason": "trials", "t": 6.0, "steps": 7})
    return events


def write(path, events) -> str:
    path.write_text("".join(json.dumps(e) + "\n" for e in events))
    return str(path)


PARAMS = ["gesture.sigma", "gesture.p_g", "response.p_r", "response.p_rc"]


def values(result) -> dict:
    return {s.name: result.estimate.values[s.plugin][s.parameter.name] for s in result.estimate.slots}


def test_maximum_likelihood_matches_the_values_worked_out_by_hand(tmp_path):
    """σ² is the mean squared angle of the rays to the desired item (eq. 4.7): (0.1² + 0.2² + 0.3²)/3;
    p_g the share of waits that brought a ray: 1 of 2; p_r the share of questions answered: 2 of 3;
    p_rc maximises p_rc·(1 − p_rc) (one answer right, one wrong, eq. 7.7, 7.8): 1/2."""
    result = fit_logs([write(tmp_path / "log.jsonl", session_events())], params=PARAMS, holdout=0.0)
    found = values(result)
    assert found["gesture.sigma"] == pytest.approx(math.sqrt((0.01 + 0.04 + 0.09) / 3), abs=1e-6)
    assert found["gesture.p_g"] == pytest.approx(0.5, abs=1e-6)
    assert found["response.p_r"] == pytest.approx(2 / 3, abs=1e-6)
    assert found["response.p_rc"] == pytest.approx(0.5, abs=1e-6)
    assert result.evidence.known == 2


def test_an_uncorrected_pick_is_the_outcome_and_a_quick_no_corrects_it(tmp_path):
    """Without ``desired``, the pick is the outcome; a "no" within 3 s of it, in the next trial
    before any question, makes it unknown."""
    events = session_events(desired=None)
    assert fit_logs([write(tmp_path / "picks.jsonl", events)], params=PARAMS, holdout=0.0).evidence.known == 2
    end = events.pop()
    three = Trial(3, events, 7, 6.0)  # the trial after trial 2's pick (at 6.0 s)
    three.at(7.0, said("no"), action=pick("b"))
    three.picked("b", 7.0)
    events.append({**end, "t": 7.0, "steps": 8})
    result = fit_logs([write(tmp_path / "corrected.jsonl", events)], params=PARAMS, holdout=0.0)
    assert [t.desired for t in result.evidence.trials] == [0, None, 1]  # trial 2's pick of a was wrong


def test_em_over_unknown_outcomes_reaches_its_fixed_point(tmp_path):
    """With every outcome unknown, EM's fixed point for σ is σ² = Σ_t Σ_i q_t(i) Σθ_i² / 3, with
    q_t(i) ∝ exp(−Σθ_i² / 2σ²) (the answers favour neither item: one "yes" about each). Trial 1's
    squared angles sum to 0.05 (a) and 0.4² + 0.7² = 0.65 (b); trial 2's to 0.09 (a) and 0.04 (b)."""
    sums = [(0.05, 0.65), (0.09, 0.04)]
    sigma2 = 0.06**2
    for _ in range(1000):
        total = 0.0
        for a, b in sums:
            q_a = 1 / (1 + math.exp((a - b) / (2 * sigma2)))
            total += q_a * a + (1 - q_a) * b
        sigma2 = total / 3
    log = write(tmp_path / "log.jsonl", session_events())
    result = fit_logs([log], params=["gesture.sigma"], holdout=0.0, outcomes="em")
    assert values(result)["gesture.sigma"] == pytest.approx(math.sqrt(sigma2), abs=1e-4)
    assert result.estimate.rounds > 1


def run_fit(*argv: str) -> int:
    return main(["fit", *argv])


def digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_fitted_file_validates_and_names_its_logs(tmp_path):
    log = tmp_path / "log.jsonl"
    write(log, session_events())
    before = digest(log)
    out = tmp_path / "fitted.yaml"
    assert run_fit(str(log), "--params", ",".join(PARAMS), "--holdout", "0", "-o", str(out)) == 0
    assert digest(log) == before
    text = out.read_text()
    assert str(log) in text.splitlines()[1]
    fitted = load_domain(out)
    assert fitted.modalities["gesture"]["sigma"] == pytest.approx(math.sqrt(0.14 / 3), abs=1e-5)
    assert fitted.modalities["gesture"]["threshold"] == 0.6  # the rest as it was


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_a_log_of_another_domain_is_refused_naming_the_first_difference(tmp_path, capsys):
    ours = write(tmp_path / "ours.jsonl", session_events())
    other = session_events()
    other[0] = header(DOMAIN.replace("name: pair", "name: other"))
    theirs = write(tmp_path / "theirs.jsonl", other)
    out = tmp_path / "fitted.yaml"
    assert run_fit(ours, theirs, "-o", str(out)) == 1
    assert one_error_line(capsys) == (
        f"deixis: error: {theirs}:1: a session of domain 'other' that differs from the fit's domain 'pair' "
        "at name: 'other', the fit's 'pair' (fit one domain and layout at a time)"
    )
    assert not out.exists()
    other[0] = header(DOMAIN.replace("sigma: 0.06", "sigma: 0.07"))  # the same name, other content
    write(tmp_path / "theirs.jsonl", other)
    assert run_fit(ours, theirs, "-o", str(out)) == 1
    assert "differs from the fit's domain 'pair' at modalities.gesture.sigma: 0.07, the fit's 0.06 (" in (
        one_error_line(capsys)
    )
    assert run_fit(ours, "--domain", "pvd", "-o", str(out)) == 1
    assert "the fit's domain 'pvd' at name: 'pair', the fit's 'pvd'" in one_error_line(capsys)


def test_logs_of_other_modalities_are_refused_naming_the_line(tmp_path, capsys):
    ours = write(tmp_path / "ours.jsonl", session_events())
    other = session_events()
    other[0] = {
        **header(),
        "modalities": ["language", "gesture"],
        "sensors": {"language": "streamed", "gesture": "streamed"},
    }
    theirs = write(tmp_path / "theirs.jsonl", other)
    assert run_fit(ours, theirs, "-o", str(tmp_path / "f.yaml")) == 1
    assert one_error_line(capsys) == (
        f"deixis: error: {theirs}:1: a session with the modalities language, gesture; {ours}:1 has "
        "language, response, gesture (fit one set of modalities at a time)"
    )


def _without(events: list, index: int) -> list:
    return events[:index] + events[index + 1 :]


def _desired_unknown(events: list) -> list:
    events = [dict(e) for e in events]
    events[18]["desired"] = "z"  # trial 1's pick
    return events


# session_events()'s lines: 1 header, 2 trial 1 started, 3-18 its six steps (observation, belief,
# action), 19 trial 1 picked, 20 trial 2 started, 21-23 its step, 24 trial 2 picked, 25 end. A clean
# session (lines 1-25, two trials) and a damaged one after it (line 25 + k for its line k):
DAMAGE = {
    "header deleted": (lambda e: _without(e, 0), 26, "a 'trial' event after the session's 'end'", 2),
    "trial start deleted": (lambda e: _without(e, 19), 45, "an 'observation' event while no trial is under way", 3),
    "trial end deleted": (lambda e: _without(e, 18), 44, "trial 2 started while trial 1 is under way", 2),
    "belief deleted": (lambda e: _without(e, 6), 32, "an action for step 2 after step 1 had its action", 2),
    "action deleted": (lambda e: _without(e, 17), 43, "trial 1 picked 'a', but step 6 did not pick it", 2),
    "unknown desired": (_desired_unknown, 44, "trial 1 picked: its desired item 'z' is not the domain's", 2),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_line_out_of_place_damages_its_session_as_replay_finds_it(tmp_path, capsys, damage):
    """The damaged session's trial under way and the rest are skipped, the trials before kept: exit 3."""
    change, line, why, trials = DAMAGE[damage]
    log = write(tmp_path / "log.jsonl", session_events() + change(session_events()))
    assert len(fit_logs([log], params=PARAMS, holdout=0.0).evidence.trials) == trials
    out = tmp_path / "fitted.yaml"
    assert run_fit(log, "--params", "gesture.sigma", "--holdout", "0", "-o", str(out)) == 3
    err = capsys.readouterr().err
    assert (
        f"deixis fit: 1 damaged line: its session skipped from the trial under way (first: {log}:{line}: {why})" in err
    )
    assert out.exists()


def test_unreadable_lines_are_counted_each(tmp_path, capsys):
    lines = [json.dumps(e) for e in session_events() * 2]
    lines.insert(30, '{"event": "observation", "step": 2')  # cut short in the second session (line 31)
    lines.insert(34, "not json at all")  # (line 35), in the same session
    log = tmp_path / "torn.jsonl"
    log.write_text("\n".join(lines) + "\n")
    out = tmp_path / "fitted.yaml"
    assert run_fit(str(log), "--params", "gesture.sigma", "--holdout", "0", "-o", str(out)) == 3
    err = capsys.readouterr().err
    assert f"2 damaged lines: their sessions skipped from the trial under way (first: {log}:31:" in err
    assert len(fit_logs([str(log)], params=PARAMS, holdout=0.0).evidence.trials) == 2


def test_a_torn_last_line_is_a_note_not_a_failure(tmp_path, capsys):
    log = tmp_path / "killed.jsonl"
    log.write_text("".join(json.dumps(e) + "\n" for e in session_events()) + '{"event": "trial", "tri')
    assert run_fit(str(log), "--params", "gesture.sigma", "--holdout", "0", "-o", str(tmp_path / "f.yaml")) == 0
    assert "torn last line" in capsys.readouterr().err


def test_an_empty_log_and_an_unknown_parameter_are_one_line_each(tmp_path, capsys):
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    assert run_fit(str(empty), "-o", str(tmp_path / "f.yaml")) == 1
    assert one_error_line(capsys) == f"deixis: error: {empty}: no session in the log (not a session log, or empty)"
    log = write(tmp_path / "log.jsonl", session_events())
    assert run_fit(log, "--params", "gesture.sgima", "-o", str(tmp_path / "f.yaml")) == 1
    line = one_error_line(capsys)
    assert line.startswith("deixis: error: --params: unknown parameter 'gesture.sgima' (this model can fit: ")
    assert "gesture.sigma" in line


def test_a_log_whose_header_is_malformed_names_that_line_as_replay_does(tmp_path, capsys):
    events = session_events()
    events[0]["seed"] = "7"
    log = write(tmp_path / "log.jsonl", events)
    assert run_fit(log, "-o", str(tmp_path / "f.yaml")) == 1
    assert one_error_line(capsys) == (
        f"deixis: error: no session in the log that can be read (first: {log}:1: the 'session' event is malformed: "
        'seed: Input should be a valid integer, not a string "7")'
    )
    assert not (tmp_path / "f.yaml").exists()


def test_a_log_whose_only_trials_are_damaged_names_the_first_damaged_line(tmp_path, capsys):
    """Found in review: damage inside the first trial skips the rest of its session, so nothing is
    left to fit; the error says so and names the line, not only "no trial with observations"."""
    events = session_events()
    lines = [json.dumps(e) for e in events]
    lines[3] = '{"event": "belief", "step": "two"'  # inside trial 1: unreadable
    log = tmp_path / "log.jsonl"
    log.write_text("\n".join(lines) + "\n")
    assert run_fit(str(log), "-o", str(tmp_path / "f.yaml")) == 1
    line = one_error_line(capsys)
    assert "no trial with observations" in line and f"the first damaged line, {log}:4: " in line


def test_the_output_may_not_be_an_input(tmp_path, capsys):
    log = tmp_path / "log.jsonl"
    write(log, session_events())
    before = digest(log)
    assert run_fit(str(log), "-o", str(log)) == 1
    assert "is one of the logs" in one_error_line(capsys)
    assert digest(log) == before


def test_simulate_log_replays_and_fits(tmp_path, capsys):
    log = tmp_path / "sim.jsonl"
    assert main(["simulate", "fetch", "--trials", "12", "--person", "simple", "--log", str(log)]) == 0
    capsys.readouterr()
    replayed = replay(str(log))
    assert replayed.ok and len(replayed.sessions) == 12
    out = tmp_path / "fitted.yaml"
    assert run_fit(str(log), "--params", "gesture.sigma", "-o", str(out)) == 0
    assert load_domain(out).name == "fetch"
    lines = log.read_text().splitlines(keepends=True)
    for kind in ("session", "trial", "belief"):  # the second session's first line of each kind deleted
        index = [i for i, line in enumerate(lines) if f'"event":"{kind}"' in line][1]
        damaged = tmp_path / f"no-{kind}.jsonl"
        damaged.write_text("".join(lines[:index] + lines[index + 1 :]))
        error = next(s.error for s in replay(str(damaged)).sessions if s.error)
        capsys.readouterr()
        assert run_fit(str(damaged), "--params", "gesture.sigma", "-o", str(out)) == 3
        assert f"(first: {error})" in capsys.readouterr().err


VOICE_ONLY = """\
name: counter
items:
  - {id: latte, words: [latte, coffee]}
  - {id: espresso, words: [espresso, coffee]}
  - {id: tea, words: [tea]}
modalities:
  language: {model: unigram}
  response: {model: pvd}
feedback:
  speak: {}
  point: {enabled: false}
"""


def test_a_domain_with_a_spatial_kind_switched_off_and_no_layouts_fits(tmp_path, capsys):
    """``point: {enabled: false}`` may stay in a voice-only domain (docs/domains.md); the fit too
    compiles only the kinds the domain enables (it compiled point, which needs positions)."""
    domain = tmp_path / "counter.yaml"
    domain.write_text(VOICE_ONLY)
    log = tmp_path / "sim.jsonl"
    assert main(["simulate", str(domain), "--trials", "20", "--log", str(log)]) == 0
    capsys.readouterr()
    out = tmp_path / "fitted.yaml"
    assert run_fit(str(log), "--params", "language.p_l", "-o", str(out)) == 0, capsys.readouterr().err
    assert load_domain(out).name == "counter"


def test_simulate_will_not_log_a_domain_whose_trials_start_from_a_context_prior(tmp_path, capsys):
    log = tmp_path / "kitchen.jsonl"
    assert main(["simulate", "kitchen", "--trials", "2", "--log", str(log)]) == 1
    assert "starts a trial from its transition's prior" in one_error_line(capsys)
    assert not log.exists()


def test_without_scipy_fit_is_one_sentence_on_how_to_install_it(monkeypatch, capsys):
    import importlib.util

    from dialog.commands import main

    found = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "scipy" else found(name, *a))
    assert main(["fit", "any.jsonl", "-o", "fitted.yaml"]) == 1
    err = capsys.readouterr().err
    assert (
        err
        == "deixis: error: deixis fit needs scipy, which is not installed: pip install 'deixis[fit]' (or pip install scipy)\n"
    )


def answered_right(trials: int) -> list:
    """``trials`` trials in a session, each a question about a answered "yes", then a pick of a."""
    events = [header()]
    step = 0
    for number in range(1, trials + 1):
        t = 2.0 * number
        trial = Trial(number, events, step, t)
        trial.at(t, ray(0.1), action=ask("a"))
        trial.at(t + 0.5, said("yes"), action=pick("a"))
        trial.picked("a", t + 0.5, "a")
        step = trial.step
    events.append({"event": "end", "reason": "trials", "t": 2.0 * trials + 0.5, "steps": step})
    return events


def test_a_parameter_at_its_bound_from_fewer_than_5_trials_gets_no_interval(tmp_path):
    """Every answer right: p_rc's maximum is its bound, whose one-sided interval needs 5 trials too."""
    for trials, has_interval in ((1, False), (4, False), (5, True)):
        log = write(tmp_path / f"right-{trials}.jsonl", answered_right(trials))
        result = fit_logs([log], params=["response.p_rc"], holdout=0.0)
        assert result.estimate.values["response"]["p_rc"] == pytest.approx(0.999)
        assert (result.intervals["response.p_rc"] is not None) == has_interval, trials


def test_one_trial_one_session_and_the_logs_modalities_in_the_header(tmp_path, capsys):
    log = write(tmp_path / "one.jsonl", answered_right(1))
    out = tmp_path / "fitted.yaml"
    assert run_fit(log, "--params", "gesture.sigma", "--holdout", "0", "-o", str(out)) == 0
    captured = capsys.readouterr()
    assert "1 trial in 1 session, 1 with a known outcome" in captured.out
    text = out.read_text()
    assert "# Fitted by deixis fit from 1 trial of 1 session in:\n" in text
    assert "# the logs' modalities (--modalities): language,response,gesture\n" in text
    assert captured.err == ""  # the logs' modalities are the domain's
    events = answered_right(1)
    events[0] = {
        **header(),
        "modalities": ["language", "gesture"],
        "sensors": {"language": "streamed", "gesture": "streamed"},
    }
    write(tmp_path / "one.jsonl", events)
    assert run_fit(log, "--params", "gesture.sigma", "--holdout", "0", "-o", str(out)) == 0
    assert "# the logs' modalities (--modalities): language,gesture\n" in out.read_text()
    assert one_error_line(capsys) == (
        "deixis fit: the logs ran with --modalities language,gesture, the domain has language, response, gesture: "
        "run the fitted file with --modalities language,gesture for the model that was fitted"
    )
    from dialog.commands.fit import _modalities_note

    _modalities_note([], ["language"])  # an older log's robot, run with --modalities '': nothing to run it with
    assert one_error_line(capsys) == (
        "deixis fit: the logs ran with --modalities none, the domain has language: their robot perceived "
        "nothing, and no modality was fitted"
    )


def test_a_log_given_twice_is_fitted_once_and_an_empty_params_is_an_error(tmp_path, capsys):
    log = write(tmp_path / "log.jsonl", session_events())
    out = tmp_path / "fitted.yaml"
    again = str(tmp_path / "." / "log.jsonl")
    assert run_fit(log, again, "--params", "gesture.sigma", "--holdout", "0", "-o", str(out)) == 0
    assert one_error_line(capsys) == f"deixis fit: {again} is {log}, given before; fitted once"
    assert "from 2 trials of 1 session in:" in out.read_text()
    for empty in ("", "none", " , "):
        assert run_fit(log, "--params", empty, "-o", str(tmp_path / "f.yaml")) == 1
        assert one_error_line(capsys) == (
            f"deixis: error: --params {empty!r} names no parameter (leave --params out to fit them all)"
        )


def test_the_output_may_not_be_a_domain_file(tmp_path, capsys):
    from domains import DIRECTORY

    log = write(tmp_path / "log.jsonl", session_events())
    mine = tmp_path / "pair.yaml"
    mine.write_text(DOMAIN)
    assert run_fit(log, "--domain", str(mine), "-o", str(mine)) == 1
    assert one_error_line(capsys) == (
        f"deixis: error: -o {mine} is the --domain file: the fit never overwrites a domain; name another file"
    )
    assert mine.read_text() == DOMAIN
    shipped = DIRECTORY / "pvd.yaml"
    before = digest(shipped)
    assert run_fit(log, "-o", str(shipped)) == 1
    assert (
        one_error_line(capsys) == f"deixis: error: -o {shipped} is the shipped domain file {shipped}: name another file"
    )
    events = session_events()
    events[0] = {**header(), "domain_file": str(mine)}
    write(tmp_path / "log.jsonl", events)
    assert run_fit(log, "-o", str(mine)) == 1
    assert "is the domain file the logs were made with: the fit never overwrites a domain" in one_error_line(capsys)
    assert digest(shipped) == before and mine.read_text() == DOMAIN


def test_a_value_at_the_edge_of_its_range_is_said(tmp_path, capsys):
    """Every answer right: p_rc's maximum is its bound (0.999 written), and the table says so."""
    log = write(tmp_path / "right.jsonl", answered_right(5))
    assert run_fit(log, "--params", "response.p_rc", "--holdout", "0", "-o", str(tmp_path / "fitted.yaml")) == 0
    assert "at the edge of the allowed range: response.p_rc;" in capsys.readouterr().out
    assert run_fit(log, "--params", "gesture.sigma", "--holdout", "0", "-o", str(tmp_path / "fitted.yaml")) == 0
    assert "at the edge" not in capsys.readouterr().out


def gesture_groups(tmp_path, inserted: list[tuple[float, dict, bool]]) -> tuple[int, int]:
    """The silent and the reporting gesture groups of trial 1 of ``session_events`` with steps
    (time, observation, whether a period's step) inserted after step 1's wait."""
    events = session_events()
    at = next(i for i, e in enumerate(events) if e["event"] == "action") + 1
    added = []
    for k, (t, observation, time_update) in enumerate(inserted):
        step = 2 + k
        belief = {"event": "belief", "step": step, "trial": 1, "t": t, "belief": {"a": 0.5, "b": 0.5}}
        if not time_update:
            belief["time_update"] = False
        added += [{"event": "observation", "step": step, "t": t, "observation": observation}, belief]
    events[at:at] = added
    for e in events[at + len(added) :]:
        if "step" in e:
            e["step"] += len(inserted)
    events[-1]["steps"] += len(inserted)
    result = fit_logs([write(tmp_path / "log.jsonl", events)], params=PARAMS, holdout=0.0)
    groups = result.evidence.trials[0].groups["gesture"]
    return sum(1 for _, o in groups if not o), sum(1 for _, o in groups if o)


def test_a_measurement_step_reads_the_silences_as_the_filter_does(tmp_path):
    """A live session's measurement update alone (``time_update: false``, docs/session.md): the
    trial's own steps at 1.3, 2.1, 4.9 and 5.4 s bring no ray (those at 0.0 s and 0.5 s do)."""
    assert gesture_groups(tmp_path, []) == (4, 2)
    # a word in a period's step: the gesture was silent in it
    assert gesture_groups(tmp_path, [(0.2, said("left"), True)]) == (5, 2)
    # a word taken in after its period's step: the gesture's silence is not read again
    assert gesture_groups(tmp_path, [(0.2, said("left"), False)]) == (4, 2)
    # a ray after a period's step that read the gesture's silence: that silence is taken back
    assert gesture_groups(tmp_path, [(0.2, said("left"), True), (0.25, ray(0.1), False)]) == (4, 3)


def test_the_output_may_not_be_the_logged_domain_file_through_a_link_of_another_name(tmp_path, capsys):
    """The header records the domain file itself (links followed): ``-o`` naming the link or the
    file it points to is refused (it was passed when the link and the file had different names)."""
    real = tmp_path / "data" / "counter.yaml"
    real.parent.mkdir()
    real.write_text(VOICE_ONLY)
    link = tmp_path / "mine.yaml"
    link.symlink_to(real)
    log = tmp_path / "sim.jsonl"
    assert main(["simulate", str(link), "--trials", "8", "--log", str(log)]) == 0
    capsys.readouterr()
    assert json.loads(log.read_text().splitlines()[0])["domain_path"] == str(real.resolve())
    for output in (link, real):
        assert run_fit(str(log), "--params", "language.p_l", "-o", str(output)) == 1
        assert "is the domain file the logs were made with" in one_error_line(capsys)
    assert real.read_text() == VOICE_ONLY


def test_a_log_from_before_domain_path_still_guards_its_domain_file(tmp_path, capsys, monkeypatch):
    """A header with ``domain_folder`` but no ``domain_path``: the file is its name in that folder,
    wherever the fit runs (``domain_file`` alone is relative to where the session ran)."""
    project = tmp_path / "project"
    (project / "domains").mkdir(parents=True)
    (project / "domains" / "counter.yaml").write_text(VOICE_ONLY)
    monkeypatch.chdir(project)
    assert main(["simulate", "domains/counter.yaml", "--trials", "8", "--log", "sim.jsonl"]) == 0
    capsys.readouterr()
    lines = (project / "sim.jsonl").read_text().splitlines()
    header = json.loads(lines[0])
    header.pop("domain_path")
    (project / "old.jsonl").write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    monkeypatch.chdir(project / "domains")
    assert run_fit("../old.jsonl", "--params", "language.p_l", "-o", "counter.yaml") == 1
    assert "is the domain file the logs were made with" in one_error_line(capsys)
    assert (project / "domains" / "counter.yaml").read_text() == VOICE_ONLY
