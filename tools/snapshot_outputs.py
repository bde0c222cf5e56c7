"""Run the daily commands on the bundled studies and keep what they produce, to compare two versions.

    python tools/snapshot_outputs.py OUTDIR
    diff -r BEFORE AFTER        # empty when the two versions give the same outputs

One folder per command and study in OUTDIR: stdout, stderr, the exit code and every file the command
wrote (JSON, CSV, STL). The commands run with OUTDIR/<name> as working directory and the study by its
absolute path; the repository root in stdout/stderr is written as <repo> so two checkouts compare equal.
Exudyn's own solution file (solution/coordinatesSolution.txt, stamped with the start time) is dropped, and
the commands write no progress lines (CTEDESIGN_PROGRESS_INTERVAL_S=off).
"""

import os
import pathlib
import shutil
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parent.parent
ELBOW_STUDIES = ("elbow_abs", "elbow_tpu", "elbow_tpu_printable")
WRIST_STUDY = "wrist"


def commands() -> list[tuple[str, str, list[str]]]:
    """(name, study, arguments after `ctedesign`) of every run; STUDY stands for the study's path."""
    runs = []
    for name in ELBOW_STUDIES:
        runs += [
            (f"curve_{name}", name, ["curve", "STUDY", "--step", "5deg", "--json", "curve.json", "--csv", "curve.csv"]),
            (f"fit_{name}", name, ["fit", "STUDY", "--json", "fit.json"]),
            (f"validate_{name}", name, ["validate", "STUDY", "--json", "validate.json"]),
            (f"export_{name}", name, ["export", "STUDY", "--stl", "part.stl", "--force"]),
        ]
    runs += [
        (f"validate_{WRIST_STUDY}", WRIST_STUDY, ["validate", "STUDY", "--json", "validate.json"]),
        (f"wrist_transmission_{WRIST_STUDY}", WRIST_STUDY,
         ["wrist", "transmission", "STUDY", "--step", "0.15rad", "--exudyn", "--json", "transmission.json"]),
    ]
    return runs


def snapshot(out_dir: pathlib.Path, only: list[str] | None = None) -> None:
    """Run every command (or those named in ``only``) into ``out_dir``."""
    launcher = "import sys; sys.argv[0] = 'ctedesign'; from ctedesign.cli import main; main()"
    for name, study_name, arguments in commands():
        if only and name not in only:
            continue
        study = REPO / "studies" / f"{study_name}.toml"
        run_dir = out_dir / name
        run_dir.mkdir(parents=True, exist_ok=True)
        argv = [str(study) if argument == "STUDY" else argument for argument in arguments]
        # this checkout's package, not an installed one; no progress lines (when they come is the machine's)
        env = {**os.environ, "PYTHONPATH": str(REPO), "CTEDESIGN_PROGRESS_INTERVAL_S": "off"}
        done = subprocess.run([sys.executable, "-c", launcher, *argv], cwd=run_dir, env=env,
                              capture_output=True, text=True)
        for stream, text in (("stdout.txt", done.stdout), ("stderr.txt", done.stderr)):
            (run_dir / stream).write_text(text.replace(str(REPO), "<repo>"))
        (run_dir / "exit_code.txt").write_text(f"{done.returncode}\n")
        shutil.rmtree(run_dir / "solution", ignore_errors=True)


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit("usage: python tools/snapshot_outputs.py OUTDIR [RUN ...]")
    snapshot(pathlib.Path(sys.argv[1]), sys.argv[2:] or None)


if __name__ == "__main__":
    main()
