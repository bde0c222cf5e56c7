"""Run every command whose output the documentation shows and write what it printed into docs/examples/.

    python tools/docs_examples.py            # the quick examples (seconds each)
    python tools/docs_examples.py --slow     # and the slow ones (the tutorial's optimisation: minutes)
    python tools/docs_examples.py --only curve_abs validate_tpu
    python tools/docs_examples.py --check    # compare instead of writing; exit 1 naming what changed

Each example is one file docs/examples/NAME.txt: the shell line(s) as typed (`$ ctedesign ...`),
then what the commands wrote to stdout and stderr, in order, with the exit code when it is not 0.
The pages include them with pymdownx.snippets (``--8<-- "NAME.txt"``; one command of several as
``--8<-- "NAME.txt:stepN"``), so the documentation shows what the shipped studies give today. The commands run on the shipped studies (``studies/`` linked into
a scratch folder, which is their working directory), with no progress lines
(CTEDESIGN_PROGRESS_INTERVAL_S=off); the repository path is written as ``<repo>`` and timings, which
the machine decides, as ``<time>`` (see :data:`TIMINGS`). tests/test_docs_examples.py regenerates them
and compares byte for byte (the slow ones in the slow suite).
"""

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
EXAMPLES_DIR = REPO / "docs" / "examples"
FIGURES_DIR = REPO / "docs" / "figures"
LAUNCHER = "import sys; sys.argv[0] = 'ctedesign'; from ctedesign.cli import main; main()"

#: what the machine's speed decides, masked in every example
TIMINGS = (
    (re.compile(r"\b\d+(?:\.\d+)? s of CPU\b"), "<time> s of CPU"),
    (re.compile(r"\bat \d+(?:\.\d+)? points/s\b"), "at <rate> points/s"),
    (re.compile(r"; \d+(?:\.\d+)? s$", re.M), "; <time> s"),  # the workspace header's wall time
    (re.compile(r"\b\d+(?:\.\d+)? s (elapsed|wall)\b"), r"<time> s \1"),
)


@dataclass(frozen=True)
class Example:
    """One shown example: ``commands`` are argument lists after ``ctedesign`` run in one scratch
    folder in order (a later one may read what an earlier one wrote)."""

    name: str
    commands: tuple[tuple[str, ...], ...]
    slow: bool = False
    head: int | None = None  # keep only the first lines of the output (a long table)
    figures: tuple[str, ...] = field(default=())  # files written into docs/figures/


def _split(*lines: str) -> tuple[tuple[str, ...], ...]:
    return tuple(tuple(shlex.split(line)) for line in lines)


EXAMPLES = (
    # the main job and the reference springs
    Example("validate_printable", _split("validate studies/elbow_tpu_printable.toml"), slow=True),
    Example("curve_printable", _split("curve studies/elbow_tpu_printable.toml --step 5deg "
                                      "--plot curve_printable.png"), slow=True, figures=("curve_printable.png",)),
    Example("curve_abs", _split("curve studies/elbow_abs.toml --step 5deg")),
    Example("fit_tpu", _split("fit studies/elbow_tpu.toml")),
    Example("validate_tpu", _split("validate studies/elbow_tpu.toml")),
    Example("validate_wrist", _split("validate studies/wrist.toml")),
    Example("export_abs", _split("export studies/elbow_abs.toml --stl abs.stl --3mf abs.3mf --outline abs.dxf")),
    Example("export_tpu_refused", _split("export studies/elbow_tpu.toml --stl tpu.stl")),
    Example("materials", _split("materials")),
    Example("errors", _split("curve studies/elbow_abs.toml --material wood",
                             "curve studies/elbow_abs.toml --elements 100000",
                             "curve /dev/zero",
                             "export studies/elbow_abs.toml --stl a.stl --3mf a.stl",
                             "wrist stiffness studies/wrist.toml --preload 0.65rad")),
    # calibrating from rig data
    Example("calibrate_static", _split("calibrate studies/elbow_tpu.toml --measured studies/rig_tpu_static.csv")),
    Example("calibrate_loop", _split("calibrate studies/elbow_tpu.toml --measured studies/rig_tpu_loop.csv"),
            slow=True),
    Example("validate_measured", _split("validate studies/elbow_tpu.toml --measured studies/rig_tpu_static.csv")),
    # the wrist
    Example("wrist_transmission", _split("wrist transmission studies/wrist.toml --step 0.15rad --exudyn")),
    Example("wrist_ik", _split("wrist ik studies/wrist.toml --posture 20deg -10deg --preload 0.3rad",
                               "wrist fk studies/wrist.toml --q1 150deg 160deg",
                               "wrist ik studies/wrist.toml --posture 0 50deg")),
    Example("wrist_stiffness", _split("wrist stiffness studies/wrist.toml --posture 20deg 0deg --preload 0rad "
                                      "--preload 0.15rad --preload 0.3rad --preload 0.45rad")),
    Example("control_wrist_quick", _split("control wrist studies/wrist.toml --quick")),
    Example("control_wrist", _split("control wrist studies/wrist.toml"), slow=True),
    Example("control_wrist_circle", _split("control wrist studies/wrist.toml --radius 40deg --center 0 40deg"),
            slow=True),
    Example("optimize_wrist", _split("optimize studies/optimize_wrist.toml"), slow=True),
    # sweeps
    Example("sweep_small", _split("sweep studies/sweep_small.toml --out sweep_small --jobs 1",
                                  "sweep-report sweep_small --top 5"), slow=True),
    # the tutorial: a new spring from its requirement to the printed, validated part
    Example("tutorial_optimize", _split("optimize studies/design_tpu.toml --out my_spring.toml",
                                        "curve my_spring.toml --check",
                                        "verify my_spring.toml",
                                        "export my_spring.toml --stl my_spring.stl --3mf my_spring.3mf"),
            slow=True),
    # the continuum check
    Example("verify_abs", _split("verify studies/elbow_abs.toml"), slow=True),
    Example("verify_printable", _split("verify studies/elbow_tpu_printable.toml --mesh-size 0.875 --no-refine "
                                       "--angles=-15deg,-7.5deg,7.5deg,15deg"), slow=True),
    Example("validate_printable_verify", _split("validate studies/elbow_tpu_printable.toml --verify"), slow=True),
    # more of calibrate, optimize, the wrist and the report
    Example("calibrate_E_and_H", _split("calibrate studies/elbow_tpu.toml --measured studies/rig_tpu_static.csv "
                                        "--parameters E_MPa,thickness_mm"), slow=True),
    Example("calibrate_joint_range", _split("calibrate studies/elbow_tpu.toml --joint-range 2417,15830"), slow=True),
    Example("optimize_thickness_tpu", _split("optimize studies/optimize_thickness_tpu.toml"), slow=True),
    Example("wrist_workspace", _split("wrist workspace studies/wrist.toml --step 10deg --preload 0 --preload 0.3rad "
                                      "--preload 0.5rad"), slow=True),
    Example("report_quick", _split("report studies/elbow_tpu.toml --out report_tpu --quick",
                                   "report studies/wrist.toml --out report_wrist --quick"), slow=True),
    # the elbow controllers
    Example("control_elbow_tpu", _split("control elbow studies/elbow_tpu.toml"), slow=True),
    Example("hysteresis_tpu", _split("hysteresis studies/elbow_tpu.toml")),
)


