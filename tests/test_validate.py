"""``deixis validate``: one bad domain file per failure mode, each with its exact report.

Every expected line is ``FILE:LINE: key.path: message`` (``FILE:LINE: message`` for a
file that is not a domain at all), the line being the fixture's real line. A message
that lists the registered plugins ends in ``…`` here and is compared up to that point,
since installed third-party plugins add names to the list.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from dialog.commands import main
from dialog.commands.schema import render
from dialog.domain.yamltree import LIBYAML
from domains import DIRECTORY as SHIPPED

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).resolve().parent / "fixtures"
BAD = FIXTURES / "bad_domains"
KNOWN = "(known: …"
# the alias bomb's entries a..g, aliases expanded: list k holds 9 of list k-1, list a 9 strings; each
# entry adds its key and its list, the document its root: 1 + sum(1 + size_k), where it passes 1,000,000
_SIZES = [10]
for _ in range(6):
    _SIZES.append(1 + 9 * _SIZES[-1])
BOMB_VALUES = 1 + sum(1 + size for size in _SIZES)
# libyaml and PyYAML's own parser word a syntax error differently
UNCLOSED = "did not find expected ',' or ']'" if LIBYAML else "expected ',' or ']', but got ':'"

EXPECTED = {
    "syntax_error": [f"6: YAML syntax error: {UNCLOSED} (while parsing a flow sequence that starts on line 5)"],
    "unknown_key": ["6: items.0.color: unknown key 'color' (the keys are: id, name, words, attributes)"],
    "wrong_type": ["3: rate_hz: Input should be a valid number, unable to parse string as a number"],
    "short_position": ["9: layouts.desk.items.cup: a position is three numbers [x, y, z] in metres; this one has 2"],
    "negative_sigma": ["17: modalities.gesture.sigma: Input should be greater than 0"],
    "probability_above_one": ["9: modalities.language.p_l: Input should be less than or equal to 1"],
    "layout_unknown_item": ["13: layouts.desk.items.mug: unknown item 'mug' (the items are: cup, pen)"],
    "layout_missing_item": ["10: layouts.desk.items: no position for item(s) pen"],
    "unheard_words": [
        "4: items.0.words.1: 'saw!' is not a word the robot can hear (it would hear ['saw']): "
        "vocabulary entries are letters and digits, with ' or - inside",
        "4: items.0.words.3: vocabulary entries are single words, not '[bold]saw[/bold]' "
        "(the robot would hear ['bold', 'saw', 'bold'])",
        "5: items.1.words.1: vocabulary entries are single words, not 'hand saw' (the robot would hear ['hand', 'saw'])",
        "5: items.1.words.2: '_' is not a word the robot can hear (it would hear nothing): "
        "vocabulary entries are letters and digits, with ' or - inside",
        "7: response_words.positive.1: 'yes!' is not a word the robot can hear (it would hear ['yes']): "
        "vocabulary entries are letters and digits, with ' or - inside",
    ],
    "items_not_mappings": [
        "3: items.0: should be a mapping of keys to values, not the text 'bread'",
        "3: items.1.id: 'brötchen' is not an id: use ASCII letters (a-z, A-Z), digits, '_' and '-', "
        "starting with a letter or digit",
    ],
    "answer_both_ways": [
        "8: response_words.negative.1: 'ok' is a positive response word too (response_words.positive.1): "
        "an answer cannot mean both yes and no",
    ],
    "empty_vocabulary": ["7: items.1.words: empty vocabulary: an item needs at least one word that refers to it"],
    "unknown_plugin": [
        f"14: modalities.gestures: unknown modality plugin 'gestures'; did you mean 'gesture'? {KNOWN}",
        f"16: feedback.wave: unknown feedback plugin 'wave' {KNOWN}",
        f"17: transition.name: unknown transition plugin 'slippery' {KNOWN}",
        f"19: policy.name: unknown solver plugin 'sparse-sampler'; did you mean 'sparse-sampling'? {KNOWN}",
    ],
    "empty": ["1: the file is empty; a domain is a mapping with 'name' and 'items'"],
    "not_a_mapping": ["2: a domain must be a mapping of keys, not a list"],
    "spatial_without_layouts": [
        "11: modalities.gesture: modality 'gesture' needs item positions, but the domain has no layouts (add a layout or remove it)",
        "13: feedback.point: feedback 'point' needs item positions, but the domain has no layouts (add a layout or remove it)",
    ],
    "duplicate_item_id": ["6: items.1.id: duplicate item id 'apple' (also items.0)"],
    "alias_bomb": [f"8: g: aliases expand the document to {BOMB_VALUES:,} values or more (the limit is 1,000,000)"],
    "recursive_alias": [
        "3: items: a recursive alias: an alias inside its own anchor makes a value that contains itself"
    ],
    "deep_nesting": ["3: nested more than 32 levels deep (the limit is 32)"],
    "huge_integer": ["3: rate_hz: a number written with 5,000 characters (the limit is 50)"],
    "not_utf8": ["5: not UTF-8 text: byte 0xe9 in column 30 cannot be decoded (invalid continuation byte)"],
    "bad_tag": ["3: rate_hz: YAML value error: 'abc' is not a valid float (could not convert string to float: 'abc')"],
    "nan_numbers": [
        "3: rate_hz: should be a finite number, not inf",
        "10: layouts.desk.items.cup.0: should be a finite number, not nan",
        "14: feedback.point.reward: should be a finite number, not 'nan'",
        "16: actions.wait.reward: should be a finite number, not nan",
    ],
    "out_of_range": [
        "3: rate_hz: Input should be greater than or equal to 0.1",
        "4: discount: Input should be greater than 0",
        "10: actions.wait.reward: Input should be less than or equal to 1000000",
        "10: actions.wait.duration_s: Input should be greater than or equal to 0",
        "11: actions.pick.duration_s: Input should be less than or equal to 3600",
    ],
    "schema_and_reference": [
        "3: default_layout: unknown layout 'dsk'; did you mean 'desk'? (the layouts are: desk)",
        "8: items.1.words: Input should be a valid list",
        "9: items.2.id: duplicate item id 'cup' (also items.0)",
        f"20: modalities.gestur: unknown modality plugin 'gestur'; did you mean 'gesture'? {KNOWN}",
    ],
    "misspelled_keys": [
        "3: item: unknown key 'item'; did you mean 'items'?",
        "10: layouts.desk.person: missing required key 'person'",
        "13: layouts.desk.persn: unknown key 'persn'; did you mean 'person'?",
        "16: modalities.gesture.treshold: unknown key 'treshold'; did you mean 'threshold'?",
        "18: actions.wait.duration: unknown key 'duration'; did you mean 'duration_s'?",
        "19: policy.widht: unknown key 'widht'; did you mean 'width'?",
        "21: simulation.speach: unknown key 'speach'; did you mean 'speech'?",
    ],
    "broken_layout_spatial": [
        "9: layouts.desk.items.cup: a position is three numbers [x, y, z] in metres; this one has 2"
    ],
    "broken_item_in_layout": ["7: items.1.words: empty vocabulary: an item needs at least one word that refers to it"],
    "duplicate_key": [
        "10: layouts.desk.items: no position for item(s) pen",
        "12: layouts.desk.items.cup: duplicate key 'cup' (first given on line 11)",
    ],
}


def fixture(name: str) -> str:
    return str(BAD / f"{name}.yaml")


def expected_lines(name: str) -> list[str]:
    return [f"{fixture(name)}:{line}" for line in EXPECTED[name]]


def matches(line: str, expected: str) -> bool:
    if expected.endswith("…"):
        return line.startswith(expected[:-1])
    return line == expected


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "cli.py", *args], cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_every_fixture_has_an_expectation():
    assert sorted(p.stem for p in BAD.glob("*.yaml")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_domain_is_reported_with_file_line_and_key_path(name, capsys):
    status = main(["validate", fixture(name)])
    out, err = capsys.readouterr()
    assert status == 1
    assert "Traceback" not in out + err
    lines = out.splitlines()
    expected = expected_lines(name)
    assert len(lines) == len(expected), out
    for line, want in zip(lines, expected, strict=True):
        assert matches(line, want), f"{line!r} != {want!r}"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_expected_lines_point_at_the_key(name):
    """The line of each report holds the last key of its path (the fixtures are not stale)."""
    text = Path(fixture(name)).read_text(errors="replace").splitlines()
    for entry in EXPECTED[name]:
        number, path, *rest = entry.split(": ")
        keys = [part for part in path.split(".") if not part.isdigit()]
        if " " in path or not keys or not rest:  # a file-level message has no key path
            continue
        message = rest[0]
        key = keys[-2] if message.startswith("missing required key") else keys[-1]  # a missing key: its parent's line
        assert re.search(rf"\b{re.escape(key)}\b", text[int(number) - 1]), (name, entry)


def test_unknown_plugin_lists_the_known_ones(capsys):
    main(["validate", fixture("unknown_plugin")])
    out = capsys.readouterr().out.splitlines()
    assert "gesture" in out[0] and "highlight" in out[1] and "sticky" in out[2] and "sparse-sampling" in out[3]


def test_real_cli_reports_every_bad_file_without_a_traceback():
    names = sorted(EXPECTED)
    result = run_cli("validate", *(fixture(name) for name in names))
    assert result.returncode == 1
    assert "Traceback" not in result.stdout + result.stderr
    expected = [line for name in names for line in expected_lines(name)]
    lines = result.stdout.splitlines()
    assert len(lines) == len(expected), result.stdout
    for line, want in zip(lines, expected, strict=True):
        assert matches(line, want), f"{line!r} != {want!r}"


def test_shipped_domains_validate():
    files = [str(SHIPPED / f"{name}.yaml") for name in ("fetch", "pvd", "tabletop")]
    result = run_cli("validate", *files)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 3
    for line, file in zip(lines, files, strict=True):
        assert line.startswith(f"{file}: ok: domain ")


def test_shipped_names_validate(capsys):
    assert main(["validate", "fetch", "pvd", "tabletop"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in out] == ["fetch", "pvd", "tabletop"]


def test_voice_only_domain_is_valid(capsys):
    file = str(FIXTURES / "voice_only.yaml")
    assert main(["validate", file]) == 0
    assert capsys.readouterr().out == f"{file}: ok: domain 'kiosk', 3 items, layouts: no layouts (voice-only)\n"


def test_the_documented_example_is_valid():
    from dialog.domain import parse_domain

    docs = (ROOT / "docs" / "domains.md").read_text(encoding="utf-8")
    example = docs.split("## A small example", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    domain = parse_domain(example, "docs/domains.md")
    assert domain.item_ids == ["pen_1", "pen_2", "mug"]


def test_vocabulary_is_kept_as_the_robot_hears_it():
    """Upper case is folded and repeats dropped, in items' words and the response words alike."""
    from dialog.domain import parse_domain

    domain = parse_domain(
        'name: heard\nitems:\n  - {id: saw, words: [Saw, saw, s-a-w, "o\'clock"]}\n'
        "response_words: {positive: [Yes, YES, sure], negative: [No]}\n"
    )
    assert domain.items[0].words == ["saw", "s-a-w", "o'clock"]
    assert domain.response_words.positive == ["yes", "sure"] and domain.response_words.negative == ["no"]


