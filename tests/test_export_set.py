"""The export set as one unit: proven whole by ``synth verify``, written whole, never touching a user's file.

Each tampering below passed ``synth verify`` (exit 0) before the set was rendered again
from the design and compared byte for byte, and before every stored claim was compared
with its recomputation; each must now give exit 3 and a line naming what is wrong.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import SEED, run_cli

from synth.atomic import folder_lock
from synth.controller.file import load_controller, validate_controller
from synth.errors import DesignError
from synth.export import check_export_set, previous_set, write_exports
from synth.export.manifest import MAX_MEMBER_BYTES
from synth.export.runtime import FAULT_INPUT, MASS_INVALID, Controller
from synth.export.targets import TARGETS, Target, content_of, register_target

GCC, GXX = shutil.which("gcc"), shutil.which("g++")
C = "seed_fig3_13_controller.c"
H = "seed_fig3_13_controller.h"
YAML = "seed_fig3_13_ros2.yaml"
KP = "_kp = 199.99999999999997;"


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("set") / "seed"
    code, _, err = run_cli("run", SEED, "--out", out, "--quiet")
    assert code == 0, err
    return out


@pytest.fixture
def folder(made, tmp_path):
    dst = tmp_path / "set"
    shutil.copytree(made, dst)
    return dst


def _edit_json(folder: Path, change) -> None:
    path = folder / "controller.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    change(data)
    path.write_text(json.dumps(data, indent=2), encoding="utf-8")


def _rehash(folder: Path, name: str) -> None:
    digest = hashlib.sha256((folder / name).read_bytes()).hexdigest()

    def change(d):
        for f in d["manifest"]["files"]:
            if f["name"] == name:
                f["sha256"] = digest

    _edit_json(folder, change)


def _kp_times_ten(folder: Path) -> None:
    text = (folder / C).read_text(encoding="utf-8")
    assert KP in text
    (folder / C).write_text(text.replace(KP, "_kp = 1999.9999999999997;"), encoding="utf-8")


def _verify(folder: Path) -> tuple[int, str]:
    code, out, err = run_cli("verify", folder / "controller.json")
    assert "Traceback" not in err
    return code, out + err


def test_an_untouched_set_is_proven_whole(folder):
    code, out = _verify(folder)
    assert code == 0, out
    assert (
        "export set          whole: every file of the manifest beside it, each the file the writer gives this design "
        "(3 runtime files)" in out
    )


@pytest.mark.parametrize("manifest", ["kept, SHA-256 updated", "removed", "null"])
def test_kp_times_ten_in_the_c_file_is_found_with_and_without_manifest(folder, manifest):
    _kp_times_ten(folder)
    if manifest == "removed":
        _edit_json(folder, lambda d: d.pop("manifest"))
    elif manifest == "null":
        _edit_json(folder, lambda d: d.__setitem__("manifest", None))
    else:
        _rehash(folder, C)
    code, out = _verify(folder)
    assert code == 3 and f"diagnosis: export set: {C} is not the file the writer gives this design" in out


def test_the_fault_latch_deleted_with_its_sha_updated_is_found(folder):
    text = (folder / C).read_text(encoding="utf-8")
    latch = "    if (c->fault) {\n        return c->last_output;\n    }\n"
    assert latch in text
    (folder / C).write_text(text.replace(latch, ""), encoding="utf-8")
    _rehash(folder, C)
    code, out = _verify(folder)
    assert code == 3 and f"{C} is not the file the writer gives this design" in out


def test_limits_claimed_while_the_c_code_has_none_are_found(folder):
    def claim(d):
        for block in (d["problem"]["runtime"], d["discrete"]):
            block["output_limit"], block["rate_limit"] = 50.0, 1000.0

    _edit_json(folder, claim)
    code, out = _verify(folder)
    assert code == 3 and f"{C} is not the file the writer gives this design" in out and f"{H} is not the file" in out


def test_a_deleted_file_listed_four_times_is_refused(folder):
    (folder / C).unlink()

    def four(d):
        entry = next(f for f in d["manifest"]["files"] if f["name"] == C)
        d["manifest"]["files"] = [f for f in d["manifest"]["files"] if f["name"] != C] + [entry] * 4

    _edit_json(folder, four)
    code, out = _verify(folder)
    assert (
        code == 3
        and f"{C} is listed 4 times in the manifest" in out
        and f"{C} is listed in controller.json but missing" in out
    )
    assert "export set          whole" not in out


@pytest.mark.parametrize("what", ["symlink to /dev/zero", "fifo", "folder", "too large"])
def test_a_member_that_is_no_regular_file_or_too_large_is_refused(folder, what):
    (folder / C).unlink()
    if what == "symlink to /dev/zero":
        os.symlink("/dev/zero", folder / C)
        said = "is a symbolic link"
    elif what == "fifo":
        os.mkfifo(folder / C)
        said = "is not a regular file"
    elif what == "folder":
        (folder / C).mkdir()
        said = "is not a regular file"
    else:
        with open(folder / C, "wb") as fh:  # sparse: the size is refused before a byte is read
            fh.truncate(MAX_MEMBER_BYTES + 1)
        said = f"is larger than {MAX_MEMBER_BYTES} bytes"
    code, out = _verify(folder)
    assert code == 3 and f"export set: {C} {said}" in out


CLAIMS = {
    "walls held up to 1e7": (
        lambda d: d["sampled"].update(
            stable_wall_range={"min": 100.0, "max": 1e7}, stable_walls=[{"min": 100.0, "max": 1e7}], unstable_walls=[]
        ),
        "claim sampled loop",
    ),
    "contact interval": (
        lambda d: d["contact"].__setitem__("unstable_walls", [{"scenario": 0, "min": 1e3, "max": 2e3}]),
        "claim contact",
    ),
    "stability": (lambda d: d["stability"][0].__setitem__("max_pole_real", -5.0), "claim stability"),
    "bound": (lambda d: d["bound"].__setitem__("peak", 0.5), "claim bound"),
    "objective": (lambda d: d["objective"].__setitem__("value", 1e-6), "claim objective"),
    "diagnosis": (lambda d: d.__setitem__("diagnosis", ["checked by hand"]), "claim diagnosis"),
    "status": (lambda d: d.__setitem__("status", "unverified"), "claim status"),
    "margin (3.55)": (lambda d: d["robustness"].__setitem__("max_ratio", 0.5), "claim robustness"),
    "nyquist": (
        lambda d: d.__setitem__("nyquist", [{"scenario": 0, "w": 10.0, "T": -2.0, "wall_stiffness": 0.5}]),
        "claim nyquist",
    ),
    "sampled margins": (lambda d: d["sampled"].__setitem__("holds_everywhere", True), "claim sampled loop"),
}


@pytest.mark.parametrize("name", sorted(CLAIMS))
def test_an_edited_claim_is_exit_3_naming_it(folder, name):
    change, said = CLAIMS[name]
    _edit_json(folder, change)
    code, out = _verify(folder)
    assert code == 3 and f"diagnosis: {said}" in out, out[-1500:]


def test_a_claim_edited_in_a_file_alone_is_found_too(folder, tmp_path):
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(folder / "controller.json", alone / "controller.json")
    _edit_json(alone, CLAIMS["walls held up to 1e7"][0])
    code, out = _verify(alone)
    assert code == 3 and "claim sampled loop" in out


def test_a_tampered_manifest_flag_is_found(folder):
    _edit_json(folder, lambda d: d["manifest"].__setitem__("forced", True))
    code, out = _verify(folder)
    assert code == 3 and "manifest.forced is True" in out


def test_plain_tustin_is_written_as_the_schema_reads_it(folder, tmp_path):
    out = tmp_path / "slow"
    code, _, err = run_cli("export", folder / "controller.json", "--sample-time", "0.1", "--out", out, "--force")
    assert code in (0, 3), err
    data = json.loads((out / "controller.json").read_text(encoding="utf-8"))
    assert (
        data["discrete"]["method"] == "tustin" and data["discrete"]["prewarp"] is None
    )  # 50 rad/s is above half the Nyquist frequency
    validate_controller(data)
    Controller.from_json(out / "controller.json")
    code, text = _verify(out)
    assert code in (0, 3) and "schema" not in text
    again, _, err = run_cli("export", out / "controller.json", "--out", tmp_path / "again", "--force")
    assert again in (0, 3), err


# ---- writing: one unit ----------------------------------------------------------------------------


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_a_folder_where_a_file_goes_stops_the_export_before_any_byte(folder, made):
    data = load_controller(made / "controller.json").data
    data["discrete"]["servo"]["kp"] = data["discrete"]["servo"]["kp"]  # the same set, written again
    (folder / YAML).unlink()
    (folder / YAML).mkdir()
    before = _snapshot(folder)
    code, _, err = run_cli("export", made / "controller.json", "--out", folder)
    assert code == 2 and "nothing was written" in err and err.count("\n") == 1
    assert _snapshot(folder) == before


def test_a_tampered_manifest_cannot_make_a_run_delete_a_users_file(folder):
    readme = folder / "README.md"
    readme.write_text("my notes\n", encoding="utf-8")
    mine = folder / "other_controller.c"
    mine.write_text(
        "int main(void) { return 0; }\n", encoding="utf-8"
    )  # named like a runtime file, written by the user

    def list_them(d):
        d["manifest"]["files"] += [
            {"name": p.name, "sha256": hashlib.sha256(p.read_bytes()).hexdigest()} for p in (readme, mine)
        ]

    _edit_json(folder, list_them)
    assert previous_set(folder) == [H, C, YAML]
    code, _, err = run_cli("run", SEED, "--out", folder, "--quiet")
    assert code == 0, err
    assert readme.read_text(encoding="utf-8") == "my notes\n" and mine.exists()


def test_an_earlier_runtime_file_is_removed_only_when_it_is_still_what_synth_wrote(folder, made):
    data = load_controller(made / "controller.json").data
    hpp = "seed_fig3_13_controller.hpp"
    write_exports(data, folder, formats=("json", "c", "cpp"))
    assert (folder / hpp).exists()
    write_exports(data, folder, formats=("json", "c"))
    assert not (folder / hpp).exists()  # its own file of the earlier set: removed
    write_exports(data, folder, formats=("json", "c", "cpp"))
    (folder / hpp).write_text((folder / hpp).read_text(encoding="utf-8") + "// my change\n", encoding="utf-8")
    report = write_exports(data, folder, formats=("json", "c"))
    assert (folder / hpp).exists() and hpp not in report.removed  # edited by the user since: kept
    assert check_export_set(folder / "controller.json") == [
        f"export set: {hpp} is not part of the set controller.json lists"
    ]


def test_the_report_belongs_to_the_set(folder, made):
    data = load_controller(made / "controller.json").data
    report = {
        "report.md": b"# synth report: seed\n\nStatus: ... checked here: 'verified'.\n",
        "report-step.png": b"\x89PNG\r\n\x1a\nfigure",
    }
    write_exports(data, folder, formats=("json", "c", "ros2"), extra=report)
    listed = [
        f["name"] for f in json.loads((folder / "controller.json").read_text(encoding="utf-8"))["manifest"]["files"]
    ]
    assert "report.md" in listed and "report-step.png" in listed
    assert check_export_set(folder / "controller.json") == []
    (folder / "report.md").write_bytes(b"# synth report: seed\n\nStatus: ... checked here: 'unverified'.\n")
    _rehash(folder, "report.md")
    assert any("report.md does not state the status" in p for p in check_export_set(folder / "controller.json"))
    write_exports(data, folder, formats=("json", "c", "ros2"), extra=report)
    unverified = dict(data, status="unverified", diagnosis=["sampled: made up for the test"])
    write_exports(unverified, folder, formats=("json",))  # a later run without --report
    assert not (folder / "report.md").exists() and not (folder / "report-step.png").exists()


def test_the_folder_lock_serialises_writers(folder, made):
    data = load_controller(made / "controller.json").data
    before = _snapshot(folder)
    done = []
    with folder_lock(folder):
        worker = threading.Thread(target=lambda: done.append(write_exports(data, folder, formats=("json", "c", "cpp"))))
        worker.start()
        time.sleep(0.5)
        assert not done and _snapshot(folder) == before  # waiting for the lock, nothing written
    worker.join(30)
    assert done and (folder / "seed_fig3_13_controller.hpp").exists()
    assert check_export_set(folder / "controller.json") == []


def test_concurrent_exports_into_one_folder_leave_one_whole_set(folder, made, tmp_path):
    slow = tmp_path / "slow.json"
    code, _, err = run_cli(
        "export", made / "controller.json", "--sample-time", "0.002", "--format", "json", "--out", tmp_path / "b"
    )
    assert code == 0, err
    shutil.copy(tmp_path / "b" / "controller.json", slow)
    script = (
        "import sys\nfrom synth.controller.file import load_controller\nfrom synth.export import write_exports\n"
        "d = load_controller(sys.argv[1]).data\n"
        "for _ in range(6):\n    write_exports(d, sys.argv[2], formats=('json', 'c', 'ros2'))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    procs = [
        subprocess.Popen([os.sys.executable, "-c", script, str(src), str(folder)], env=env)
        for src in (made / "controller.json", slow)
    ]
    assert all(p.wait(300) == 0 for p in procs)
    assert check_export_set(folder / "controller.json") == []


# ---- a target is one class ------------------------------------------------------------------------


class SosCsv(Target):
    """The sections of H(z) as CSV, one row per section: a target added by this test, in this file only."""

    name = "sos-csv"
    suffixes = ("_sos.csv",)
    marker = b"exported by synth for problem"

    def render(self, source, **options):
        self.check_options(options)
        data = content_of(source)
        rows = [f"# H(z) sections exported by synth for problem {data['problem']['name']}", "b0,b1,b2,a0,a1,a2"]
        rows += [",".join(repr(float(v)) for v in row) for row in data["discrete"]["force_path"]["sos"]]
        (name,) = self.file_names(data["problem"]["name"])
        return {name: ("\n".join(rows) + "\n").encode("utf-8")}


@pytest.fixture
def csv_target():
    register_target(SosCsv())
    yield TARGETS["sos-csv"]
    TARGETS.pop("sos-csv")


def test_a_target_added_in_one_file_is_written_listed_and_proven(folder, made, csv_target):
    code, out, err = run_cli("export", made / "controller.json", "--format", "json,c,sos-csv", "--out", folder)
    assert code == 0, err
    csv = folder / "seed_fig3_13_sos.csv"
    rows = csv.read_text(encoding="utf-8").splitlines()[2:]
    sos = load_controller(folder / "controller.json").data["discrete"]["force_path"]["sos"]
    assert [[float(v) for v in r.split(",")] for r in rows] == sos
    assert csv.name in [
        f["name"] for f in json.loads((folder / "controller.json").read_text(encoding="utf-8"))["manifest"]["files"]
    ]
    code, out = _verify(folder)
    assert code == 0, out
    csv.write_text(csv.read_text(encoding="utf-8").replace("1.0,", "2.0,", 1), encoding="utf-8")
    _rehash(folder, csv.name)
    code, out = _verify(folder)
    assert code == 3 and f"{csv.name} is not the file the writer gives this design" in out
    write_exports(load_controller(made / "controller.json").data, folder, formats=("json", "c"))
    assert (
        not csv.exists() or csv.read_bytes() != csv_target.render(load_controller(made / "controller.json"))[csv.name]
    )


def test_render_options_are_recorded_and_used_again(folder, made):
    data = load_controller(made / "controller.json").data
    write_exports(data, folder, formats=("json", "ros2"), axis="x")
    man = json.loads((folder / "controller.json").read_text(encoding="utf-8"))["manifest"]
    assert man["options"] == {"ros2": {"axis": "x"}}
    assert check_export_set(folder / "controller.json") == []
    with pytest.raises(DesignError, match="takes no option 'colour'"):
        write_exports(data, folder, formats=("json", "ros2"), options={"ros2": {"colour": "red"}})


# ---- runtime and headers --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def limited(made):
    data = load_controller(made / "controller.json").data
    return dict(data["discrete"], output_limit=50.0, rate_limit=1000.0)


def _limited_controller(made) -> Controller:
    data = load_controller(made / "controller.json").data
    data = dict(data, discrete=dict(data["discrete"], output_limit=50.0, rate_limit=1000.0))
    return Controller.from_dict(data)


@pytest.mark.parametrize("where", ["f_e", "x_rel", "v_rel", "x_set"])
@pytest.mark.parametrize("value", [10**400, -(10**400), "1.0", None, 1j, [1.0], True])
def test_a_huge_integer_or_non_number_raises_the_fault_flag(made, where, value):
    ctrl = _limited_controller(made)
    good = ctrl.step(-1.0, 0.0, 0.0, 0.0)
    args = {"f_e": -1.0, "x_rel": 0.0, "v_rel": 0.0, "x_set": 0.0, where: value}
    assert ctrl.step(**args) == good
    assert ctrl.fault & FAULT_INPUT


def test_a_huge_mass_is_refused_as_the_c_code_refuses_an_infinite_one():
    ctrl = Controller(
        [(1.0, 0.0, 0.0, 1.0, 0.0, 0.0)], 10.0, 1.0, sample_time=1e-3, nominal_mass=2.0, mass_range=(1.0, 3.0)
    )
    ctrl.step(-1.0, 0.0, 0.0, 0.0, mass=10**400)
    assert ctrl.mass_flag & MASS_INVALID and ctrl.mass == 2.0 and not ctrl.fault
    ctrl.step(-1.0, 0.0, 0.0, 0.0, mass="2.5")
    assert ctrl.mass == 2.0


def _rate_run(ctrl: Controller, inputs, reset_at: int) -> np.ndarray:
    out = []
    for k, (f, x, v, s) in enumerate(inputs):
        if k == reset_at:
            ctrl.reset()
        out.append(ctrl.step(f, x, v, s))
    return np.array(out)


def _fault_inputs() -> np.ndarray:
    n = 400
    rows = np.zeros((n, 4))
    rows[:, 0] = -40.0
    rows[:, 3] = 0.01
    rows[150, 0] = math.nan  # the fault: the command is held from here
    return rows


def test_after_reset_the_rate_limit_runs_from_the_last_command_sent(made):
    ctrl = _limited_controller(made)
    rows = _fault_inputs()
    out = _rate_run(ctrl, rows, 300)
    held = out[149]
    assert abs(held) > 5.0 and np.all(out[150:300] == held)
    step = ctrl.rate_limit * ctrl.sample_time
    assert abs(out[300] - held) <= step * (1 + 1e-12)


@pytest.mark.skipif(GCC is None, reason="gcc is not installed")
def test_the_c_code_resets_as_the_python_runtime(made, tmp_path):
    from test_c_code import _compile_and_run

    ctrl = _limited_controller(made)
    rows = _fault_inputs()
    got, _ = _compile_and_run(tmp_path, ctrl, "seed-fig3-13", rows, 300)
    want = _rate_run(_limited_controller(made), rows, 300)
    assert np.array_equal(got, want)


def test_forced_headers_say_not_verified_once_and_keep_the_sign_text(made, tmp_path):
    data = load_controller(made / "controller.json").data
    forced = dict(data, status="unverified", diagnosis=["sampled: unstable at 1e4 N/m"])
    write_exports(forced, tmp_path, formats=("json", "c", "cpp"), force=True)
    for name in (H, C, "seed_fig3_13_controller.hpp", "seed_fig3_13_controller.cpp"):
        text = (tmp_path / name).read_text(encoding="utf-8")
        assert "NOT VERIFIED: NOT VERIFIED" not in text and "NOT VERIFIED (unverified): sampled: unstable" in text
    header = (tmp_path / H).read_text(encoding="utf-8")
    assert "m s^2 X = F + f_e" in header and "s_2" not in header


@pytest.mark.skipif(GCC is None or GXX is None, reason="gcc and g++ are needed")
def test_the_c_header_included_from_cpp_links_with_the_c_object(made, tmp_path):
    data = load_controller(made / "controller.json").data
    write_exports(data, tmp_path, formats=("json", "c"))
    (tmp_path / "main.cpp").write_text(
        f'#include "{H}"\n#include <cstdio>\nint main() '
        f"{{\n    seed_fig3_13_controller c;\n    seed_fig3_13_controller_init(&c);\n"
        '    std::printf("%.17g\\n", seed_fig3_13_controller_step(&c, -1.0, 0.0, 0.0, 0.01));\n    return '
        "c.fault;\n}\n",
        encoding="utf-8",
    )
    obj = tmp_path / "ctrl.o"
    built = subprocess.run([GCC, "-std=c99", "-c", "-o", str(obj), str(tmp_path / C)], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    linked = subprocess.run(
        [GXX, "-std=c++17", "-o", str(tmp_path / "main"), str(tmp_path / "main.cpp"), str(obj)],
        capture_output=True,
        text=True,
    )
    assert linked.returncode == 0, linked.stderr
    ran = subprocess.run([str(tmp_path / "main")], capture_output=True, text=True)
    want = Controller.from_dict(data).step(-1.0, 0.0, 0.0, 0.01)
    assert ran.returncode == 0 and float(ran.stdout) == want


@pytest.mark.slow
def test_a_run_without_a_design_after_a_verified_report_run_leaves_no_report(tmp_path):
    from conftest import PROBLEMS

    out = tmp_path / "out"
    code, _, err = run_cli("run", SEED, "--out", out, "--report", "--quiet")
    assert code == 0, err
    listed = {f["name"] for f in json.loads((out / "controller.json").read_text(encoding="utf-8"))["manifest"]["files"]}
    assert {"report.html", "report.md"} <= listed
    code, text = _verify(out)
    assert code == 0 and "report files" in text
    code, _, err = run_cli("run", PROBLEMS / "ruled-out-light-mode.yaml", "--out", out, "--quiet")
    assert code == 3, err
    assert sorted(p.name for p in out.iterdir()) == ["controller.json"]
