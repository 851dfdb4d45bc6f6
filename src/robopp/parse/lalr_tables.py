"""LALR(1) parsers shipped as tables: a grammar's parser saved next to it, loaded instead of built.

Building the parser of ``cls.lark`` or ``gcode.lark`` costs a fresh process ~20-60 ms of CPU
(lark compiles its own grammar of grammars first, then the LALR tables); loading the same parser
from its saved tables takes ~3 ms. :func:`lalr_parser` loads ``<grammar stem>.lalr.pickle``,
committed beside the grammar and installed with it as package data, when that file was made
from the grammar's current text by the lark version and Python minor version running now
(lark's own ``cache=`` keys its files on the same three) for the start rule asked for, and
builds the parser from the grammar otherwise, or when lark cannot load the tables: the grammar
stays the definition, the tables only a faster way to the same parser. Nothing is written at
run time (``Lark(cache=...)`` would write its file into a temporary folder, or into the
installed package when given a path there, at every version change).

The file is ``pickle`` of plain data only (dicts, lists, tuples, strings, numbers), read by an
unpickler that refuses any class or function: the tables of ``Lark.save`` with the grammar's
SHA-256, lark's version and Python's. Remake them after changing a grammar or upgrading lark
(each file keeps the start rule it was made for; the first tables of a grammar whose start rule
is not ``start`` are made with ``NAME:RULE``, e.g. ``gcode.lark:block``)::

    python -m robopp.parse.lalr_tables cls.lark gcode.lark

A test holds the committed tables equal to the parser the grammar builds now
(:func:`canonical_tables`: the same automaton whatever the numbering of its states, which
follows the process's string hashing).
"""

from __future__ import annotations

import hashlib
import io
import pickle
import sys
from importlib import resources
from pathlib import PurePath

import lark
from lark import Lark, Transformer

__all__ = ["lalr_parser", "build_parser", "saved_tables", "tables_path", "parser_tables", "canonical_tables",
           "write_tables"]

PACKAGE = "robopp.parse"
#: Options naming where the grammar came from: the saved tables leave them out (they are objects,
#: not data, and a loaded parser imports no grammar).
_SOURCE_OPTIONS = ("import_paths", "source_path")
_PROTOCOL = 5


class _PlainData(pickle.Unpickler):
    """Unpickles dicts, lists, tuples, strings and numbers only."""

    def find_class(self, module: str, name: str):
        raise pickle.UnpicklingError(f"saved LALR tables hold plain data only, not {module}.{name}")


def tables_path(grammar: str) -> str:
    """The name of the saved tables of ``grammar`` (``cls.lark`` -> ``cls.lalr.pickle``), beside it."""
    return PurePath(grammar).stem + ".lalr.pickle"


def _stamp(grammar_text: bytes) -> dict:
    """What saved tables must have been made from to stand for the grammar now."""
    return {"grammar_sha256": hashlib.sha256(grammar_text).hexdigest(), "lark": lark.__version__,
            "python": list(sys.version_info[:2])}


def build_parser(grammar: str, transformer: Transformer | None = None, package: str = PACKAGE,
                 start: str = "start") -> Lark:
    """The LALR(1) parser of ``grammar`` (a ``.lark`` file of ``package``) from its rule ``start``,
    built from the grammar."""
    return Lark.open_from_package(package, grammar, parser="lalr", transformer=transformer, start=start)


def _start_rules(saved: dict) -> list | None:
    """The start rules of the parser saved in ``saved`` (lark's ``start`` option)."""
    data = saved.get("data")
    options = data.get("options") if isinstance(data, dict) else None
    return options.get("start") if isinstance(options, dict) else None


def saved_tables(blob: bytes, grammar_text: bytes, start: str = "start") -> dict | None:
    """The tables saved in ``blob`` (``{"data": ..., "memo": ...}`` of ``Lark.save``), or None when
    they were not made from ``grammar_text`` by this lark and this Python, are the parser of
    another start rule than ``start``, or are not plain data."""
    try:
        saved = _PlainData(io.BytesIO(blob)).load()
    except Exception:       # a damaged file: unpickling raises UnpicklingError, EOFError, IndexError ...
        return None
    stamp = _stamp(grammar_text)
    if not isinstance(saved, dict) or any(saved.get(key) != value for key, value in stamp.items()):
        return None
    return saved if _start_rules(saved) == [start] else None


def lalr_parser(grammar: str, transformer: Transformer, package: str = PACKAGE, start: str = "start") -> Lark:
    """The LALR(1) parser of ``grammar`` (a ``.lark`` file of ``package``) from its rule ``start``
    with ``transformer`` inside: loaded from its saved tables (:func:`tables_path`) when they
    stand for the grammar (:func:`saved_tables`) and this lark loads them, else built
    (:func:`build_parser`)."""
    files = resources.files(package)
    try:
        blob = files.joinpath(tables_path(grammar)).read_bytes()
    except FileNotFoundError:
        return build_parser(grammar, transformer, package, start)
    saved = saved_tables(blob, files.joinpath(grammar).read_bytes(), start)
    if saved is not None:
        try:
            # the loader lark's own cache and standalone parsers use: Lark.load takes no transformer
            return Lark._load_from_dict(saved["data"], saved["memo"], transformer=transformer)
        except Exception:   # tables this lark cannot load (a damaged file): the grammar still builds
            pass
    return build_parser(grammar, transformer, package, start)


