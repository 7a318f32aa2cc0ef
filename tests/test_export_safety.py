"""Exports that cannot lie and export sets that are one unit.

Each test is a case found by trying ``synth`` as a hostile user would: a tampered or
unverified controller file exported or verified, a run into a folder holding another
set, a write that fails half-way, SIGINT and SIGTERM sent (for real, to a subprocess)
while a set is being written. Whether a folder holds one set is judged without the
manifest: every runtime file beside ``controller.json`` must be the one its problem
name gives and must name that problem.
"""

from __future__ import annotations

import json
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import RULED_OUT, SEED, assert_one_line_error, read_json, run_cli

from synth.errors import DesignError
from synth.export import check_export_set
from synth.export.c_code import c_identifier

GCC = shutil.which("gcc")
RUNTIME_SUFFIXES = ("_controller.h", "_controller.c", "_ros2.yaml")


@pytest.fixture(scope="module")
def seed_set(tmp_path_factory):
    """A folder holding the verified export set of the seed problem, as ``synth run`` writes it."""
    out = tmp_path_factory.mktemp("seed-set") / "out"
    code, _, err = run_cli("run", SEED, "--out", out)
    assert code == 0, err
    return out


@pytest.fixture
def folder(seed_set, tmp_path):
    dst = tmp_path / "set"
    shutil.copytree(seed_set, dst)
    return dst


def mixed(folder: Path) -> list[str]:
    """What shows that ``folder`` does not hold exactly one set (independent of the manifest)."""
    out = [f"temporary file {p.name}" for p in folder.iterdir() if p.name.startswith(".")]
    data = read_json(folder / "controller.json")
    name = data["problem"]["name"]
    ident = c_identifier(name)
    for p in folder.iterdir():
        if p.name.endswith(RUNTIME_SUFFIXES):
            if not p.name.startswith(ident + "_"):
                out.append(f"{p.name} beside the controller.json of {name!r}")
            elif f"for problem: {name}" not in p.read_text(encoding="utf-8"):
                out.append(f"{p.name} does not name {name!r}")
    return out


def _write(path: Path, data: dict) -> Path:
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


# ---- 12.1 export and verify cannot lie --------------------------------------------------------------


def _rhp_zero_in_q(data: dict) -> dict:
    """The seed file with a right-half-plane zero put in Q, still claiming 'verified'."""
    num, den = [-0.001, 1.0], [0.0278854, 1.0]
    data["filter"] = {"structure": "rational", "num": num, "den": den, "sections": [{"num": num, "den": den}]}
    data["prefilter"] = None
    data["discrete"] = None
    return data


def test_export_of_an_unverified_design_writes_no_runtime_file(folder, tmp_path):
    src = _write(tmp_path / "tampered.json", _rhp_zero_in_q(read_json(folder / "controller.json")))
    out = tmp_path / "out"
    code, stdout, stderr = run_cli("export", src, "--out", out)
    assert code == 3, stdout + stderr
    assert "the design is not verified (realisability: block Q^-1" in stderr and "no runtime file was written" in stderr
    assert "unverified: continuous criteria" in stderr
    assert not out.exists(), "nothing may be written without --force"


