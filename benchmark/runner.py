"""Run a benchmark suite: every (sequence, tracker) job tracked and scored, one tidy table.

``run_suite(suite, out)`` (``mhhi bench SUITE --out DIR``):

1. sequences: ``synth`` entries are synthesized into ``<sequences>/<name>`` (default
   ``OUT/sequences``; resumable, skipped when already complete with the same config);
   ``path`` entries are opened where they are;
2. jobs: one per (sequence, tracker), run on :func:`mhhi.executor.make_executor` (a local
   process pool by default, a Dask cluster with ``scheduler``). A job tracks into
   ``OUT/jobs/<sequence>/<tracker>/run`` and writes ``score.json`` there last; a job whose
   ``score.json`` exists for the same job spec is skipped on a rerun. A failing job is
   reported with its error in ``failures.csv`` and does not affect the others;
3. tables, assembled from every finished job's ``score.json`` (atomically written):
   ``results.csv`` (sequence, tracker, actor, metric, value, unit: one row per sequence,
   tracker, actor and metric), ``per_frame.csv``, ``per_marker.csv``, ``per_view.csv``, ``per_part.csv``
   (see :class:`mhhi.metrics.score.Score`), ``failures.csv`` (sequence, tracker, error) and
   ``suite.json`` (the suite as run).

The ``sequence`` and ``tracker`` columns hold the suite's labels (``SequenceEntry.name``,
``TrackerSpec.name``).

A job carries its tracker as the string the suite gives (a registered name, a plugin's name,
``module:Class`` or an absolute ``file.py:Class``), never a class, and each worker resolves it
again (:func:`mhhi.tracker.registry.tracker_entry`). The driver keeps the ground truth from a
tracker that does not declare ``uses_ground_truth`` and fails its job, with the reason in
``failures.csv``, when it reads ``seq.gt`` or opens a file under ``gt/``.
"""
from __future__ import annotations

import json
import os
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from mhhi.atomic import atomic_write_text, write_json_atomic

from .suite import SequenceEntry, Suite, TrackerSpec, load_suite

__all__ = ["run_suite", "BenchResult", "prepare_sequence", "run_job", "TABLES"]

TABLES = ("results", "per_frame", "per_marker", "per_view", "per_part")


@dataclass
class BenchResult:
    out: Path
    results: pd.DataFrame
    failures: list[tuple[str, str, str]] = field(default_factory=list)
    ran: int = 0
    skipped: int = 0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failures


def prepare_sequence(entry: SequenceEntry, seq_root: Path, *, workers=None, scheduler=None, progress=True) -> Path:
    """The folder of ``entry``'s sequence, synthesizing it first when needed."""
    if entry.path is not None:
        from mhhi.sequence import Sequence

        Sequence.open(entry.path)  # SequenceError naming the folder if it is not one
        return Path(entry.path)
    from mhhi.synth.pipeline import SynthConfig, synthesize

    cfg = SynthConfig.from_dict({"name": entry.name, **entry.synth})
    out = seq_root / entry.name
    if (out / "meta.json").is_file():
        try:
            from mhhi.sequence import Sequence

            seq = Sequence.open(out)
            gen = seq.meta.generator.config if seq.meta.generator else {}
            if _same_sequence(SynthConfig.from_dict({k: v for k, v in gen.items() if k != "motion"}), cfg):
                return out
        except ValueError:
            pass  # unfinished or different: synthesize resumes or refuses with a clear error
    synthesize(cfg, out, workers=workers, scheduler=scheduler, progress=progress)
    return out


def _same_sequence(a, b) -> bool:
    """Whether two synth configs make the same sequence: equal in every field, with ``name``
    compared as the sequence name it resolves to (``None`` means ``<interaction>-<preset>-s<seed>``),
    so a sequence made by ``mhhi synth`` without ``--name`` is reused by a suite entry of that name."""
    return a.sequence_name == b.sequence_name and {**a.to_dict(), "name": None} == {**b.to_dict(), "name": None}


