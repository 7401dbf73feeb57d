"""Every sub-command and every option of the command line explains itself in --help."""

from __future__ import annotations

import click
from click.testing import CliRunner

from thermogis.cli import main


def _commands(cmd: click.Command, path: tuple[str, ...] = ()):
    if isinstance(cmd, click.Group):
        for name, sub in cmd.commands.items():
            yield from _commands(sub, (*path, name))
    else:
        yield path, cmd


def test_every_option_has_help_text():
    missing = [f"{' '.join(path)} {p.opts[0]}" for path, cmd in _commands(main)
               for p in cmd.params if isinstance(p, click.Option) and not p.hidden
               and not (p.help or "").strip()]
    assert not missing, "options without help: " + ", ".join(missing)


def test_every_command_has_a_description_and_help_runs():
    commands = list(_commands(main))
    assert len(commands) >= 17
    for path, cmd in commands:
        assert (cmd.help or "").strip(), " ".join(path)
        r = CliRunner().invoke(main, [*path, "--help"])
        assert r.exit_code == 0, (path, r.output)
        assert "Usage:" in r.output
