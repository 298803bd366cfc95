"""A fuzzer for domain files: what validates, runs; what does not, is reported in lines.

Hypothesis mutates the shipped domains (keys deleted, renamed or added, values of the wrong
type, huge, tiny, NaN or infinite numbers, random strings, deep nesting, aliases and
recursive aliases, long word lists) and damages the text (characters inserted, the file cut
short). For each file, ``deixis validate`` (the command's ``main``, in process) must return
0 or 1 without raising or printing a traceback; a file it passes must compile for every
layout and answer one ``deixis script --json`` turn with strict JSON (no NaN).

The run is bounded: ``FUZZ_EXAMPLES`` inputs (``DEIXIS_FUZZ_EXAMPLES`` overrides it, for a
long run), a per-input deadline, and a time box after which the remaining inputs are skipped.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dialog.commands import main
from dialog.domain import load_domain
from dialog.model import compile_model
from domains import DIRECTORY

FUZZ_EXAMPLES = int(os.environ.get("DEIXIS_FUZZ_EXAMPLES", "200"))
TIME_BOX_S = float(os.environ.get("DEIXIS_FUZZ_SECONDS", "15"))
SHIPPED = {name: yaml.safe_load((DIRECTORY / f"{name}.yaml").read_text()) for name in ("fetch", "pvd", "tabletop")}

# the planner's budget and the modalities' and feedback kinds' own ranges are their plugins'
# to bound (issue 10, other parts): the fuzzer leaves these options' numbers alone
PLUGIN_NUMBERS = {"modalities", "feedback", "policy"}

EXTREMES = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -5e-324, 0, -1, 10**40, 2**63, 1e-300, "nan", "1e999"]
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.one_of(st.integers(), st.text(max_size=4)), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)
NO_NUMBERS = st.one_of(st.none(), st.booleans(), st.text(max_size=12), st.lists(st.text(max_size=4), max_size=3))
# what a mutation does, weighted so that about one file in seven still validates
KINDS = ["number"] * 6 + ["alias", "many", "delete", "junk", "extreme", "rename", "add", "nest", "cycle", "bomb"]
BOMB = {"a": ["lol"] * 9}
for _level in "bcdefghi":
    BOMB[_level] = [BOMB[chr(ord(_level) - 1)]] * 9  # shared lists: yaml writes them as aliases


def _places(node, path=(), seen=None):
    """Every (container, key, path) in a document, each container once (aliases and cycles share them)."""
    seen = set() if seen is None else seen
    if id(node) in seen or not isinstance(node, dict | list):
        return
    seen.add(id(node))
    for key, value in node.items() if isinstance(node, dict) else enumerate(node):
        yield node, key, path + (key,)
        yield from _places(value, path + (key,), seen)


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _numbers_allowed(path) -> bool:
    return not (path and path[0] in PLUGIN_NUMBERS and len(path) > 2)


@st.composite
def mutations(draw):
    """A mutation of a shipped domain, as YAML text, and what was done (for the counts)."""
    name = draw(st.sampled_from(sorted(SHIPPED)))
    doc = copy.deepcopy(SHIPPED[name])
    done = []
    for _ in range(draw(st.sampled_from([1, 1, 1, 2, 3]))):
        places = list(_places(doc))
        kind = draw(st.sampled_from(KINDS))
        if kind == "number":  # a number for a number: the mutation most likely to keep the file valid
            places = [place for place in places if _is_number(place[0][place[1]])] or places
        container, key, path = draw(st.sampled_from(places))
        if kind in ("extreme", "number") and not _numbers_allowed(path):
            kind = "junk"
        done.append(kind)
        if kind == "delete":
            del container[key]
        elif kind == "junk":
            container[key] = draw(JUNK if _numbers_allowed(path) else NO_NUMBERS)
        elif kind == "extreme":
            container[key] = draw(st.sampled_from(EXTREMES))
        elif kind == "number":
            container[key] = draw(st.one_of(st.integers(-20, 20), st.floats(-2, 2), st.floats(-2000, 2000)))
        elif kind == "rename" and isinstance(container, dict):
            position = draw(st.integers(0, len(str(key))))
            letter = draw(st.sampled_from("aeiou_s"))
            container[str(key)[:position] + letter + str(key)[position + 1 :]] = container.pop(key)
        elif kind == "add" and isinstance(container, dict):
            container[draw(st.text(min_size=1, max_size=8))] = draw(JUNK)
        elif kind == "nest":
            value = container[key]
            for _ in range(draw(st.sampled_from([3, 40]))):
                value = [value]
            container[key] = value
        elif kind == "alias":
            _, _, other = draw(st.sampled_from(places))
            target = doc
            for part in other[:-1]:
                target = target[part]
            container[key] = target[other[-1]]  # the same object twice: an anchor and an alias
        elif kind == "cycle":
            container[key] = container  # a recursive alias
        elif kind == "many":
            container[key] = [draw(st.text(max_size=6)) for _ in range(draw(st.integers(0, 300)))]
        elif kind == "bomb":
            container[key] = copy.deepcopy(BOMB)  # its lists stay shared, and the original untouched
    text = yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)
    damage = draw(st.sampled_from(["none"] * 6 + ["insert", "cut"]))
    if damage != "none":
        done.append(damage)
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.text(max_size=6)) + text[at:] if damage == "insert" else text[:at]
    return text, done


def _run(argv: list[str]) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue() + err.getvalue()


def _strict_json(line: str):
    def no_constant(name):
        raise ValueError(f"{name} is not JSON")

    return json.loads(line, parse_constant=no_constant)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def test_validated_domains_run_and_the_others_are_reported(workdir):
    counts: Counter[str] = Counter()
    stop = time.monotonic() + TIME_BOX_S
    assert _run(["validate", "fetch"])[0] == 0  # imports and plugins loaded before the clock matters

    @settings(
        max_examples=FUZZ_EXAMPLES,
        deadline=5000,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(mutations())
    def check(case):
        text, done = case
        if time.monotonic() > stop:
            counts["skipped (time box)"] += 1
            return
        counts["tried"] += 1
        counts.update(done)
        path = workdir / "domain.yaml"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        status, output = _run(["validate", str(path)])
        assert status in (0, 1), output
        assert "Traceback" not in output
        if status == 1:
            counts["refused"] += 1
            assert all(line.startswith(f"{path}:") for line in output.splitlines()), output
            return
        counts["valid"] += 1
        domain = load_domain(path)
        for layout in domain.layouts or [None]:
            compile_model(domain, layout)
        status, output = _run(["script", "--json", str(path), "some words"])
        assert status == 0, output
        assert "Traceback" not in output
        for line in output.splitlines():
            _strict_json(line)
        counts["ran"] += 1

    check()
    print(dict(counts))
    assert counts["valid"] > 0 and counts["refused"] > 0, counts  # the mutations reach both sides
