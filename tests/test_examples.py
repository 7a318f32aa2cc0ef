"""``synth examples``: the shipped problems listed and copied out, byte for byte, without touching the originals."""

from __future__ import annotations

import json

from conftest import PROBLEMS, assert_one_line_error, run_cli


def _shipped() -> set[str]:
    return {p.relative_to(PROBLEMS).with_suffix("").as_posix() for p in PROBLEMS.rglob("*.yaml")}


def test_list_names_every_shipped_problem():
    code, out, err = run_cli("examples", "--json")
    assert code == 0, err
    listed = json.loads(out)["examples"]
    assert {e["name"] for e in listed} == _shipped()
    assert {"seed-fig3-13", "rigs/table-4.1"} <= {e["name"] for e in listed}
    seed = next(e for e in listed if e["name"] == "seed-fig3-13")
    assert seed["summary"].startswith("The seed's example")
    code, text, _ = run_cli("examples")
    assert code == 0 and len(text.splitlines()) == len(_shipped())


def test_copy_writes_the_file_as_shipped_and_loads(tmp_path):
    from synth import load_problem

    code, out, err = run_cli("examples", "copy", "seed-sampled-1e5", tmp_path / "work")
    assert code == 0, err
    copied = tmp_path / "work" / "seed-sampled-1e5.yaml"
    assert copied.read_bytes() == (PROBLEMS / "seed-sampled-1e5.yaml").read_bytes()
    assert load_problem(copied) == load_problem(PROBLEMS / "seed-sampled-1e5.yaml")
    code, _, err = run_cli("examples", "copy", "rigs/table-4.1.yaml", tmp_path / "work")
    assert code == 0, err
    assert (tmp_path / "work" / "table-4.1.yaml").read_bytes() == (PROBLEMS / "rigs" / "table-4.1.yaml").read_bytes()


def test_copy_never_overwrites_without_force(tmp_path):
    target = tmp_path / "seed-fig3-13.yaml"
    target.write_text("mine\n")
    code, out, err = run_cli("examples", "copy", "seed-fig3-13", tmp_path)
    assert code == 2 and out == ""
    assert_one_line_error(err, r"exists", r"--force")
    assert target.read_text() == "mine\n"
    code, _, err = run_cli("examples", "copy", "seed-fig3-13", tmp_path, "--force")
    assert code == 0, err
    assert target.read_bytes() == (PROBLEMS / "seed-fig3-13.yaml").read_bytes()


def test_bad_copy_requests_are_one_line_errors(tmp_path):
    code, _, err = run_cli("examples", "copy", "no-such-problem", tmp_path)
    assert code == 2
    assert_one_line_error(err, r"no example named 'no-such-problem'", r"seed-fig3-13")
    code, _, err = run_cli("examples", "copy", "seed-fig3-13")
    assert code == 2
    assert_one_line_error(err, r"needs NAME and DIR")
    assert list(tmp_path.iterdir()) == []


def test_the_build_hook_packages_every_shipped_problem(tmp_path):
    """setup.py's build step copies problems/ into the package (what the wheel holds as synth/examples)."""
    from conftest import ROOT
    from setuptools.dist import Distribution

    source = (ROOT / "setup.py").read_text()
    hook = source[: source.index("setup(cmdclass")]
    namespace: dict = {"__file__": str(ROOT / "setup.py")}
    exec(compile(hook, str(ROOT / "setup.py"), "exec"), namespace)  # the class, not the setup() call
    cmd = namespace["BuildWithExamples"](Distribution({"packages": []}))
    cmd.initialize_options()
    cmd.build_lib = str(tmp_path)
    cmd.finalize_options()
    cmd.run()
    built = {
        p.relative_to(tmp_path / "synth" / "examples").with_suffix("").as_posix()
        for p in (tmp_path / "synth" / "examples").rglob("*.yaml")
    }
    assert built == _shipped()
