"""The README and docs say what the code does: every example runs and prints what the text
says, and the README's command synopsis names only commands and options the parser has.

Fenced blocks by tag:

* ``pycon``: a Python session, run with doctest; what it prints must match the text.
* ``console``: ``$ screw-rover ...`` lines, each run in a fresh folder; what it prints must
  match the lines that follow it.
* ``sh``: commands too long for the suite (a demo, a study); each ``screw-rover`` line must
  parse with the real parser and each ``make`` target must exist.
* ``toml``, ``text``: not examples (a schema, a layout, an output shown).

Printed numbers match within 2 % or one unit of their last printed digit, whichever is
larger; a line ``...`` stands for any number of lines, ``...`` within a line for any text
(a path, a machine's speed).
"""

from __future__ import annotations

import doctest
import math
import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from cli import build_parser

ROOT = Path(__file__).parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
TAGS = {"pycon", "console", "sh", "toml", "text"}
FENCE = re.compile(r"^```([A-Za-z]*)\n(.*?)^```$", re.M | re.S)
NUMBER = r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?"
SLOW = {("README.md", 2)}  # (file, block number among its pycon blocks): Drake and planner


def blocks(path: Path, tag: str | None = None) -> list[tuple[str, str, int]]:
    """(tag, text, line) of every fenced block of ``path`` (of one tag if given)."""
    text = path.read_text(encoding="utf-8")
    found = [(m[1], m[2], text.count("\n", 0, m.start()) + 1) for m in FENCE.finditer(text)]
    return [b for b in found if tag is None or b[0] == tag]


def matches(expected: str, got: str) -> bool:
    """``got`` reads as ``expected``: the same words, numbers within tolerance, ``...``
    lines standing for any lines; spacing is not compared (numbers are padded)."""
    pattern, numbers = [], []
    for line in expected.strip().splitlines():
        if line.strip() == "...":
            pattern.append(r"(?:[^\n]*\n)*?")
            continue
        parts = re.split(f"({NUMBER})", line.strip())
        for k, part in enumerate(parts):
            if k % 2:
                numbers.append(part)
                pattern.append(f"({NUMBER})")
            else:
                pattern.extend(r"\s*" if t.isspace() else r"[^\n]*?" if t == "..." else
                               re.escape(t) for t in re.split(r"(\s+|\.\.\.)", part) if t)
        pattern.append(r"[ \t]*\n")
    m = re.fullmatch("".join(pattern), got.strip() + "\n")
    if m is None:
        return False
    for want, have in zip(numbers, m.groups(), strict=True):
        decimals = len(want.split(".")[1].split("e")[0].split("E")[0]) if "." in want else 0
        if not math.isclose(float(have), float(want), rel_tol=0.02,
                            abs_tol=1.01 * 10.0 ** -decimals):
            return False
    return True


class Checker(doctest.OutputChecker):
    def check_output(self, want, got, optionflags):
        return matches(want, got) if want.strip() else not got.strip()


def test_matches_reads_numbers_with_tolerance():
    assert matches("fx 16.2 N, slip 0.53", "fx 16.25 N, slip 0.535")
    assert not matches("fx 16.2 N", "fx 131.5 N")
    assert not matches("fx 16.2 N", "fy 16.2 N")
    assert matches("a 1\n...\nz 2", "a 1\nb\nc\nz 2")
    assert matches("[-9.2  3.8]", "[-9.2 3.8]")
    assert matches("path 0.127 m, RTF ...", "path 0.127 m, RTF 1.8")
    assert not matches("path 0.127 m, RTF ...", "path 0.2 m, RTF 1.8")


def test_every_block_is_tagged():
    untagged = [(p.name, line) for p in DOCS for tag, _, line in blocks(p) if tag not in TAGS]
    assert not untagged, f"fenced blocks without a tag of {sorted(TAGS)}: {untagged}"


PYCON = [pytest.param(p, k, text, id=f"{p.stem}-{k}",
                      marks=[pytest.mark.slow] if (p.name, k) in SLOW else [])
         for p in DOCS for k, (_, text, _) in enumerate(blocks(p, "pycon"), 1)]


