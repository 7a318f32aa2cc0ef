"""Files ``synth`` writes get the mode the umask gives, and are written atomically."""

from __future__ import annotations

import os
import stat

import pytest

from synth.atomic import write_bytes_atomic, write_text_atomic


@pytest.fixture
def umask():
    """Set the process umask for one test and restore it afterwards."""
    old = os.umask(0o022)
    try:
        yield lambda value: os.umask(value)
    finally:
        os.umask(old)


@pytest.mark.parametrize(("mask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_mode_follows_umask(tmp_path, umask, mask, mode):
    umask(mask)
    new = write_text_atomic(tmp_path / "a.json", "{}\n")
    assert stat.S_IMODE(new.stat().st_mode) == mode
    # replacing an existing file: the new file's mode is the umask's too, and no temporary is left
    (tmp_path / "b.bin").write_bytes(b"old")
    os.chmod(tmp_path / "b.bin", 0o600 if mode != 0o600 else 0o644)
    out = write_bytes_atomic(tmp_path / "b.bin", b"new")
    assert out.read_bytes() == b"new"
    assert stat.S_IMODE(out.stat().st_mode) == mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.bin"]


def test_controller_file_readable_by_others_under_022(tmp_path, umask):
    from conftest import SEED

    import synth
    from synth.model.design import Design
    from synth.model.plant import plant_of

    umask(0o022)
    problem = synth.load_problem(SEED)
    hand = Design.from_alpha(plant_of(problem), 20.0, [(0.01, 0.1)])
    path = synth.analyze(problem, hand).to_json(tmp_path / "controller.json")
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
