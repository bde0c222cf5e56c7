"""The evaluation history of an optimisation as it runs, so that an interrupted run can resume.

A journal is a JSON-lines file: a header naming the study and settings it belongs to (a
fingerprint), then one line per new evaluation (the scaled point, the Evaluation and, after a
problem's model was fitted again, its round), flushed as it
is written. A run killed mid-line leaves at most one incomplete last line, which is ignored on
resume. :func:`ctedesign.optimize.core.optimize_study` takes the journal's entries as its
``replay``: the resumed search answers those points from the file and follows the path of the
uninterrupted run (the search is deterministic given its evaluations), evaluating only what is new.
"""

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from ..errors import StudyError
from .core import Evaluation, replay_key

JOURNAL_FORMAT = "ctedesign-optimize-history-1"


def study_fingerprint(study) -> str:
    """A digest of everything an optimisation's evaluations depend on (design or envelope, material,
    analysis, export, requirements and the [optimize] settings)."""
    parts = [getattr(study, name, None) for name in ("cte", "requirement_envelope", "material", "analysis", "export",
                                                      "requirements", "optimize", "transmission", "frame")]
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def evaluation_from_dict(data: dict) -> Evaluation:
    """The Evaluation of :meth:`Evaluation.to_dict` (a missing objective is an infinite one)."""
    objective = data["objective"]
    return Evaluation(values=dict(data["values"]), objective=math.inf if objective is None else float(objective),
                      constraints=dict(data["constraints"]), metrics=dict(data["metrics"]), error=data["error"])


class EvaluationJournal:
    """Appends each new evaluation to ``path`` (call it as ``journal(z, evaluation)``); with
    ``resume`` the entries already there, of the same ``fingerprint``, are its :attr:`replay`."""

    def __init__(self, path: str | Path, fingerprint: str, resume: bool = False):
        self.path = Path(path)
        self.fingerprint = fingerprint
        self.replay: dict[tuple, Evaluation] = {}
        self._handle = None
        self._kept_chars = None  # on resume: the length of the file's undamaged part
        if resume:
            self._read()

    def _read(self):
        try:
            lines = self.path.read_text(encoding="utf-8").splitlines()
        except FileNotFoundError:
            raise StudyError(f"optimize --resume: no evaluation history {self.path} (it is left by an "
                             "interrupted run with the same --out; run without --resume)") from None
        except (OSError, UnicodeDecodeError) as error:
            raise StudyError(f"optimize --resume: cannot read the evaluation history {self.path} ({error})") from None
        try:
            header = json.loads(lines[0]) if lines else {}
        except json.JSONDecodeError:
            header = {}
        if header.get("format") != JOURNAL_FORMAT:
            raise StudyError(f"optimize --resume: {self.path} is not an evaluation history of ctedesign optimize")
        if header.get("fingerprint") != self.fingerprint:
            raise StudyError(f"optimize --resume: the evaluation history {self.path} belongs to another study or "
                             "other [optimize] settings (method, seed, iterations); run without --resume")
        kept = len(lines[0]) + 1
        for number, line in enumerate(lines[1:], start=2):
            try:
                entry = json.loads(line)
                self.replay[replay_key(entry["z"], entry.get("round", 0))] = evaluation_from_dict(entry["evaluation"])
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                if number == len(lines):  # the line a killed run was writing
                    break
                raise StudyError(f"optimize --resume: {self.path} line {number} is damaged; run without --resume")
            kept += len(line) + 1
        self._kept_chars = kept

    def __call__(self, z, evaluation: Evaluation, model_round: int = 0):
        if self._handle is None:
            self._open()
        entry = {"z": [float(v) for v in np.asarray(z, dtype=float)], "evaluation": evaluation.to_dict()}
        if model_round:
            entry["round"] = model_round
        self._handle.write(json.dumps(entry) + "\n")
        self._handle.flush()

    def _open(self):
        """Start the file (a new run) or append to it (a resumed one), a damaged last line cut off."""
        if self._kept_chars is not None:  # the lines are ASCII (json.dumps): characters are bytes
            with open(self.path, "rb+") as handle:
                handle.truncate(self._kept_chars)
            self._handle = open(self.path, "a", encoding="utf-8")
            return
        self._handle = open(self.path, "w", encoding="utf-8")
        self._handle.write(json.dumps({"format": JOURNAL_FORMAT, "fingerprint": self.fingerprint}) + "\n")
        self._handle.flush()

    def close(self, remove: bool = False):
        """Close the file; ``remove`` deletes it (the run completed: nothing to resume)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None
        if remove:
            self.path.unlink(missing_ok=True)


def journal_path(out_path: str | Path) -> Path:
    """Where ``optimize --out PATH.toml`` keeps its evaluation history: PATH.history.jsonl."""
    out = Path(out_path)
    return out.with_name(out.stem + ".history.jsonl") if out.suffix else out.with_name(out.name + ".history.jsonl")

