"""Fuzzing of problem files, controller files and export sets: no input crashes ``synth`` or makes it lie.

Mutations of the shipped problems and of a controller file ``synth run`` wrote:
keys deleted, duplicated or added, values replaced by extreme numbers, wrong
types, deep nesting, huge integers, YAML 1.1 and JSON oddities written as raw
tokens. Every case must end in a validated object or a one-line error (exit 2)
naming where; through the command line the exit status is 0, 2 or 3, never a
traceback; a design is written only with exit 0 or 3 and ``synth verify`` of
the written file then gives the status the file states. Deterministic
(``derandomize=True``); the number of cases is in ``CASES``.

Tampering of the export set beside that controller file (a runtime file edited,
cut, extended, removed, replaced by a link or a folder, joined by a stranger; the
manifest's hash rewritten to match, or the manifest dropped; manifest entries
dropped, repeated, renamed or rehashed): a set that is not the one the writer gives
is never proven whole.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from pathlib import Path

import pytest
import yaml
from conftest import PROBLEMS, run_cli, seed_dict
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from synth.problem.spec import read_yaml

#: hypothesis cases per test of this module (their sum is the cases the default run tries)
CASES = {
    "problem_files": 1300,
    "controller_files": 700,
    "end_to_end_runs": 10,
    "export_sets": 300,
    "export_manifests": 40,
}
#: controller cases that still read as a valid design and get the full ``synth verify``
FULL_VERIFY_BUDGET = 30

#: deterministic, no deadline; no shrinking (a failing case is reported as found: shrinking deep values takes minutes)
FUZZ = {
    "derandomize": True,
    "deadline": None,
    "database": None,
    "suppress_health_check": list(HealthCheck),
    "phases": (Phase.explicit, Phase.generate),
}
SHIPPED = [read_yaml(p) for p in sorted(PROBLEMS.glob("*.yaml"))]
_serial = itertools.count()

#: raw tokens written into a file in place of a value (YAML problem files / JSON controller files)
YAML_TOKENS = [
    "1:30",
    "0x10",
    "010",
    "0o17",
    "0b101",
    "1_000",
    "1e400",
    "-1e400",
    ".inf",
    ".nan",
    "1" + "0" * 400,
    "[" * 40 + "]" * 40,
    "[" * 1200 + "]" * 1200,
    "!!python/object:os.system ls",
    "!!binary aGVsbG8=",
    "*nowhere",
    "&a [1, 2]",
    "yes",
    "~",
    "'1e-3'",
    "{a: 1, a: 2}",
    "[",
    "2001-12-14",
    "!!set {a, b}",
]
JSON_TOKENS = [
    "1" + "0" * 400,
    "-" + "9" * 40,
    "NaN",
    "Infinity",
    "-Infinity",
    "1e400",
    "[" * 40 + "]" * 40,
    "[" * 5000 + "]" * 5000,
    '{"a": 1, "a": 2}',
    "[1, 2",
    "null",
    "true",
    '"1e-3"',
]
EXTREMES = [
    0,
    -1,
    1e-300,
    1e300,
    -1e300,
    5e-324,
    1.7976931348623157e308,
    10**400,
    -(10**30),
    2**63,
    2**64,
    math.nan,
    math.inf,
    -math.inf,
    0.5,
    1e-13,
    1e13,
    3,
    200_000,
    10**6,
]
WRONG = ["text", "", True, False, None, [], {}, [1, 2, 3], {"min": 1}, {"min": 2.0, "max": 1.0}, [[]], "nan", "1e-3"]
TOKEN = "@@TOKEN@@"


def _paths(value, prefix=()):
    """Every path (tuple of keys and indices) into a nested dict/list value, down to 12 levels."""
    yield prefix
    if len(prefix) >= 12:
        return
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, (*prefix, i))


def _nest(depth: int):
    out: list = [1.0]
    for _ in range(depth):
        out = [out]
    return out


def _values(tokens):
    return st.one_of(
        st.sampled_from(EXTREMES),
        st.sampled_from(WRONG),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(10**500), max_value=10**500),
        st.text(max_size=12),
        st.sampled_from([_nest(40), _nest(300), list(range(100))]),
        st.sampled_from(tokens).map(lambda t: (TOKEN, t)),
    )


def _mutation(tokens):
    return st.tuples(
        st.sampled_from(["delete", "replace", "add", "duplicate"]),
        st.integers(0, 10**6),
        _values(tokens),
        st.text(min_size=1, max_size=8),
    )


def _mutate(data, mutations):
    """Apply the mutations; returns the new data and the raw tokens to substitute (by index)."""
    data = copy.deepcopy(data)
    raw: list[str] = []
    dups: list[tuple] = []
    for kind, pick, value, key in mutations:
        paths = [p for p in _paths(data) if p]
        if not paths:
            break
        path = paths[pick % len(paths)]
        parent = data
        for part in path[:-1]:
            parent = parent[part]
        if isinstance(value, tuple):
            raw.append(value[1])
            value = f"{TOKEN}{len(raw) - 1}"
        value = copy.deepcopy(value)  # never share (and later mutate) a strategy's own value
        if kind == "delete":
            del parent[path[-1]]
        elif kind == "replace":
            parent[path[-1]] = value
        elif kind == "add" and isinstance(parent, dict):
            parent[key] = value
        elif kind == "duplicate" and isinstance(parent, dict) and isinstance(path[-1], str):
            dups.append((path[-1], parent[path[-1]]))
    return data, raw, dups


def _render_yaml(data, raw, dups) -> str:
    try:
        text = yaml.safe_dump(data, sort_keys=False, width=10**6)
    except (yaml.YAMLError, RecursionError, OverflowError):
        text = json.dumps(data, default=str)
    for key, value in dups:  # a second top-level or nested occurrence of the same key, as the last line
        text += f"{key}: {json.dumps(value, default=str)}\n"
    for i, tok in reversed(list(enumerate(raw))):
        text = text.replace(f"'{TOKEN}{i}'", tok).replace(f"{TOKEN}{i}", tok)
    return text


def _render_json(data, raw, dups) -> str:
    text = json.dumps(data, default=str)
    if dups:
        key, value = dups[0]
        text = text[:-1] + f", {json.dumps(key)}: {json.dumps(value, default=str)}}}"
    for i, tok in reversed(list(enumerate(raw))):
        text = text.replace(f'"{TOKEN}{i}"', tok)
    return text


def _one_line(exc: Exception) -> None:
    text = str(exc)
    assert text and "\n" not in text and "Traceback" not in text, repr(text)


def _cli(*args):
    code, out, err = run_cli(*args)
    assert code in (0, 2, 3), (code, err[-2000:])
    assert "Traceback" not in err and "Traceback" not in out, err[-2000:]
    if code == 2:
        assert err.strip() and "\n" not in err.strip(), err
    return code, out, err


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def small_controller(workdir):
    """A verified controller of the seed problem on a small grid and a narrow wall range (quick to verify)."""
    data = seed_dict()
    data["grid"]["points"] = 200
    data["runtime"] = {"wall_range": [1.0e3, 2.0e3]}
    src = workdir / "small.yaml"
    src.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("run", src, "--out", workdir / "small", "--quiet")
    assert code == 0, err
    return json.loads((workdir / "small" / "controller.json").read_text(encoding="utf-8"))


def check_written(out: Path, code: int) -> None:
    """A design is written only with exit 0 or 3, and ``synth verify`` of it gives the status it states."""
    written = out / "controller.json"
    if code == 2:
        assert not written.exists(), "bad input wrote a controller"
        return
    if not written.exists():
        return
    stated = json.loads(written.read_text(encoding="utf-8")).get("status")
    if code == 0:
        assert stated == "verified"
    again, _, _ = _cli("verify", written)
    assert again == (0 if stated == "verified" else 3), (stated, again)


@pytest.mark.slow
@settings(max_examples=CASES["problem_files"], **FUZZ)
@given(base=st.sampled_from(SHIPPED), mutations=st.lists(_mutation(YAML_TOKENS), min_size=1, max_size=3))
def test_mutated_problem_files_load_or_fail_in_one_line(workdir, base, mutations):
    from synth.errors import ProblemError
    from synth.problem.spec import Problem, load_problem

    path = workdir / f"p{next(_serial)}.yaml"
    path.write_text(_render_yaml(*_mutate(base, mutations)), encoding="utf-8")
    try:
        problem = load_problem(path)
    except ProblemError as exc:
        _one_line(exc)
        out = workdir / f"out{path.stem}"
        code, _, err = _cli("run", path, "--out", out, "--quiet")
        assert code == 2, err
        assert not out.exists()
        return
    assert isinstance(problem, Problem)
    assert load_problem(problem.model_dump(mode="json")) == problem  # what was read validates again as itself


@pytest.mark.slow
@settings(max_examples=CASES["controller_files"], **FUZZ)
@given(mutations=st.lists(_mutation(JSON_TOKENS), min_size=1, max_size=3))
def test_mutated_controller_files_read_or_fail_in_one_line(workdir, small_controller, mutations):
    from synth.errors import DesignError, ProblemError
    from synth.verify import load_controller, read_controller

    path = workdir / f"c{next(_serial)}.json"
    path.write_text(_render_json(*_mutate(small_controller, mutations)), encoding="utf-8")
    try:
        read_controller(load_controller(path))
    except (DesignError, ProblemError) as exc:
        _one_line(exc)
        code, _, err = _cli("verify", path)
        assert code in (2, 3), err  # 3: a file that holds no design
        return
    if test_mutated_controller_files_read_or_fail_in_one_line.full_runs < FULL_VERIFY_BUDGET:
        test_mutated_controller_files_read_or_fail_in_one_line.full_runs += 1
        code, out, _ = _cli("verify", path)
        assert code in (0, 3)
        assert ("status              verified" in out) == (code == 0)


test_mutated_controller_files_read_or_fail_in_one_line.full_runs = 0


SET_FILES = ("seed_fig3_13_controller.h", "seed_fig3_13_controller.c", "seed_fig3_13_ros2.yaml")


@pytest.fixture(scope="module")
def small_set(workdir, small_controller):
    """The set ``synth run`` wrote beside the small controller, and the content its writer gives the design."""
    from synth.controller.file import load_controller
    from synth.verify import recomputed_content

    folder = workdir / "small"
    cf = load_controller(folder / "controller.json")
    return folder, {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}, cf.data, recomputed_content(cf)


def _tamper(folder: Path, files: dict[str, bytes], name: str, how: str, at: int, blob: bytes) -> bool:
    """Apply one tampering to a copy of the set in ``folder``; False when it changes nothing."""
    data = files[name]
    at %= len(data) + 1
    path = folder / name
    if how == "flip":
        if not data:
            return False
        i = at % len(data)
        new = data[:i] + bytes([data[i] ^ (blob[0] if blob and blob[0] else 1)]) + data[i + 1 :]
    elif how == "cut":
        new = data[:at]
    elif how == "insert":
        new = data[:at] + blob + data[at:]
    elif how == "remove":
        path.unlink()
        return True
    elif how == "symlink":
        path.unlink()
        path.symlink_to(folder / "controller.json")
        return True
    elif how == "folder":
        path.unlink()
        path.mkdir()
        return True
    else:  # a stranger beside the set, named as a runtime file
        (folder / f"x{at}_controller.c").write_bytes(data)
        return True
    path.write_bytes(new)
    return new != data


@settings(max_examples=CASES["export_sets"], **FUZZ)
@given(
    name=st.sampled_from(SET_FILES),
    how=st.sampled_from(["flip", "cut", "insert", "remove", "symlink", "folder", "stranger"]),
    at=st.integers(0, 10**6),
    blob=st.binary(min_size=1, max_size=40),
    rehash=st.booleans(),
    drop_manifest=st.booleans(),
)
def test_a_tampered_export_set_is_never_proven_whole(workdir, small_set, name, how, at, blob, rehash, drop_manifest):
    import hashlib
    import shutil

    from synth.export import check_export_set

    src, files, data, want = small_set
    folder = workdir / f"set{next(_serial)}"
    shutil.copytree(src, folder, symlinks=True)
    changed = _tamper(folder, files, name, how, at, blob)
    data = copy.deepcopy(data)
    if rehash and (folder / name).is_file() and not (folder / name).is_symlink():
        for f in data["manifest"]["files"]:
            if f["name"] == name:
                f["sha256"] = hashlib.sha256((folder / name).read_bytes()).hexdigest()
    if drop_manifest:
        data["manifest"] = None
    problems = check_export_set(folder / "controller.json", data, want)
    if drop_manifest and how == "remove" and name.endswith("_ros2.yaml"):
        changed = False  # without a manifest, the C files alone are a whole set of their own
    if not changed:
        assert problems == []
        return
    assert problems, f"{how} of {name} was proven whole"
    assert all("\n" not in p for p in problems)
    shutil.rmtree(folder)


MANIFEST_CHANGES = ["drop", "repeat", "rename", "rehash", "foreign", "dot", "nested"]


@settings(max_examples=CASES["export_manifests"], **FUZZ)
@given(changes=st.lists(st.tuples(st.sampled_from(MANIFEST_CHANGES), st.integers(0, 2)), min_size=1, max_size=3))
def test_a_tampered_manifest_gives_exit_3_or_2_in_one_line(workdir, small_set, changes):
    import shutil

    src, _, data, _ = small_set
    folder = workdir / f"man{next(_serial)}"
    shutil.copytree(src, folder, symlinks=True)
    data = copy.deepcopy(data)
    entries = data["manifest"]["files"]
    for how, i in changes:
        if not entries:
            break
        e = entries[i % len(entries)]
        if how == "drop":
            entries.remove(e)
        elif how == "repeat":
            entries.append(dict(e))
        elif how == "rename":
            e["name"] = "README.md"
        elif how == "rehash":
            e["sha256"] = "0" * 64
        elif how == "foreign":
            entries.append({"name": "other_controller.c", "sha256": "1" * 64})
        elif how == "dot":
            e["name"] = ".."
        else:
            e["name"] = "sub/" + e["name"]
    (folder / "controller.json").write_text(json.dumps(data, indent=2), encoding="utf-8")
    code, out, err = _cli("verify", folder / "controller.json")
    assert code in (2, 3), out[-800:]
    shutil.rmtree(folder)


def _cheap(data) -> bool:
    """Whether a valid mutated problem is small enough to design in a test (one base model, small filter)."""
    from synth.errors import ProblemError
    from synth.problem.spec import load_problem

    try:
        p = load_problem(data)
    except ProblemError:
        return True  # refused before anything is computed
    sc = p.base.scenarios
    return (
        sc is not None
        and len(sc) == 1
        and len(sc[0].modes) <= 2
        and p.filter.structure in ("lag", "none")
        and p.filter.sections == 1
    )


@settings(max_examples=CASES["end_to_end_runs"], **FUZZ)
@given(
    mutations=st.lists(
        st.tuples(st.sampled_from(["replace"]), st.integers(0, 10**6), st.sampled_from(EXTREMES + WRONG), st.just("x")),
        min_size=1,
        max_size=2,
    )
)
def test_mutated_problems_end_to_end(workdir, mutations):
    base = seed_dict()
    base["grid"]["points"] = 200
    base["runtime"] = {"wall_range": [1.0e3, 2.0e3]}
    data, raw, dups = _mutate(base, mutations)
    if isinstance(data.get("grid"), dict):
        data["grid"]["points"] = 200
    if not _cheap(data):
        data = base
    path = workdir / f"e{next(_serial)}.yaml"
    path.write_text(_render_yaml(data, raw, dups), encoding="utf-8")
    out = workdir / f"out{path.stem}"
    code, _, _ = _cli("run", path, "--out", out, "--quiet")
    check_written(out, code)


def test_cases_tried_by_default():
    assert sum(CASES.values()) >= 2000
