"""The documentation's generated pages: the problem-file reference covers every key of the schema,
the command-line reference every command and option of the parser, and a new tutorial page is
picked up by the index without editing it."""

from __future__ import annotations

import argparse
import sys

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT / "docs" / "_ext"))
synth_docs = pytest.importorskip("synth_docs")


def _models():
    from pydantic import BaseModel

    from synth.problem.spec import Problem

    seen, queue = [], [Problem]
    while queue:
        model = queue.pop()
        if model in seen:
            continue
        seen.append(model)
        for field in model.model_fields.values():
            queue += [
                m for m in synth_docs._models_of(field.annotation) if isinstance(m, type) and issubclass(m, BaseModel)
            ]
    return seen


def test_problem_reference_lists_every_key_of_every_block():
    page = synth_docs.problem_reference()
    models = _models()
    assert len(models) > 10
    for model in models:
        assert f"`{model.__module__}.{model.__name__}`" in page, model
        for name in model.model_fields:
            assert f"| `{name}` |" in page, f"{model.__name__}.{name}"
    # bounds and defaults come from the schema itself
    assert "| `points` | int | `2000` | ≥ 10, ≤ 20000 |" in page
    assert "| `max_ratio` | float | `0.99` | > 0, < 1 |" in page


def test_cli_reference_lists_every_command_and_option():
    from synth.cli import COMMANDS, build_parser

    page = synth_docs.cli_reference()
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(COMMANDS)
    for name, p in sub.choices.items():
        assert f"## `synth {name}`" in page
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for option in action.option_strings:
                assert f"`{option}`" in page, (name, option)


def test_a_new_top_level_page_is_listed_as_a_tutorial(tmp_path):
    for name in ("index", "quickstart", "theory", "seed-example", "sampled", "ros2", "zeta"):
        (tmp_path / f"{name}.md").write_text(f"# {name}\n")
    assert synth_docs.tutorial_pages(tmp_path) == ["seed-example", "sampled", "ros2", "zeta"]