def mask(text: str, scratch: Path) -> str:
    """The scratch folder and the repository written as they read in the docs; timings masked."""
    text = text.replace(f"{scratch}/", "").replace(str(scratch), ".").replace(str(REPO), "<repo>")
    for pattern, replacement in TIMINGS:
        text = pattern.sub(replacement, text)
    return text


def run(example: Example) -> str:
    """The example's text: each command line and what it printed (stdout and stderr as they came)."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "CTEDESIGN_PROGRESS_INTERVAL_S": "off",
           "MPLBACKEND": "Agg"}
    parts = []
    with tempfile.TemporaryDirectory(prefix="ctedesign-docs-") as folder:
        scratch = Path(folder).resolve()
        (scratch / "studies").symlink_to(REPO / "studies")
        several = len(example.commands) > 1
        for number, arguments in enumerate(example.commands, start=1):
            done = subprocess.run([sys.executable, "-c", LAUNCHER, *arguments], cwd=scratch, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            output = mask(done.stdout, scratch)
            if example.head is not None:
                output = "".join(output.splitlines(keepends=True)[: example.head]) + "...\n"
            if several:  # a page may include one command of them: "NAME.txt:stepN"
                parts.append(f"--8<-- [start:step{number}]\n")
            parts.append(f"$ ctedesign {shlex.join(arguments)}\n{output}")
            if done.returncode:
                parts.append(f"(exit code {done.returncode})\n")
            if several:
                parts.append(f"--8<-- [end:step{number}]\n")
        for figure in example.figures:
            FIGURES_DIR.mkdir(parents=True, exist_ok=True)
            (FIGURES_DIR / figure).write_bytes((scratch / figure).read_bytes())
    return "".join(parts)


def selected(slow: bool, only: list[str] | None) -> list[Example]:
    if only:
        unknown = sorted(set(only) - {e.name for e in EXAMPLES})
        if unknown:
            raise SystemExit(f"unknown example(s): {', '.join(unknown)}")
        return [e for e in EXAMPLES if e.name in only]
    return [e for e in EXAMPLES if slow or not e.slow]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slow", action="store_true", help="also the slow examples")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="only these examples")
    parser.add_argument("--check", action="store_true", help="compare with docs/examples; exit 1 on a difference")
    args = parser.parse_args(argv)
    changed = []
    for example in selected(args.slow, args.only):
        text = run(example)
        path = EXAMPLES_DIR / f"{example.name}.txt"
        if args.check:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                changed.append(example.name)
                print(f"changed: {path.relative_to(REPO)} (run python tools/docs_examples.py --only "
                      f"{example.name})", file=sys.stderr)
        else:
            EXAMPLES_DIR.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path.relative_to(REPO)}")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