@pytest.mark.parametrize(("path", "k", "text"), PYCON)
def test_python_examples_print_what_the_text_says(path, k, text, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # files an example writes
    test = doctest.DocTestParser().get_doctest(text, {}, f"{path.name}[{k}]", str(path), 0)
    runner = doctest.DocTestRunner(checker=Checker(), optionflags=doctest.ELLIPSIS)
    out: list[str] = []
    runner.run(test, out=out.append)
    assert runner.failures == 0, "".join(out)


def console_examples():
    for path in DOCS:
        for _, text, line in blocks(path, "console"):
            chunks = re.split(r"^\$ ", text, flags=re.M)[1:]
            for chunk in chunks:
                command, _, output = chunk.partition("\n")
                yield pytest.param(command, output, id=f"{path.stem}:{line}:{command[:40]}")


@pytest.mark.parametrize(("command", "output"), list(console_examples()))
def test_command_examples_print_what_the_text_says(command, output, tmp_path):
    argv = shlex.split(command)
    assert argv[0] == "screw-rover", command
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "cli", *argv[1:]], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert matches(output, done.stdout), f"{command} printed:\n{done.stdout}"


def _subparser(parser, words: list[str]):
    """The (sub)parser that ``words`` select, and the words left after the commands."""
    while words:
        subs = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
        if not subs or words[0] not in subs[0].choices:
            break
        parser, words = subs[0].choices[words[0]], words[1:]
    return parser, words


def synopsis() -> list[str]:
    """The README's command synopsis: one entry per ``screw-rover`` line with its
    continuation lines."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Command line"):]
    block = next(t for _, t, _ in blocks(ROOT / "README.md", "text") if t in section)
    entries: list[str] = []
    for line in block.splitlines():
        if line.startswith("screw-rover"):
            entries.append(line)
        elif line.strip():
            entries[-1] += " " + line.strip()
    return entries


def test_readme_synopsis_names_only_what_the_parser_has():
    """Every command, option and choice in the synopsis exists in ``cli.build_parser()``
    (the parser may have more)."""
    entries = synopsis()
    assert len(entries) >= 9
    parser = build_parser()
    commands = set()
    for entry in entries:
        words = entry.split()[1:]
        sub, rest = _subparser(parser, words)
        assert sub is not parser, entry
        commands.add(sub.prog)
        first = rest[0] if rest else ""
        assert not re.fullmatch(r"[a-z]+", first), f"unknown command {first!r} in {entry!r}"
        options = {s: a for a in sub._actions for s in a.option_strings}
        for option, choices in re.findall(r"(?<![\w-])(--?[a-z][a-z0-9-]*)(?:[ =]\{([^}]*)\})?",
                                          entry):
            assert option in options, f"{option} is not an option of {sub.prog}: {entry!r}"
            if choices:
                assert set(choices.split(",")) <= set(options[option].choices), entry
    top = {n for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"
           for n in a.choices}
    assert {p.split()[1] for p in commands} <= top


def shell_lines():
    for path in DOCS:
        for _, text, line in blocks(path, "sh"):
            for k, command in enumerate(text.replace("\\\n", " ").splitlines()):
                command = command.split(" #")[0].strip()
                if command:
                    yield pytest.param(command, id=f"{path.stem}:{line + k + 1}")


@pytest.mark.parametrize("command", list(shell_lines()))
def test_shell_lines_name_real_commands(command):
    argv = shlex.split(command)
    name = Path(argv[0]).name
    if name == "screw-rover":
        build_parser().parse_args(argv[1:])  # exits with status 2 on an unknown option
    elif name == "make":
        makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
        for target in argv[1:]:
            assert re.search(rf"^{re.escape(target)}:", makefile, re.M), target
    elif name == "python" and argv[1:4] == ["-m", "pip", "install"]:
        extras = [a for a in argv[4:] if a.startswith(".[")]
        assert extras, command
        declared = PYPROJECT["project"]["optional-dependencies"]
        assert all(set(e[2:-1].split(",")) <= set(declared) for e in extras), command
    elif name == "python" and argv[1].startswith("benchmarks/"):
        assert (ROOT / argv[1]).is_file(), command
    elif name == "jupyter":
        assert argv[1] == "lab" and (ROOT / argv[2]).is_dir(), command
    else:
        pytest.fail(f"no check for {command!r}")
