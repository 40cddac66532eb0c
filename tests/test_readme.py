"""The README's commands run as written, and its defaults are the code's."""

import re
import shlex
from pathlib import Path

import pytest
from fakes import unsimulated_walk

import wbc.app.walk
from wbc.app.cli import build_parser, main
from wbc.app.walk import build_plan
from wbc.model.robot import load_robot

README = Path(__file__).resolve().parents[1] / "README.md"


def _commands():
    """``wbc ...`` lines of the README's bash blocks, comments apart."""
    text = README.read_text()
    out = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        joined = block.replace("\\\n", " ")
        for line in joined.splitlines():
            code, _, comment = line.partition("#")
            if code.strip().startswith("wbc "):
                out.append((shlex.split(code)[1:], comment.strip()))
    return out


def test_readme_has_the_commands():
    names = {argv[0] for argv, _ in _commands()}
    assert {"walk", "paper", "push", "replay"} <= names


@pytest.mark.parametrize("argv, comment", _commands())
def test_readme_command_parses(argv, comment):
    parser = build_parser()
    parser.parse_args(argv)  # exits 2 (SystemExit) on a wrong option


def test_the_default_walk_is_what_the_readme_says(monkeypatch):
    configs = []

    def fake_run_walk(config, **kwargs):
        configs.append(config)
        return unsimulated_walk(None)

    monkeypatch.setattr(wbc.app.walk, "run_walk", fake_run_walk)
    (argv,) = [a for a, c in _commands() if "the default" in c]
    assert main(argv) == 0
    assert main(["walk"]) == 0
    robot = load_robot("talos_reduced")
    said, default = (build_plan(robot, c) for c in configs)
    assert said.footholds_sequence() == default.footholds_sequence()
    assert said.duration == default.duration
