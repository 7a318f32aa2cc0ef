"""The compiled solver kept on disk: reused when sound, rebuilt when damaged or foreign, the same designs with and without it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth.synthesis.backends import solver_cache
from synth.synthesis.backends.solver_cache import ENV, cache_dir, cached_solver, entry_path, solver_key

ca = pytest.importorskip("casadi")

ROOT = Path(__file__).resolve().parents[1]
_OPTS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12}
_SHAPE = "tiny-rosenbrock"

_BUILD = """
import casadi as ca

def build(opts):
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 2)
    f = (p[0] - x[0]) ** 2 + p[1] * (x[1] - x[0] ** 2) ** 2
    return ca.nlpsol("tiny", "ipopt", {"x": x, "p": p, "f": f, "g": x[0] + x[1]}, opts), {"n_epi": 0}
"""
_ns: dict = {}
exec(_BUILD, _ns)


class _Counted:
    def __init__(self, opts=_OPTS):
        self.calls, self.opts = 0, opts

    def __call__(self):
        self.calls += 1
        return _ns["build"](self.opts)


def _solve(solver) -> np.ndarray:
    sol = solver(x0=[-1.2, 1.0], p=[1.0, 100.0], lbg=-np.inf, ubg=1.5)
    return np.concatenate([np.asarray(sol["x"]).ravel(), np.asarray(sol["f"]).ravel(), [solver.stats()["iter_count"]]])


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A cache folder where every solver is worth storing (the tiny NLP builds and reads back in about the same time)."""
    monkeypatch.setenv(ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(solver_cache, "worth_storing", lambda built, read: True)
    return tmp_path / "cache"


@pytest.fixture
def slow_reads(tmp_path, monkeypatch):
    """A cache folder where no solver is worth storing: reading back loses to building."""
    monkeypatch.setenv(ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(solver_cache, "worth_storing", lambda built, read: False)
    return tmp_path / "cache"


def test_worth_storing_only_what_reads_back_faster_than_it_builds():
    assert solver_cache.worth_storing(0.2, 0.1)
    assert not solver_cache.worth_storing(0.1, 0.2)
    assert not solver_cache.worth_storing(0.1, 0.1)


def test_a_solver_not_worth_storing_leaves_a_header_and_is_built_again_without_a_read(slow_reads, monkeypatch):
    cold = _Counted()
    s1, sizes = cached_solver(_SHAPE, _OPTS, cold)
    path = entry_path(slow_reads, _SHAPE)
    head, _, payload = path.read_bytes().partition(b"\n")
    meta = json.loads(head)
    assert cold.calls == 1 and payload == b"" and meta["stored"] is False and meta["size"] == 0
    assert meta["key"] == solver_key(_SHAPE, _OPTS) and meta["build_seconds"] >= 0 and meta["read_seconds"] >= 0
    stamp, before = path.stat().st_mtime_ns, path.read_bytes()

    def no_read(text):
        raise AssertionError("a solver marked not worth storing was read back")

    monkeypatch.setattr(ca.Function, "deserialize", staticmethod(no_read))
    warm = _Counted()
    s2, sizes2 = cached_solver(_SHAPE, _OPTS, warm)
    assert warm.calls == 1 and sizes2 == sizes  # built, not read
    assert path.stat().st_mtime_ns == stamp and path.read_bytes() == before  # and the header left as it was
    assert _solve(s1).tobytes() == _solve(s2).tobytes() == _solve(_ns["build"](_OPTS)[0]).tobytes()


@pytest.mark.parametrize("damage", ["payload-added", "garbage-header", "other-key"])
def test_a_damaged_header_is_decided_again(slow_reads, monkeypatch, damage):
    cached_solver(_SHAPE, _OPTS, _Counted())
    path = entry_path(slow_reads, _SHAPE)
    head = path.read_bytes().partition(b"\n")[0]
    meta = json.loads(head)
    path.write_bytes({
        "payload-added": head + b"\n" + b"x" * 10,
        "garbage-header": b"{not json\n",
        "other-key": json.dumps({**meta, "key": "0" * 64}).encode() + b"\n",
    }[damage])
    monkeypatch.setattr(solver_cache, "worth_storing", lambda built, read: True)
    again = _Counted()
    cached_solver(_SHAPE, _OPTS, again)
    assert again.calls == 1
    assert solver_cache._read(path, solver_key(_SHAPE, _OPTS))[0] is not None  # decided again: now stored


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(ENV, str(tmp_path))
    assert cache_dir() == tmp_path
    for off in ("", "off", " off "):
        monkeypatch.setenv(ENV, off)
        assert cache_dir() is None
    monkeypatch.delenv(ENV)
    assert cache_dir() is None  # off unless asked for: a solver builds faster than it reads back


def test_a_warm_entry_is_used_and_solves_bit_for_bit_like_a_fresh_build(folder):
    cold = _Counted()
    s1, sizes = cached_solver(_SHAPE, _OPTS, cold)
    assert cold.calls == 1 and sizes == {"n_epi": 0}
    assert entry_path(folder, _SHAPE).is_file()
    warm = _Counted()
    s2, sizes2 = cached_solver(_SHAPE, _OPTS, warm)
    assert warm.calls == 0 and sizes2 == sizes
    fresh = _ns["build"](_OPTS)[0]
    a, b, c = _solve(s1), _solve(s2), _solve(fresh)
    assert a.tobytes() == b.tobytes() == c.tobytes()
    assert s2.stats()["return_status"] == "Solve_Succeeded" and abs(a[0] + a[1] - 1.5) < 1e-6  # solved, on the constraint


@pytest.mark.parametrize("damage", ["truncated", "garbage", "payload", "empty"])
def test_a_damaged_entry_is_rebuilt_never_loaded(folder, damage):
    cached_solver(_SHAPE, _OPTS, _Counted())
    path = entry_path(folder, _SHAPE)
    data = path.read_bytes()
    head, _, payload = data.partition(b"\n")
    broken = {
        "truncated": data[: len(data) // 2],
        "garbage": os.urandom(4096),
        "payload": head + b"\n" + payload[:100] + bytes([payload[100] ^ 1]) + payload[101:],  # one bit flipped, header intact
        "empty": b"",
    }[damage]
    path.write_bytes(broken)
    again = _Counted()
    solver, _ = cached_solver(_SHAPE, _OPTS, again)
    assert again.calls == 1
    assert path.read_bytes() == data  # rewritten whole
    assert _solve(solver).tobytes() == _solve(_ns["build"](_OPTS)[0]).tobytes()


def test_an_entry_of_another_key_is_rebuilt(folder):
    other = {**_OPTS, "ipopt.tol": 1e-6}
    assert solver_key(_SHAPE, other) != solver_key(_SHAPE, _OPTS)
    cached_solver(_SHAPE, other, _Counted(other))
    again = _Counted()
    cached_solver(_SHAPE, _OPTS, again)
    assert again.calls == 1
    warm = _Counted()
    cached_solver(_SHAPE, _OPTS, warm)
    assert warm.calls == 0


def test_the_key_changes_with_the_source_of_the_nlp(monkeypatch):
    before = solver_key(_SHAPE, _OPTS)
    monkeypatch.setattr(solver_cache, "_source_digest", lambda: "edited")
    assert solver_key(_SHAPE, _OPTS) != before
    monkeypatch.setattr(solver_cache, "__version__", "0.0.0-other")
    assert solver_key(_SHAPE, _OPTS) != before


@pytest.mark.parametrize("off", ["", "off"])
def test_turned_off_nothing_is_written(tmp_path, monkeypatch, off):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(ENV, off)
    for _ in range(2):
        build = _Counted()
        cached_solver(_SHAPE, _OPTS, build)
        assert build.calls == 1
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_folder_still_gives_the_solver(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(ENV, str(blocker / "cache"))
    solver, _ = cached_solver(_SHAPE, _OPTS, _Counted())
    assert _solve(solver).tobytes() == _solve(_ns["build"](_OPTS)[0]).tobytes()


def test_processes_writing_one_entry_at_once_leave_it_sound(folder):
    script = _BUILD + (
        "from synth.synthesis.backends.solver_cache import cached_solver\n"
        f"s, _ = cached_solver({_SHAPE!r}, {_OPTS!r}, lambda: build({_OPTS!r}))\n"
        "print(s.n_in())\n"
    )
    env = {**os.environ, ENV: str(folder)}
    procs = [subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(4)]
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err.decode()
    assert [p.name for p in folder.iterdir()] == [entry_path(folder, _SHAPE).name]  # no temporary file left
    entry = solver_cache._read(entry_path(folder, _SHAPE), solver_key(_SHAPE, _OPTS))
    assert entry is not None
    warm = _Counted()
    cached_solver(_SHAPE, _OPTS, warm)
    # the processes timed their own build and read (this process's choice is not theirs): stored, or a header
    assert warm.calls == (0 if entry[0] is not None else 1)


_PROBLEMS = ["seed-fig3-13", "seed-force", "seed-uncertain-base", "seed-sampled-1e5"]


@pytest.mark.slow
@pytest.mark.parametrize("name", _PROBLEMS)
def test_synth_run_writes_the_same_controller_cold_warm_and_off(tmp_path, name):
    def run(tag: str, cache: str) -> bytes:
        out = tmp_path / tag
        env = {**os.environ, ENV: cache}
        proc = subprocess.run([sys.executable, "-m", "synth", "run", str(ROOT / "problems" / f"{name}.yaml"), "--out", str(out), "--quiet"], env=env, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr
        return (out / "controller.json").read_bytes()

    folder = tmp_path / "cache"
    cold = run("cold", str(folder))
    entries = sorted(folder.glob("ipopt-*.casadi"))
    # every MX solver gets an entry (stored, or a header where it reads back slower than it builds); the SX ones
    # of the sampled wall constraint are never offered
    assert bool(entries) == (name != "seed-sampled-1e5")
    stamps = [p.stat().st_mtime_ns for p in entries]
    warm = run("warm", str(folder))
    assert [p.stat().st_mtime_ns for p in sorted(folder.glob("ipopt-*.casadi"))] == stamps  # not rewritten
    off = run("off", "off")
    assert cold == warm == off


@pytest.mark.slow
@pytest.mark.parametrize("name", ["seed-fig3-13", "seed-uncertain-base"])
def test_a_stored_solver_read_back_gives_the_same_design_bit_for_bit(folder, monkeypatch, name):
    """The read-back path on real problems, whatever this machine's timings: every solver stored, then read."""
    import synth
    from synth.synthesis.backends import ipopt

    problem = synth.load_problem(ROOT / "problems" / f"{name}.yaml")

    def design_bits(cache: str) -> bytes:
        monkeypatch.setenv(ENV, cache)
        ipopt._build.cache_clear()
        r = synth.synthesize(problem)
        return np.r_[r.design.kp, r.design.kd, np.ravel(r.design.sections), r.objective].tobytes()

    try:
        cold = design_bits(str(folder))
        stored = sorted(folder.glob("ipopt-*.casadi"))
        assert stored and all(solver_cache._read(p, json.loads(p.read_bytes().partition(b"\n")[0])["key"])[0] for p in stored)
        warm = design_bits(str(folder))
        off = design_bits("off")
    finally:
        ipopt._build.cache_clear()
    assert cold == warm == off