def _as_json(params: dict) -> dict:
    """``params`` as it reads back from JSON (tuples as lists), so kept and new specs compare."""
    return json.loads(json.dumps(params, default=str))


def _job_spec(seq_name: str, seq_path: str, spec: TrackerSpec) -> dict:
    """What identifies a job's result: a rerun skips a job only when all of it is unchanged,
    including the sequence's meta.json (re-synthesizing a sequence gives it a new one) and the
    tracker's parameters with its defaults resolved (a changed default reruns the jobs that
    relied on it). Changes of the code itself are not seen: remove ``OUT/jobs`` after them."""
    import hashlib

    from mhhi.tracker.registry import tracker_entry

    meta_sha = hashlib.sha256((Path(seq_path) / "meta.json").read_bytes()).hexdigest()[:16]
    entry = tracker_entry(spec.tracker)
    resolved = _as_json({**entry.defaults, **spec.params})
    job = {"sequence": seq_name, "sequence_path": str(seq_path), "sequence_meta_sha256": meta_sha, "label": spec.name,
           "tracker": spec.tracker, "params": spec.params, "resolved_params": resolved, "frames": spec.frames}
    # a name a user's module registered with register(): workers import that module first (a
    # spawned or Dask worker has not run the code that registered it)
    module = entry.source.removeprefix("module ") if entry.source.startswith("module ") else None
    if module and ":" not in spec.tracker and module != "__main__":
        job["tracker_module"] = module
    return job


def run_job(job: dict) -> dict:
    """Track and score one job (module level, so process pools and Dask can run it).
    Returns {"score": path of score.json, "seconds": wall time}."""
    from mhhi.metrics.score import score_run
    from mhhi.run import Run, RunError
    from mhhi.sequence import Sequence
    from mhhi.tracker.driver import track_sequence

    t0 = time.perf_counter()
    if job.get("tracker_module"):
        import importlib

        from mhhi.tracker.interface import TrackerError

        try:
            importlib.import_module(job["tracker_module"])
        except Exception as e:  # noqa: BLE001 - this worker cannot see the user's module
            raise TrackerError(f"tracker {job['tracker']!r} is registered by module {job['tracker_module']!r}, which this "
                               f"worker cannot import ({type(e).__name__}: {e})") from None
    d = Path(job["dir"])
    d.mkdir(parents=True, exist_ok=True)
    from mhhi.atomic import remove_stale_temps

    remove_stale_temps(d)  # what a killed run of this job left (its folder has one writer: this job)
    seq = Sequence.open(job["sequence_path"])
    frames = range(min(job["frames"], seq.n_frames)) if job["frames"] else None
    try:
        run = Run.open(d / "run")
        want = list(frames) if frames is not None else list(range(seq.n_frames))
        # a tracker's run records all its parameters (mhhi.tracker.interface.Tracker.params)
        if run.meta.tracker != job["tracker"] or _as_json(run.meta.params) != job["resolved_params"] or run.frames != want:
            raise RunError("different job")
        from mhhi.fingerprint import sequence_fingerprint

        if run.meta.sequence_fingerprint and run.meta.sequence_fingerprint != sequence_fingerprint(seq):
            raise RunError("made on another version of the sequence")
    except RunError:
        run = track_sequence(seq, job["tracker"], d / "run", params=job["params"], frames=frames, overwrite=True, progress=False)
    score = score_run(seq, run)
    tables = score.to_dict()
    for k in ("summary", "per_frame", "per_marker", "per_view", "per_part"):
        for t in tables[k]:  # rows are named by the suite's labels
            t["tracker"], t["sequence"] = job["label"], job["sequence"]
    write_json_atomic(d / "score.json", {"job": {k: v for k, v in job.items() if k != "dir"}, **tables})
    return {"score": str(d / "score.json"), "seconds": time.perf_counter() - t0}


def _finished(job: dict) -> bool:
    p = Path(job["dir"]) / "score.json"
    if not p.is_file():
        return False
    try:
        old = json.loads(p.read_text(encoding="utf-8")).get("job")
    except (OSError, json.JSONDecodeError):
        return False
    return old == {k: v for k, v in job.items() if k != "dir"}


