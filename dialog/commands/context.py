"""Context models from a corpus: ``deixis context fit CORPUS --domain D -o FILE``.

Maps the corpus's names onto the domain's items (through item names, ids and words,
singular or plural: ``dialog.corpus``), reports what did not map and how often, holds out a
deterministic share of the sequences, and writes the unigram, bigram and trigram counts of
the rest as a JSON file a domain names in ``transition: {name: bigram, counts: FILE}``,
relative to the domain file (docs/context.md). The held-out sequences, as item ids, go to a
plain-text file beside it for ``deixis study kitchen``.
"""

from __future__ import annotations

import json
import os
import shlex
from pathlib import Path

from dialog.commands import options
from dialog.commands.outputs import domain_file, not_a_domain, not_an_input, same_file
from dialog.corpus import MappingReport, NameMap, map_sequences, read_corpus, split, write_sequences
from dialog.display import count
from dialog.domain import Domain, DomainError, load_domain
from dialog.domain.load import read_domain_file
from dialog.domain.yamltree import read_document
from dialog.errors import UserError
from dialog.ngram import ORDERS, NgramCounts, NgramModel, perplexity
from dialog.transition import COUNTS_KEY

NAME = "context"
HELP = "fit context models (unigram, bigram, trigram counts) from a corpus of ordered sequences"


def add_arguments(parser) -> None:
    parser.add_argument("action", choices=["fit"], help="fit: count a corpus for a domain")
    parser.add_argument("corpus", metavar="CORPUS", help="JSON lines with a list of names, or comma-separated text")
    parser.add_argument("--domain", required=True, metavar="D", help="the domain whose items the names map to")
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="the counts file to write (JSON)")
    parser.add_argument(
        "--holdout",
        type=options.Number(0.0, 0.99),
        default=0.1,
        metavar="SHARE",
        help="share of sequences held out from fitting, by a hash of their id (default 0.1; 0 fits all)",
    )
    parser.add_argument(
        "--heldout",
        metavar="FILE",
        help="where the held-out sequences go, as item ids (default: beside FILE, *.heldout.txt)",
    )
    parser.add_argument(
        "--field", default="ingredients", metavar="KEY", help="the JSON key of the name list (default ingredients)"
    )
    parser.add_argument(
        "--top", type=options.Integer(0, 10_000), default=15, metavar="K", help="unmapped names to list (default 15)"
    )
    parser.add_argument("--json", action="store_true", help="print the mapping report as JSON")


def heldout_path(output: Path) -> Path:
    """``kitchen.counts.json`` -> ``kitchen.heldout.txt``."""
    stem = output.name.removesuffix(".json").removesuffix(".counts")
    return output.with_name(f"{stem}.heldout.txt")


def domain_to_fit(name: str) -> Domain:
    """The domain, validated; one whose only problem is its counts file (missing, stale) is what fitting fixes."""
    try:
        return load_domain(name)
    except DomainError as exc:
        if not exc.problems or any(p.path != COUNTS_KEY for p in exc.problems):
            raise
    data, _, _ = read_document(*read_domain_file(name))  # the schema holds: only the counts failed
    return Domain.model_validate(data)


def run(args) -> int:
    corpus, output = Path(args.corpus), Path(args.output)
    held_file = Path(args.heldout) if args.heldout else heldout_path(output)
    domain_path = domain_file(args.domain)  # the file --domain names, read once for both checks
    _outputs_are_not_inputs(args, output, held_file, domain_path)
    domain = domain_to_fit(args.domain)
    sequences = read_corpus(corpus, args.field)
    if not sequences:
        raise UserError(f"{corpus}: no sequences in the corpus")
    fitted, held = split(sequences, args.holdout)
    if not fitted:
        raise UserError(
            f"--holdout {args.holdout:g} holds out every sequence of {corpus} ({count(len(sequences), 'sequence')}) "
            "and leaves none to fit: give a smaller share (0 fits them all); nothing written"
        )
    names = NameMap(domain.items)
    fitted_ids, report = map_sequences((s.names for s in fitted), names)
    if not report.mapped:
        raise UserError(_nothing_mapped(corpus, domain, report, len(fitted)))
    held_ids, report = map_sequences((s.names for s in held), names, report)
    source = {
        "corpus": corpus.name,
        "field": args.field,
        "sequences": len(sequences),
        "fitted": len(fitted),
        "held_out": len(held),
        "holdout": args.holdout,
        "held_out_file": held_file.name if held else None,
        "occurrences": report.occurrences,
        "mapped": report.mapped,
        "rebuild": rebuild_command(args, output, domain_path),
    }
    counts = NgramCounts.from_sequences(fitted_ids, domain.name, domain.item_ids, source)
    written = _write(output, counts, held_file, held_ids, domain.item_ids, held, source)
    model = NgramModel.estimate(counts)
    scores = {name: perplexity(model, order, held_ids) for name, order in ORDERS.items()} if held else {}
    summary = _summary(report, domain.item_ids, args.top, source, scores, written)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print("\n".join(_text(summary, args.top)))
    return 0