def parser_tables(parser: Lark) -> dict:
    """``{"data": ..., "memo": ...}`` of ``parser.save`` without the source options."""
    buffer = io.BytesIO()
    parser.save(buffer, exclude_options=_SOURCE_OPTIONS)
    return pickle.loads(buffer.getvalue())


def _resolved(value, memo: dict):
    """``value`` with every memo reference ``{"@": i}`` replaced by the object it stands for."""
    if isinstance(value, dict):
        if value.keys() == {"@"}:
            return _resolved(memo[value["@"]], memo)
        return {key: _resolved(item, memo) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_resolved(item, memo) for item in value)
    return value


#: Widths of a pattern from this on are sre's "unbounded" (its MAXREPEAT, 2**32 - 1, or more).
_UNBOUNDED_WIDTH = 2 ** 32 - 1


def canonical_tables(tables: dict) -> dict:
    """Saved tables (``{"data": ..., "memo": ...}``) in a form that two builds of one grammar
    share: memo references resolved, and the LALR states renumbered in the order a breadth-first
    walk from the start states meets them (each state's actions by symbol name), the actions
    keyed by symbol name. Lark numbers states and symbols in the order of the process's string
    hashes; the automaton is the same. A terminal whose pattern has no longest match records sre's
    "unbounded" as its widest, which Python patch releases give differently (2**32 - 1 on 3.11.2,
    2**64 on 3.11.7): it is None here."""
    data = _resolved(tables["data"], tables["memo"])
    for terminal in data["parser"]["lexer_conf"]["terminals"]:
        width = terminal["pattern"].get("_width")
        if width is not None and width[1] >= _UNBOUNDED_WIDTH:
            terminal["pattern"]["_width"] = type(width)((width[0], None))
    table = data["parser"]["parser"]
    symbols, states = table["tokens"], table["states"]
    order = {}
    queue = [state for _, state in sorted(table["start_states"].items())]
    while queue:
        state = queue.pop(0)
        if state in order:
            continue
        order[state] = len(order)
        actions = sorted((symbols[token], action) for token, action in states[state].items())
        queue.extend(arg for _, (kind, arg) in actions if kind == 0)        # 0: shift (or goto) to arg
    renumber = order                         # every LALR state is reached from a start state
    table["states"] = {renumber[state]: {symbols[token]: (kind, renumber[arg] if kind == 0 else arg)
                                         for token, (kind, arg) in actions.items()}
                       for state, actions in states.items()}
    table["start_states"] = {name: renumber[state] for name, state in table["start_states"].items()}
    table["end_states"] = {name: renumber[state] for name, state in table["end_states"].items()}
    del table["tokens"]
    return data


def _saved_start(blob: bytes) -> str | None:
    """The one start rule of the tables saved in ``blob``, whatever made them; None when they name
    none or are not plain data."""
    try:
        saved = _PlainData(io.BytesIO(blob)).load()
    except Exception:       # a damaged file
        return None
    rules = _start_rules(saved) if isinstance(saved, dict) else None
    return rules[0] if isinstance(rules, list) and len(rules) == 1 else None


def write_tables(grammar: str, package: str = PACKAGE, start: str | None = None) -> bool:
    """Save the tables of ``grammar``'s parser from its rule ``start`` (None: the start rule of
    the tables saved there, else ``start``) beside it (a source tree's package folder) unless the
    file there already holds the same automaton with the current stamp; True when it wrote the
    file."""
    files = resources.files(package)
    text = files.joinpath(grammar).read_bytes()
    target = files.joinpath(tables_path(grammar))
    if start is None:
        start = (_saved_start(target.read_bytes()) if target.is_file() else None) or "start"
    tables = parser_tables(build_parser(grammar, package=package, start=start))
    try:
        saved = saved_tables(target.read_bytes(), text, start)
    except FileNotFoundError:
        saved = None
    if saved is not None and canonical_tables(saved) == canonical_tables(tables):
        return False
    with open(str(target), "wb") as out:
        pickle.dump({**_stamp(text), **tables}, out, protocol=_PROTOCOL)
    return True


def main(argv: list[str] | None = None) -> None:
    import argparse          # here: the reader that imports this module has no command line

    parser = argparse.ArgumentParser(description="Save the LALR tables of robopp's grammars beside them.")
    parser.add_argument("grammars", nargs="+", metavar="GRAMMAR[:START]",
                        help="grammar files of robopp.parse, e.g. cls.lark gcode.lark, each with its start rule "
                             "when it differs from the one its saved tables have (else 'start')")
    for spec in parser.parse_args(argv).grammars:
        grammar, _, start = spec.partition(":")
        written = write_tables(grammar, start=start or None)
        print(f"{tables_path(grammar)}: {'written' if written else 'up to date'}")


if __name__ == "__main__":
    main()
