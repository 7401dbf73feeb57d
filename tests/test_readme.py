"""The README stays true: every sub-command and option of the click tree is listed in it, its
top holds exactly the two set-up commands, and it uses no private shorthand (issue 13, item 8)."""

from __future__ import annotations

import re
from pathlib import Path

import click

from thermogis.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


def _commands(group: click.Group, prefix: str = "") -> dict[str, click.Command]:
    out: dict[str, click.Command] = {}
    for name, cmd in group.commands.items():
        full = f"{prefix}{name}"
        out[full] = cmd
        if isinstance(cmd, click.Group):
            out.update(_commands(cmd, full + " "))
    return out


def _reference(text: str) -> dict[str, str]:
    """The README's command reference: the text of each ``thermogis <command> …`` entry (its
    continuation lines included), by command name."""
    block = text.split("## Command line", 1)[1].split("```sh\n", 1)[1].split("```", 1)[0]
    entries: dict[str, str] = {}
    for entry in re.split(r"\n(?=thermogis )", block.strip()):
        words = entry.split()
        name = " ".join(w for w in words[1:3] if re.fullmatch(r"[a-z][a-z-]*", w))
        entries.setdefault(name, "")
        entries[name] += " " + entry
    return entries


def test_readme_lists_every_sub_command_and_option():
    """Every sub-command of the click tree has an entry in the README's command reference, and
    that entry names every one of its options (issue 13: `rig-poses`, `poses export`, `poses
    thermal`, `--max-incidence`, `--max-range` were missing)."""
    ref = _reference(README.read_text(encoding="utf-8"))
    missing = []
    for full, cmd in _commands(main).items():
        if isinstance(cmd, click.Group):
            continue
        entry = ref.get(full)
        if entry is None:
            missing.append(f"thermogis {full}")
            continue
        for p in cmd.params:
            if isinstance(p, click.Option):
                for opt in p.opts + p.secondary_opts:
                    if opt.startswith("--") and not re.search(re.escape(opt) + r"(?![\w-])",
                                                              entry):
                        missing.append(f"thermogis {full} {opt}")
    assert not missing, f"not in README.md's command reference: {missing}"


def test_readme_top_holds_exactly_two_setup_commands():
    text = README.read_text(encoding="utf-8")
    first = text.split("```sh\n", 1)[1].split("```", 1)[0].strip().splitlines()
    assert [line.split()[:2] for line in first] == [["make", "demo"], ["make", "test"]]


def test_readme_says_hou_2021_not_the_seed_and_nothing_when_present():
    text = README.read_text(encoding="utf-8")
    assert "Hou (USC, 2021)" in text
    assert not re.search(r"\bthe seed\b|seed's|seed-style", text)
    assert "when present" not in text


def test_help_texts_cite_hou_2021_not_the_seed():
    """'The seed' meant Hou 2021 in --help while `--seed` is a random seed (issue 13, item 8)."""
    said = []
    for full, cmd in _commands(main).items():
        texts = [cmd.help or ""] + [getattr(p, "help", None) or "" for p in cmd.params]
        said += [f"{full}: {t}" for t in texts if re.search(r"\bthe seed\b|seed's|seed-style", t)]
    assert not said
