"""``deixis context fit``: corpus formats, the hold-out split, names mapped to items, the report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dialog.commands import main
from dialog.corpus import CorpusSequence, NameMap, read_corpus, singular, split, tokens
from dialog.domain.schema import Item
from dialog.errors import UserError

PANTRY = """\
name: pantry
items:
  - {id: white_sugar, name: white sugar, words: [sugar, white, granulated]}
  - {id: brown_sugar, name: brown sugar, words: [sugar, brown]}
  - {id: cinnamon, name: ground cinnamon, words: [cinnamon, ground]}
  - {id: salt, words: [salt, table]}
  - {id: kosher_salt, name: kosher salt, words: [salt, kosher, coarse]}
  - {id: eggs, words: [eggs, egg]}
  - {id: bay_leaf, name: bay leaves, words: [bay, leaf, leaves]}
  - {id: cloves, name: ground cloves, words: [cloves, clove, ground]}
"""
IDS = ["white_sugar", "brown_sugar", "cinnamon", "salt", "kosher_salt", "eggs", "bay_leaf", "cloves"]


def items() -> list[Item]:
    import yaml

    return [Item.model_validate(i) for i in yaml.safe_load(PANTRY)["items"]]


@pytest.mark.parametrize(
    ("word", "expected"),
    [
        ("eggs", "egg"),
        ("tomatoes", "tomato"),
        ("leaves", "leaf"),
        ("berries", "berry"),
        ("peaches", "peach"),
        ("molasses", "molass"),  # both sides go through the same rule, so it still matches itself
        ("asparagus", "asparagus"),
        ("swiss", "swiss"),
    ],
)
def test_singular(word, expected):
    assert singular(word) == expected


def test_tokens_drop_case_accents_apostrophes_and_split_hyphens():
    assert tokens("Confectioners' Sugar") == ("confectioner", "sugar")
    assert tokens("all-purpose flour") == ("all", "purpose", "flour")
    assert tokens("jalapeño peppers") == ("jalapeno", "pepper")


@pytest.mark.parametrize(
    ("name", "item"),
    [
        ("white sugar", "white_sugar"),  # the item's name
        ("light brown sugar", "brown_sugar"),  # a modifier dropped
        ("granulated sugar", "white_sugar"),  # the item's words
        ("ground cinnamon", "cinnamon"),
        ("cinnamon", "cinnamon"),
        ("salt", "salt"),  # the name wins over kosher salt's words
        ("coarse salt", "kosher_salt"),
        ("large eggs", "eggs"),
        ("egg", "eggs"),
        ("bay leaf", "bay_leaf"),
        ("dried bay leaves", "bay_leaf"),
        ("brown_sugar", "brown_sugar"),  # the id
    ],
)
def test_names_that_map(name, item):
    found = NameMap(items()).lookup(name)
    assert found.item is not None and IDS[found.item] == item


def test_names_that_do_not_map():
    names = NameMap(items())
    sugar = names.lookup("sugar")
    assert sugar.item is None and [IDS[i] for i in sugar.candidates] == ["white_sugar", "brown_sugar"]
    for name in ("water", "cinnamon sticks", "sea salt", "egg yolks", "ground"):
        found = names.lookup(name)
        assert found.item is None, name
    assert names.lookup("ground").candidates  # "ground" alone: the two ground spices


def write(path: Path, text: str) -> str:
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_the_mapping_report(tmp_path, capsys):
    domain = write(tmp_path / "pantry.yaml", PANTRY)
    corpus = write(
        tmp_path / "recipes.jsonl",
        "\n".join(
            json.dumps({"id": f"r{k}", "ingredients": names})
            for k, names in enumerate(
                [
                    ["white sugar", "water", "eggs", "sugar"],
                    ["salt", "water", "kosher salt", "butter"],
                    ["eggs", "water"],
                ]
            )
        ),
    )
    out = tmp_path / "pantry.counts.json"
    assert main(["context", "fit", corpus, "--domain", domain, "-o", str(out), "--holdout", "0", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    # 10 occurrences: white sugar, eggs, salt, kosher salt, eggs map; water 3, butter 1, sugar 1 do not
    assert (report["occurrences"], report["mapped"]) == (10, 5)
    assert report["mapped_share"] == pytest.approx(0.5)
    assert report["unknown"] == [["water", 3], ["butter", 1]]
    assert report["ambiguous"] == [["sugar", 1, ["white_sugar", "brown_sugar"]]]
    assert report["unseen_items"] == ["brown_sugar", "cinnamon", "bay_leaf", "cloves"]
    assert report["held_out"] == 0 and report["written"] == [str(out)]
    counts = json.loads(out.read_text())
    assert counts["domain"] == "pantry" and counts["items"] == IDS
    # mapped sequences: [white_sugar, eggs], [salt, kosher_salt], [eggs]
    assert counts["unigram"] == [1, 0, 0, 1, 1, 2, 0, 0]
    assert sorted(counts["bigram"]) == [[0, 5, 1], [3, 4, 1]]
    assert counts["trigram"] == []


def test_the_report_as_text(tmp_path, capsys):
    domain = write(tmp_path / "pantry.yaml", PANTRY)
    corpus = write(tmp_path / "recipes.txt", "salt, water, eggs\n# a comment\n\nwater, sugar\n")
    out = tmp_path / "p.counts.json"
    assert main(["context", "fit", corpus, "--domain", domain, "-o", str(out), "--holdout", "0", "--top", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "corpus recipes.txt: 2 sequences; fitted 2, held out 0 (--holdout 0.0)"
    assert lines[1] == "mapped 2 of 5 name occurrences (40.0 %)"
    assert lines[2:4] == ["names no item fits (1 distinct; the 1 commonest):", "        2  water"]
    assert lines[4:6] == ["names several items fit (left out):", "        1  sugar -> white_sugar, brown_sugar"]
    assert lines[-1] == f"wrote {out}"


def test_held_out_sequences_are_written_as_item_ids(tmp_path, capsys):
    domain = write(tmp_path / "pantry.yaml", PANTRY)
    lines = [json.dumps({"id": f"recipe-{k}", "ingredients": ["salt", "eggs"]}) for k in range(200)]
    corpus = write(tmp_path / "r.jsonl", "\n".join(lines))
    out = tmp_path / "pantry.counts.json"
    assert main(["context", "fit", corpus, "--domain", domain, "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    held = tmp_path / "pantry.heldout.txt"
    assert report["written"] == [str(out), str(held)]
    sequences = read_corpus(held)
    assert len(sequences) == report["held_out"] > 0 and all(s.names == ("salt", "eggs") for s in sequences)
    counts = json.loads(out.read_text())
    assert counts["unigram"][IDS.index("salt")] == report["fitted"] == 200 - report["held_out"]
    assert counts["source"]["held_out_file"] == "pantry.heldout.txt"


def test_the_hold_out_is_deterministic_and_about_the_share_asked():
    sequences = [CorpusSequence(f"id{k}", ("x",)) for k in range(4000)]
    fitted, held = split(sequences, 0.1)
    again = split(list(reversed(sequences)), 0.1)
    assert {s.key for s in held} == {s.key for s in again[1]}  # the file's order does not matter
    assert 300 < len(held) < 500 and len(fitted) + len(held) == 4000  # 400 expected, SD about 19
    assert split(sequences, 0.0)[1] == []
    # a larger share holds out a superset: the same hash, a lower threshold
    assert {s.key for s in held} <= {s.key for s in split(sequences, 0.2)[1]}


def test_corpus_errors_name_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"ingredients": ["salt"]}\n{"ingredients": "salt"}\n')
    with pytest.raises(UserError, match=r"bad.jsonl:2: 'ingredients' should be a list of names"):
        read_corpus(bad)
    bad.write_text('{"ingredients": [\n')
    with pytest.raises(UserError, match=r"bad.jsonl:1: not a JSON object"):
        read_corpus(bad)
    with pytest.raises(UserError, match="no such corpus file"):
        read_corpus(tmp_path / "missing.jsonl")


def test_fit_errors_are_one_line(tmp_path, capsys):
    domain = write(tmp_path / "pantry.yaml", PANTRY)
    corpus = write(tmp_path / "c.txt", "salt\n")
    out = str(tmp_path / "o.json")
    with pytest.raises(SystemExit) as exit:  # a usage error, at parse time
        main(["context", "fit", corpus, "--domain", domain, "-o", out, "--holdout", "1.5"])
    assert exit.value.code == 2
    assert (
        capsys.readouterr().err
        == "deixis context: error: argument --holdout: expected a number from 0 to 0.99, got '1.5'\n"
    )
    assert main(["context", "fit", str(tmp_path / "none.txt"), "--domain", domain, "-o", out]) == 1
    assert "no such corpus file" in capsys.readouterr().err
    assert main(["context", "fit", corpus, "--domain", domain, "-o", str(tmp_path / "no" / "dir.json")]) == 1
    assert "cannot write" in capsys.readouterr().err


def test_a_domain_whose_counts_are_missing_can_still_be_fitted(tmp_path, capsys):
    text = PANTRY + "transition: {name: bigram, counts: pantry.counts.json}\n"
    domain = write(tmp_path / "pantry.yaml", text)
    corpus = write(tmp_path / "c.txt", "salt, eggs\n")
    out = tmp_path / "pantry.counts.json"
    assert main(["context", "fit", corpus, "--domain", domain, "-o", str(out), "--holdout", "0"]) == 0
    assert json.loads(out.read_text())["unigram"][IDS.index("eggs")] == 1
    # any other problem still stops it
    write(tmp_path / "pantry.yaml", text.replace("name: pantry", "name: pantry\nrate_hz: -1"))
    assert main(["context", "fit", corpus, "--domain", domain, "-o", str(out)]) == 1
    assert "rate_hz" in capsys.readouterr().err


def test_no_output_replaces_an_input(tmp_path, capsys):
    """-o or --heldout naming the corpus, the domain file or a shipped domain is refused, as ``deixis fit`` refuses
    its own inputs; nothing is read or written."""
    from domains import DIRECTORY

    domain = write(tmp_path / "pantry.yaml", PANTRY)
    corpus = write(tmp_path / "c.txt", "salt, eggs\nsalt, eggs, cinnamon\n")
    shipped = str(DIRECTORY / "kitchen.yaml")
    before = {path: Path(path).read_bytes() for path in (domain, corpus, shipped)}
    refusals = [
        (["-o", domain], f"-o {domain} is the --domain file: the fit never overwrites a domain; name another file"),
        (["-o", corpus], f"-o {corpus} is the corpus: the fit never changes its input; name another file"),
        (["-o", shipped], f"-o {shipped} is the shipped domain file {shipped}: name another file"),
        (["-o", str(tmp_path / "o.json"), "--heldout", corpus], f"--heldout {corpus} is the corpus"),
        (["-o", str(tmp_path / "o.json"), "--heldout", str(tmp_path / "o.json")], "is the -o file"),
    ]
    for options, message in refusals:
        assert main(["context", "fit", corpus, "--domain", domain, *options]) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    # the default held-out file beside -o is checked too: a corpus that is a former held-out file
    held = write(tmp_path / "pantry.heldout.txt", "salt, eggs\n")
    assert main(["context", "fit", held, "--domain", domain, "-o", str(tmp_path / "pantry.counts.json")]) == 1
    assert "the held-out file (--heldout)" in capsys.readouterr().err
    assert Path(held).read_text() == "salt, eggs\n" and not (tmp_path / "pantry.counts.json").exists()
    # with --holdout 0 nothing is held out, nor written over: the former held-out file refits
    assert (
        main(["context", "fit", held, "--domain", domain, "-o", str(tmp_path / "pantry.counts.json"), "--holdout", "0"])
        == 0
    )
    assert Path(held).read_text() == "salt, eggs\n" and (tmp_path / "pantry.counts.json").exists()
    capsys.readouterr()
    assert all(Path(path).read_bytes() == text for path, text in before.items())
    assert not (tmp_path / "o.json").exists()


def test_a_fit_with_nothing_to_count_is_an_error(tmp_path, capsys):
    """No name maps to an item, or the hold-out takes every sequence: one line, exit 1, nothing written."""
    domain = write(tmp_path / "pantry.yaml", PANTRY)
    out = tmp_path / "p.counts.json"
    unknown = write(tmp_path / "unknown.txt", "water, yeast\nwater, sugar\n")
    assert main(["context", "fit", unknown, "--domain", domain, "-o", str(out), "--holdout", "0"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "no name in the 2 sequences fitted (4 names) maps to an item of pantry (the commonest: water," in err
    one = write(tmp_path / "one.txt", "salt, eggs\n")
    key = split(read_corpus(Path(one)), 0.5)
    assert key[0] == []  # this one line is held out at 0.5
    assert main(["context", "fit", one, "--domain", domain, "-o", str(out), "--holdout", "0.5"]) == 1
    assert "--holdout 0.5 holds out every sequence of" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "p.heldout.txt").exists()


def test_the_rebuild_command_works_from_the_counts_files_folder(tmp_path, capsys, monkeypatch):
    """The recorded command names every file relative to the counts file's folder (a shipped domain by name)."""
    import shlex

    (tmp_path / "data").mkdir()
    (tmp_path / "out").mkdir()
    write(tmp_path / "data" / "pantry.yaml", PANTRY)
    write(tmp_path / "data" / "c.txt", "salt, eggs\nsalt, eggs, cinnamon\n")
    monkeypatch.chdir(tmp_path)
    assert (
        main(["context", "fit", "data/c.txt", "--domain", "data/pantry.yaml", "-o", "out/p.json", "--holdout", "0"])
        == 0
    )
    rebuild = json.loads((tmp_path / "out" / "p.json").read_text())["source"]["rebuild"]
    assert rebuild == "deixis context fit ../data/c.txt --domain ../data/pantry.yaml -o p.json --holdout 0"
    first = (tmp_path / "out" / "p.json").read_text()
    monkeypatch.chdir(tmp_path / "out")
    (tmp_path / "out" / "p.json").unlink()
    capsys.readouterr()
    assert main(shlex.split(rebuild)[1:]) == 0
    assert (tmp_path / "out" / "p.json").read_text() == first
    kitchen = write(tmp_path / "k.txt", "white sugar, eggs\n")
    assert main(["context", "fit", kitchen, "--domain", "kitchen", "-o", "k.json", "--holdout", "0"]) == 0
    assert json.loads(Path("k.json").read_text())["source"]["rebuild"].startswith(
        "deixis context fit ../k.txt --domain kitchen -o k.json"
    )
