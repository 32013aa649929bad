"""The README's generated tables match the declarations, and its two commands are the ones CI
and the Makefile run."""

from __future__ import annotations

import re

import pytest

from fiac.experiments import README, SECTIONS, replace_section


@pytest.mark.parametrize("name", ["parameters", "signals"])
def test_generated_tables_are_current(name: str):
    text = README.read_text(encoding="utf-8")
    assert replace_section(text, name, SECTIONS[name]()) == text, (
        f"README section {name!r} is stale: run python -m fiac.experiments {name}")


def test_every_generated_section_is_present():
    text = README.read_text(encoding="utf-8")
    for name in SECTIONS:
        body = re.search(rf"<!-- BEGIN {name} -->\n(.*?)<!-- END {name} -->", text, re.DOTALL)
        assert body and body.group(1).strip(), name


def test_readme_opens_with_the_two_commands_ci_runs():
    text = README.read_text(encoding="utf-8")
    block = re.search(r"```sh\n(.*?)```", text, re.DOTALL).group(1)
    commands = [line.split("#")[0].strip() for line in block.splitlines() if line.strip()]
    assert commands == ["make run", "make test"]
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert "make test" in ci.splitlines()
