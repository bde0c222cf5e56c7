"""tools/snapshot_outputs.py, the before/after evidence of a refactor: it runs the named commands,
keeps stdout, stderr, the exit code and the files written, with the checkout's path normalised, and
two runs of the same code give identical folders (so `diff -r` shows only real changes)."""

import filecmp
import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "tools" / "snapshot_outputs.py"
RUNS = ["curve_elbow_abs", "validate_elbow_abs"]  # a converged curve and a bad-input error, both quick


def load_script():
    spec = importlib.util.spec_from_file_location("snapshot_outputs", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_two_snapshots_of_the_same_code_are_identical(tmp_path):
    script = load_script()
    assert {"curve_elbow_tpu_printable", "export_elbow_abs", "wrist_transmission_wrist"} <= {
        name for name, _, _ in script.commands()}
    script.snapshot(tmp_path / "a", RUNS)
    script.snapshot(tmp_path / "b", RUNS)
    curve = tmp_path / "a" / "curve_elbow_abs"
    assert (curve / "exit_code.txt").read_text() == "0\n"
    assert json.loads((curve / "curve.json").read_text())["study"] == "elbow_abs"
    assert (curve / "curve.csv").read_text().startswith("angle_rad,")
    refused = tmp_path / "a" / "validate_elbow_abs"
    assert (refused / "exit_code.txt").read_text() == "2\n"
    assert (refused / "stderr.txt").read_text() == (
        "error: <repo>/studies/elbow_abs.toml: no [requirements] table to validate against\n")
    comparison = filecmp.dircmp(tmp_path / "a", tmp_path / "b")
    assert sorted(comparison.common_dirs) == sorted(RUNS)
    for run in RUNS:
        files = filecmp.dircmp(tmp_path / "a" / run, tmp_path / "b" / run)
        assert not files.left_only and not files.right_only
        _, mismatch, errors = filecmp.cmpfiles(tmp_path / "a" / run, tmp_path / "b" / run, files.common_files,
                                               shallow=False)
        assert mismatch == [] and errors == []