def test_yes_and_no_are_words_not_booleans():
    """YAML 1.1 reads unquoted yes/no as booleans; domain files read them as words."""
    from dialog.domain import parse_domain

    domain = parse_domain(
        "name: d\nitems: [{id: a, words: [on, off]}]\nresponse_words: {positive: [yes], negative: [no]}\n"
    )
    assert domain.response_words.positive == ["yes"] and domain.response_words.negative == ["no"]
    assert domain.items[0].words == ["on", "off"]


def test_shipped_schema_is_current():
    shipped = (SHIPPED / "domain.schema.json").read_text(encoding="utf-8")
    assert shipped == render(), "stale: regenerate with `deixis schema -o domains/domain.schema.json`"


def test_schema_command_writes_the_schema(tmp_path, capsys):
    target = tmp_path / "schema.json"
    assert main(["schema", "-o", str(target)]) == 0
    assert json.loads(target.read_text())["$defs"]["Item"]["additionalProperties"] is False


def test_shipped_domains_match_the_schema():
    jsonschema = pytest.importorskip("jsonschema")
    import yaml

    from dialog.domain.yamltree import DomainLoader

    validator = jsonschema.Draft202012Validator(json.loads((SHIPPED / "domain.schema.json").read_text()))
    for name in ("fetch", "pvd", "tabletop"):
        data = yaml.load((SHIPPED / f"{name}.yaml").read_text(), Loader=DomainLoader)
        assert [e.message for e in validator.iter_errors(data)] == [], name
    data["modalities"]["gesture"]["sigmaa"] = 1.0  # a typo in a built-in plugin's options
    data["policy"] = {"name": "my-solver", "horizon": 3}  # a third-party solver: allowed
    assert [e.message for e in validator.iter_errors(data)] == [
        "Additional properties are not allowed ('sigmaa' was unexpected)"
    ]


def test_rays_from_an_elbow_need_an_elbow_in_every_layout(tmp_path, capsys):
    text = (
        (ROOT / "domains" / "fetch.yaml")
        .read_text()
        .replace("threshold: 0.3, origin: head}", "threshold: 0.3, origin: elbow}")
    )
    assert "origin: elbow}" in text
    path = tmp_path / "elbow.yaml"
    path.write_text(text)
    line = next(i for i, row in enumerate(text.splitlines(), start=1) if "origin: elbow}" in row)
    assert main(["validate", str(path)]) == 1
    out = capsys.readouterr().out
    assert (
        f"{path}:{line}: modalities.gesture.origin: rays start at the elbow, but layout 'unambiguous' has no person.elbow"
        in out
    )