@pytest.mark.skipif(GCC is None, reason="gcc is not installed")
def test_forced_export_stamps_every_file_not_verified(folder, tmp_path):
    src = _write(tmp_path / "tampered.json", _rhp_zero_in_q(read_json(folder / "controller.json")))
    out = tmp_path / "out"
    code, stdout, stderr = run_cli("export", src, "--out", out, "--force")
    assert code == 3, stderr
    data = read_json(out / "controller.json")
    assert data["status"] == "unverified" and data["manifest"]["forced"] is True
    assert max(abs(np.roots(data["discrete"]["force_path"]["den"]))) > 1.0, "H(z) of this design is unstable"
    for name in ("seed_fig3_13_controller.h", "seed_fig3_13_controller.c", "seed_fig3_13_ros2.yaml"):
        text = (out / name).read_text(encoding="utf-8")
        assert "NOT VERIFIED" in text and "realisability:" in text, name
        assert "Certificate status: verified" not in text and "status verified" not in text, name
    c = out / "seed_fig3_13_controller.c"
    build = subprocess.run([GCC, "-std=c99", "-c", "-o", str(tmp_path / "x.o"), str(c)], capture_output=True, text=True)
    assert build.returncode != 0 and "NOT VERIFIED" in build.stderr, (
        "an unverified controller must not build by accident"
    )
    build = subprocess.run(
        [GCC, "-std=c99", "-DSEED_FIG3_13_CONTROLLER_ALLOW_UNVERIFIED", "-c", "-o", str(tmp_path / "x.o"), str(c)],
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stderr


def _unstable_sos(d):
    d["discrete"]["force_path"]["sos"][0][5] = 4.0


def _huge_kp(d):
    d["discrete"]["servo"]["kp"] = 1.0e6


def _slow_ts(d):
    d["discrete"]["sample_time"] = 0.1


def _one_digit(d):
    d["discrete"]["filter"]["num"][1] *= 1.0 + 1e-6


@pytest.mark.parametrize(
    "mutate, block",
    [(_unstable_sos, "force_path"), (_huge_kp, "servo"), (_slow_ts, "settings"), (_one_digit, "filter")],
    ids=["unstable-force-path-sos", "kp-1e6", "Ts-0.1", "filter-num-1e-6"],
)
def test_verify_recomputes_the_discrete_section(folder, mutate, block):
    data = read_json(folder / "controller.json")
    mutate(data)
    path = _write(folder / "controller.json", data)
    code, out, err = run_cli("verify", path)
    assert code == 3, out + err
    assert f"diagnosis: discrete {block}: discrete.{'' if block == 'settings' else block}" in out, out
    assert "the runtimes would run a controller that is not the design" in out


def test_verify_accepts_rounding_in_the_discrete_section(folder):
    data = read_json(folder / "controller.json")
    data["discrete"]["force_path"]["sos"][0][0] *= 1.0 + 1e-13
    code, out, err = run_cli("verify", _write(folder / "controller.json", data))
    assert "diagnosis: discrete" not in out
    assert code == 0, (
        out + err
    )  # rounding is not a difference, and the set is whole: the manifest lists the other files
    assert check_export_set(folder / "controller.json") == []


def test_verify_servo_alpha_kp_kd_must_agree(folder):
    data = read_json(folder / "controller.json")
    data["servo"]["alpha"] = 25.0
    code, out, err = run_cli("verify", _write(folder / "controller.json", data))
    assert code == 3, out + err
    assert "diagnosis: servo: kp = 199.99999999999997 is not the gain alpha = 25.0 gives (250.0)" in out
    assert "diagnosis: servo: kd = " in out


@pytest.mark.parametrize("version", ["9.9", 2, None, "1.99", "1"], ids=["9.9", "int-2", "missing", "1.99", "no-minor"])
def test_verify_refuses_a_schema_version_it_does_not_read(folder, version):
    data = read_json(folder / "controller.json")
    if version is None:
        del data["schema_version"]
    else:
        data["schema_version"] = version
    code, out, err = run_cli("verify", _write(folder / "controller.json", data))
    assert code == 2 and out == ""
    assert_one_line_error(err, r"schema_version .* is not one this synth reads \(1\.0 to 1\.2, a string\)")


def test_verify_validates_the_file_against_the_shipped_schema(folder):
    data = read_json(folder / "controller.json")
    data["discrete"]["force_filter"] = {"coefficient": 2.0}
    path = _write(folder / "controller.json", data)
    code, out, err = run_cli("verify", path)
    assert code == 2 and out == ""
    assert_one_line_error(
        err, r"controller\.json discrete/force_filter/coefficient: 2\.0 is greater than the maximum of 1"
    )
    from synth.export.runtime import Controller

    with pytest.raises(DesignError, match=r"discrete/force_filter/coefficient"):
        Controller.from_json(path)


# ---- 12.2 the export set as one unit ------------------------------------------------------------------


def test_manifest_lists_every_file_with_its_sha256(folder):
    import hashlib

    data = read_json(folder / "controller.json")
    names = sorted(f["name"] for f in data["manifest"]["files"])
    assert names == ["seed_fig3_13_controller.c", "seed_fig3_13_controller.h", "seed_fig3_13_ros2.yaml"]
    assert sorted(p.name for p in folder.iterdir()) == ["controller.json", *names]
    for f in data["manifest"]["files"]:
        assert hashlib.sha256((folder / f["name"]).read_bytes()).hexdigest() == f["sha256"]
    assert check_export_set(folder / "controller.json") == [] and mixed(folder) == []
    code, out, _ = run_cli("verify", folder / "controller.json")
    assert code == 0 and "export set          whole: every file of the manifest beside it" in out
    (folder / "seed_fig3_13_controller.c").write_text("/* edited */\n", encoding="utf-8")
    code, out, _ = run_cli("verify", folder / "controller.json")
    assert (
        code == 3
        and "diagnosis: export set: seed_fig3_13_controller.c is not the file written with controller.json" in out
    )


def test_a_controller_file_alone_verifies_and_a_partial_set_does_not(folder, tmp_path):
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(folder / "controller.json", alone / "controller.json")
    code, out, _ = run_cli("verify", alone / "controller.json")
    assert code == 0 and "export set          not beside it: none of the 3 files of the manifest" in out
    (folder / "seed_fig3_13_ros2.yaml").unlink()
    code, out, _ = run_cli("verify", folder / "controller.json")
    assert code == 3 and "diagnosis: export set: seed_fig3_13_ros2.yaml is listed in controller.json but missing" in out


def test_infeasible_run_in_a_verified_folder_leaves_no_verified_c_file(folder):
    code, out, err = run_cli("run", RULED_OUT, "--out", folder)
    assert code == 3, err
    assert sorted(p.name for p in folder.iterdir()) == ["controller.json"]
    assert read_json(folder / "controller.json")["status"] == "infeasible"
    for name in ("seed_fig3_13_controller.h", "seed_fig3_13_controller.c", "seed_fig3_13_ros2.yaml"):
        assert f"removed {folder / name} (of the earlier set)" in out


def test_a_set_of_another_name_or_fewer_formats_replaces_the_earlier_one(folder, tmp_path):
    data = read_json(folder / "controller.json")
    data["problem"]["name"] = "renamed arm"
    src = _write(tmp_path / "renamed.json", data)
    code, out, err = run_cli("export", src, "--out", folder)
    assert code == 0, err
    assert sorted(p.name for p in folder.iterdir()) == [
        "controller.json",
        "renamed_arm_controller.c",
        "renamed_arm_controller.h",
        "renamed_arm_ros2.yaml",
    ]
    assert mixed(folder) == [] and check_export_set(folder / "controller.json") == []
    code, out, err = run_cli("export", folder / "controller.json", "--format", "json")
    assert code == 0, err
    assert [p.name for p in folder.iterdir()] == ["controller.json"]


def _limited(limit: int):
    import resource

    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead of killing
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def test_a_write_that_fails_half_way_is_an_error_and_leaves_the_earlier_set(folder, tmp_path):
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    data = read_json(folder / "controller.json")
    data["problem"]["name"] = "other"
    src = _write(tmp_path / "other.json", data)
    sizes = sorted(len(b) for b in before.values())
    limit = (sizes[-2] + sizes[-1]) // 2  # the runtime files fit, controller.json (written last) does not
    proc = subprocess.run(
        [sys.executable, "-m", "synth", "export", str(src), "--out", str(folder)],
        capture_output=True,
        text=True,
        preexec_fn=_limited(limit),
        timeout=120,
    )
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert_one_line_error(proc.stderr, r"cannot be written \(File too large\); nothing of the new set was written")


DRIVER = """
import json, sys
from pathlib import Path
from synth.export import write_exports

a = json.loads(Path(sys.argv[1]).read_text(encoding="utf-8"))
b = json.loads(json.dumps(a))
b["problem"]["name"] = "other arm"
folder = Path(sys.argv[2])
write_exports(a, folder, formats=("json", "c", "ros2"))
print("ready", flush=True)
i = 0
while True:
    write_exports(b if i % 2 == 0 else a, folder, formats=("json", "c", "ros2"))
    i += 1
"""


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signals_while_sets_are_written_leave_one_whole_set(seed_set, tmp_path, signum):
    script = tmp_path / "driver.py"
    script.write_text(DRIVER, encoding="utf-8")
    rng = random.Random(12)
    found = []
    for trial in range(8):
        folder = tmp_path / f"trial{trial}"
        proc = subprocess.Popen(
            [sys.executable, str(script), str(seed_set / "controller.json"), str(folder)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        time.sleep(rng.uniform(0.02, 0.3))
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
        # killed by the signal outside a write, or by the exception it raises inside one
        assert proc.returncode in ((-signal.SIGINT, 130) if signum == signal.SIGINT else (-signal.SIGTERM, 143)), err
        found += [f"trial {trial}: {m}" for m in mixed(folder) + check_export_set(folder / "controller.json")]
    assert found == [], found


def test_a_signal_to_synth_run_leaves_no_temporary_file(tmp_path):
    out = tmp_path / "out"
    for signum, delay in ((signal.SIGTERM, 1.5), (signal.SIGINT, 2.0)):
        proc = subprocess.Popen(
            [sys.executable, "-m", "synth", "run", str(SEED), "--out", str(out), "--quiet"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(delay)
        proc.send_signal(signum)
        proc.communicate(timeout=120)
        if out.exists():
            assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
            if (out / "controller.json").exists():
                assert mixed(out) == [] and check_export_set(out / "controller.json") == []