def _write_csv(path: Path, df: pd.DataFrame) -> None:
    atomic_write_text(path, df.to_csv(index=False, lineterminator="\n"))


def run_suite(suite: Suite | str | os.PathLike, out: str | os.PathLike, *, workers: int | None = None,
              scheduler: Any = None, sequences_dir: str | os.PathLike | None = None, progress: bool = True,
              release: str | os.PathLike | None = None) -> BenchResult:
    """Run ``suite`` into ``out`` (see the module docstring). Returns a :class:`BenchResult`;
    failed jobs are listed in it and in ``failures.csv``, never raised. A suite in a release
    folder (and ``release``, when given) must verify first (:func:`mhhi.benchmark.release.check_suite_release`:
    ReleaseError naming the changed, missing or extra file, before any job runs)."""
    from mhhi.executor import make_executor

    T0 = time.perf_counter()
    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    from .release import check_suite_release

    check_suite_release(suite, release, progress=progress)
    out = Path(out).absolute()  # workers on other machines or folders get absolute paths
    out.mkdir(parents=True, exist_ok=True)
    from mhhi.atomic import remove_stale_temps

    remove_stale_temps(out, recursive=False)  # the tables' leftovers of a killed bench (a job cleans its own folder)
    seq_root = Path(sequences_dir).absolute() if sequences_dir else out / "sequences"
    seq_root.mkdir(parents=True, exist_ok=True)
    failures: list[tuple[str, str, str]] = []
    jobs: list[dict] = []
    for entry in suite.sequences:
        try:
            path = prepare_sequence(entry, seq_root, workers=workers, scheduler=scheduler, progress=progress)
        except Exception as e:  # a broken sequence fails its jobs, not the suite
            for spec in [t for t in suite.trackers if t.runs_on(entry.name)]:
                failures.append((entry.name, spec.name, f"sequence: {type(e).__name__}: {e}"))
            continue
        for spec in suite.trackers:
            if not spec.runs_on(entry.name):
                continue
            job = _job_spec(entry.name, str(path), spec)
            job["dir"] = str(out / "jobs" / entry.name / spec.name)
            jobs.append(job)
    todo = [j for j in jobs if not _finished(j)]
    skipped = len(jobs) - len(todo)
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="job", desc=f"bench {suite.name}")
    ex = make_executor(1 if len(todo) <= 1 and scheduler is None else workers, scheduler)
    try:
        for job, res in ex.map(run_job, todo):
            if isinstance(res, BaseException):
                tb = getattr(res, "__traceback__", None)
                where = traceback.extract_tb(tb)[-1] if tb else None
                msg = f"{type(res).__name__}: {res}" + (f" ({where.filename}:{where.lineno})" if where else "")
                failures.append((job["sequence"], job["label"], msg))
            if bar is not None:
                bar.update(1)
    finally:
        ex.close()
        if bar is not None:
            bar.close()
    tables = {k: [] for k in TABLES}
    for job in jobs:
        p = Path(job["dir"]) / "score.json"
        if not _finished(job):
            continue
        d = json.loads(p.read_text(encoding="utf-8"))
        tables["results"] += d["summary"]
        for k in TABLES[1:]:
            tables[k] += d.get(k, [])  # score.json of an older version may lack a table
    from mhhi.metrics.score import TABLE_COLUMNS

    cols = {k: TABLE_COLUMNS["summary" if k == "results" else k] for k in TABLES}
    frames = {k: pd.DataFrame(tables[k], columns=cols[k]) for k in TABLES}
    for k, df in frames.items():
        _write_csv(out / f"{k}.csv", df)
    _write_csv(out / "failures.csv", pd.DataFrame(failures, columns=["sequence", "tracker", "error"]))
    write_json_atomic(out / "suite.json", suite.to_dict())
    return BenchResult(out, frames["results"], failures, len(todo) - sum(1 for f in failures if not f[2].startswith("sequence:")),
                       skipped, time.perf_counter() - T0)