def _outputs_are_not_inputs(args, output: Path, held_file: Path, domain: str | None) -> None:
    """``UserError`` before anything is read when the counts or the held-out file would replace the corpus,
    the domain file or a shipped domain (``dialog.commands.outputs``, as ``deixis fit`` refuses), or each other.
    With ``--holdout 0`` no held-out file is written, so it is not checked (a corpus of held-out lines refits)."""
    held_option = "--heldout" if args.heldout else "the held-out file (--heldout)"
    written = [("-o", str(output))] + ([(held_option, str(held_file))] if args.holdout > 0 else [])
    for option, path in written:
        not_an_input(option, path, args.corpus, "the corpus")
        not_a_domain(option, path, domain, "the --domain file")
    if args.holdout > 0 and (
        os.path.abspath(held_file) == os.path.abspath(output) or same_file(str(held_file), str(output))
    ):
        raise UserError(
            f"{held_option} {held_file} is the -o file: the counts and the held-out sequences need a file each"
        )


def _nothing_mapped(corpus: Path, domain: Domain, report: MappingReport, fitted: int) -> str:
    """Why no count could be made: every name the fitted sequences have fits no item, or several."""
    commonest = ", ".join(shown(name) for name, _ in (report.unknown + report.ambiguous).most_common(5))
    return (
        f"{corpus}: no name in the {count(fitted, 'sequence')} fitted ({count(report.occurrences, 'name')}) maps "
        f"to an item of {domain.name} (the commonest: {commonest or 'none'}; docs/context.md, 'Names to items'); "
        "nothing written"
    )


def rebuild_command(args, output: Path, domain_path: str | None) -> str:
    """The command that makes the counts file again, run in the counts file's folder: every path relative to
    it (a shipped domain by its name), so it still works when the folder is moved or copied with its files."""
    folder = os.path.dirname(os.path.abspath(output))

    def path(name: str) -> str:
        try:
            return os.path.relpath(os.path.abspath(name), folder)
        except ValueError:  # another drive (Windows)
            return os.path.abspath(name)

    shipped = domain_path not in (None, args.domain)  # a bare name that names a shipped domain
    words = ["deixis", "context", "fit", path(args.corpus), "--domain", args.domain if shipped else path(args.domain)]
    words += ["-o", path(str(output)), "--holdout", f"{args.holdout:g}"]
    words += ["--heldout", path(args.heldout)] if args.heldout else []
    words += ["--field", args.field] if args.field != "ingredients" else []
    return shlex.join(words)


def _write(output, counts, held_file, held_ids, item_ids, held, source) -> list[str]:
    try:
        counts.write(output)
        written = [str(output)]
        if held:
            header = (
                f"Held-out sequences of {source['corpus']} (item ids, in order), not in {output.name}'s counts.\n"
                f"Rebuild (in the folder of {output.name}): {source['rebuild']}"
            )
            write_sequences(held_file, ([item_ids[i] for i in s] for s in held_ids), header)
            written.append(str(held_file))
    except OSError as exc:
        raise UserError(f"cannot write {exc.filename or output}: {exc.strerror or exc}") from None
    return written


def _summary(report: MappingReport, item_ids, top: int, source: dict, scores: dict, written: list[str]) -> dict:
    return {
        **source,
        "mapped_share": report.share,
        "distinct_unknown": len(report.unknown),
        "unknown": [[name, k] for name, k in report.unknown.most_common(top)],
        "ambiguous": [
            [name, k, [item_ids[i] for i in report.candidates[name]]] for name, k in report.ambiguous.most_common(top)
        ],
        "unseen_items": [item_ids[i] for i in range(len(item_ids)) if report.per_item[i] == 0],
        "held_out_perplexity": scores,
        "written": written,
    }


def shown(text: str) -> str:
    """A name from the corpus, printable: control characters escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _text(s: dict, top: int) -> list[str]:
    lines = [
        f"corpus {shown(s['corpus'])}: {s['sequences']:,} sequences; fitted {s['fitted']:,}, "
        f"held out {s['held_out']:,} (--holdout {s['holdout']})",
        f"mapped {s['mapped']:,} of {s['occurrences']:,} name occurrences ({100 * s['mapped_share']:.1f} %)",
    ]
    if s["unknown"]:
        lines.append(
            f"names no item fits ({s['distinct_unknown']:,} distinct; the {min(top, len(s['unknown']))} commonest):"
        )
        lines += [f"  {k:>7,}  {shown(name)}" for name, k in s["unknown"]]
    if s["ambiguous"]:
        lines.append("names several items fit (left out):")
        lines += [f"  {k:>7,}  {shown(name)} -> {', '.join(ids)}" for name, k, ids in s["ambiguous"]]
    if s["unseen_items"]:
        lines.append(f"items no name mapped to: {', '.join(s['unseen_items'])}")
    if s["held_out_perplexity"]:
        scores = ", ".join(f"{name} {value:.1f}" for name, value in s["held_out_perplexity"].items())
        lines.append(f"held-out perplexity (lower is better): {scores}")
    lines.append(f"wrote {', '.join(s['written'])}")
    return lines
