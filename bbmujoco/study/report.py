"""``bbmujoco reproduce``: run every experiment on both models, write the report (MD, HTML)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from pathlib import Path

from bbmujoco.analysis import benchmark
from bbmujoco.analysis.benchmark.results import json_number
from bbmujoco.analysis.catalog import BUILT_IN
from bbmujoco.errors import OutputPathError
from bbmujoco.files import atomic_folder, probe_folder
from bbmujoco.machine.params import BallBeamParams, load_params
from bbmujoco.markdown import table
from bbmujoco.progress import progress_bar
from bbmujoco.study import bb01_lab
from bbmujoco.study.definitions import Experiment, Outcome
from bbmujoco.study.experiments import EXPERIMENTS, by_id
from bbmujoco.study.html_report import to_html
from bbmujoco.workers import in_order

MODELS = ("ode", "mujoco")


def _fmt(value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if 1e3 <= abs(value) < 1e7:
        return f"{value:.0f}"  # rpm and friends: whole numbers, not 1.188e+04
    return f"{value:.4g}"


def _section(
    exp: Experiment,
    results: dict[str, dict[str, Outcome]],
    figures: list[Path],
    video: Path | None,
) -> list[str]:
    outcomes = results[exp.id]
    heading = f"## {exp.id}: {exp.title} (report Fig. {exp.published_figure})"
    lines = [heading, "", exp.description, ""]
    rows = [
        [q.label, q.published, *(_fmt(outcomes[m].values.get(q.key, math.nan)) for m in MODELS)]
        for q in exp.quantities
    ]
    lines.append(table(["quantity", "published", "analytic", "MuJoCo"], rows))
    data = [f"`data/{exp.id}_{m}_{name}.npz`" for m in MODELS for name in outcomes[m].runs]
    lines.append("")
    if exp.notes is not None:
        lines += exp.notes(results)
    lines += [f"![{exp.id}](figures/{path.name})" for path in figures]
    if video is not None:
        labels = [label for label, _ in exp.video_runs(outcomes["mujoco"]) if label]
        what = f"runs, {' against '.join(labels)}" if labels else "run"
        lines += ["", f"Video of the MuJoCo {what}: [videos/{video.name}](videos/{video.name})"]
    if data:
        lines += ["", "Runs: " + ", ".join(data)]
    return lines + [""]


#: Scored beside the built-ins: the classical PD cascade of ``examples/`` (a user's class).
PD_CASCADE = "bbmujoco.examples.pd_cascade:PdCascade"
#: Per rig, the cascade scored beside the built-ins and how the report names it: the
#: example's on the report's rig, Quanser's lab cascade (E18's) on the BB01.
CASCADES = {
    "report": (PD_CASCADE, "the classical PD cascade of `examples/pd_cascade.py`"),
    "bb01": (bb01_lab.CASCADE, "Quanser's lab cascade of E18 (`bbmujoco/study/bb01_lab.py`)"),
}
#: Why a study of another rig skips the experiments written for the report's.
SKIPPED_REASON = (
    "written for the course report's rig: their ball positions are in metres of its 1 m "
    "beam and their tables hold its published numbers"
)


def _benchmark_section(board: benchmark.Scoreboard, p: BallBeamParams, rig: str) -> list[str]:
    """The tracking benchmark: ``bbmujoco score --detail`` on the built-ins and the cascade."""
    lines = [
        "## The tracking benchmark",
        "",
        f"`bbmujoco score` on every built-in controller and on {CASCADES[rig][1]} (a user's "
        "class, by `module:Class`, each case in a process of its own but without the "
        "wall-time limits, so that the study's numbers do not depend on the machine's load), "
        f"on MuJoCo under the {p.rated_voltage:g} V "
        f"limit (cases: {', '.join(board.cases)}); docs/tracking.md describes the suite and "
        "metrics. Ts / bound is a step's settling time over its time-optimal bound; the "
        "worst overshoot and steady-state error are over the steps and the square wave.",
        "",
        benchmark.summary_table(board),
        "",
    ]
    for title, text in benchmark.detail_tables(board):
        lines += [f"### The benchmark's {title}", "", text, ""]
    return lines


def _progress(done: int, total: int, label: str) -> None:
    progress_bar(done / total, f"{done}/{total} {label}")


#: What a study folder holds; only such a folder (or an empty one) is replaced.
STUDY_LAYOUT = {"report.md", "report.html", "report.png", "data", "figures", "videos"}

#: The benchmark cases of a quick study (a full one runs the whole suite).
QUICK_CASES = ("step-0.2-0.8", "square")

#: The file in ``data/`` that holds every number the study measured (:func:`values_json`).
VALUES = "values.json"

#: Video settings of the full study and of a quick one: (fps, (width, height)).
VIDEO = {False: (30.0, (1280, 720)), True: (15.0, (640, 360))}


def _check_output(out: Path) -> Path:
    """Create the output's parent if needed; refuse a path that cannot become the folder."""
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(
            f"output folder {str(out)!r} cannot be created: {exc.strerror}"
        ) from None
    try:
        probe_folder(parent)
    except OutputPathError as exc:
        raise OutputPathError(
            f"output folder {str(out)!r} cannot be created in {str(parent)!r}: {exc}"
        ) from None
    if out.exists() and not out.is_dir():
        raise OutputPathError(f"output path {str(out)!r} exists and is not a folder")
    here = Path.cwd().resolve()
    if out.resolve() in (here, *here.parents):
        raise OutputPathError(f"output folder {str(out)!r} is the working folder or above it")
    if out.is_dir() and not {e.name for e in out.iterdir()} <= STUDY_LAYOUT:
        raise OutputPathError(
            f"output folder {str(out)!r} holds more than an earlier study "
            f"({', '.join(sorted(STUDY_LAYOUT))}); give a new folder or an earlier study's, "
            "which is replaced"
        )
    return parent


def study_plan(
    p: BallBeamParams, rig: str
) -> tuple[list[tuple[Experiment, BallBeamParams]], list[Experiment]]:
    """The experiments a study of rig ``rig`` on machine ``p`` runs and those it skips.

    Those it runs come with the machine each runs on.
    An experiment written for ``rig`` runs on ``p``; one written for the report's rig is
    skipped by a study of another (:data:`SKIPPED_REASON`); one written for another rig
    runs on that rig's preset (E18, the BB01 lab, in the report's study).
    """
    runs, skipped = [], []
    for exp in EXPERIMENTS:
        if exp.rig == rig:
            runs.append((exp, p))
        elif exp.rig == "report":
            skipped.append(exp)
        else:
            runs.append((exp, load_params(rig=exp.rig)))
    return runs, skipped


def _measure(p: BallBeamParams, exp_id: str, model: str, quick: bool) -> Outcome:
    """One experiment on one model (in a worker process: looked up by id, not pickled)."""
    return by_id(exp_id).measure(p, model, quick)


def measure_all(
    p: BallBeamParams | dict[str, BallBeamParams],
    steps: list[tuple[str, str]],
    quick: bool,
    jobs: int,
    on_done: Callable[[str, str, Outcome], None],
    scheduler: str | None = None,
) -> None:
    """Measure each ``(experiment id, model)`` of ``steps``, ``jobs`` processes at a time.

    With ``scheduler`` (``tcp://HOST:PORT``) they run on that Dask scheduler's workers
    instead (:func:`~bbmujoco.workers.in_order`).

    ``p`` is the machine of every experiment, or a machine per experiment id.

    ``on_done(exp_id, model, outcome)`` is called in this process as each one is collected,
    in the order of ``steps`` (:func:`~bbmujoco.workers.in_order`). The measurements are
    independent and seeded, so the numbers do not depend on ``jobs``.
    """
    machines = p if isinstance(p, dict) else {exp_id: p for exp_id, _ in steps}
    tasks = [(machines[exp_id], exp_id, model, quick) for exp_id, model in steps]
    results = in_order(_measure, tasks, jobs, "the study", scheduler)
    for (exp_id, model), outcome in zip(steps, results, strict=True):
        on_done(exp_id, model, outcome)


def reproduce(
    p: BallBeamParams,
    out: Path,
    quick: bool = False,
    jobs: int = 0,
    rig: str = "report",
    scheduler: str | None = None,
) -> dict[str, dict[str, Outcome]]:
    """Run the study into ``out``: ``report.md``, ``report.html``, ``figures/``, ``videos/``.

    ``p`` is the machine of rig ``rig`` (a preset or one made from it); the experiments
    are those :func:`study_plan` picks for it. Every experiment runs on both models,
    ``jobs`` measurements at a time in worker processes (0: one per core), or on the workers
    of the Dask scheduler at ``scheduler``, the benchmark too; each writes its
    figures, and those where motion matters a video of the MuJoCo run (or runs, compared);
    ``data/`` holds every run, and :data:`VALUES` every number measured. The study is
    built in a temporary folder beside ``out`` and moved into place at the end, so an
    interrupted or failed study leaves no half-written report; an earlier study in ``out``
    is replaced, other content refused. Rendering is checked first: without OpenGL it stops
    at once.
    """
    from bbmujoco.rendering.replay import animate_runs, check_opengl

    _check_output(out)
    check_opengl(p)  # fail early, before minutes of simulation, if there is no usable OpenGL
    fps, size = VIDEO[quick]
    with atomic_folder(out) as work:
        for sub in ("data", "figures", "videos"):
            (work / sub).mkdir()
        results: dict[str, dict[str, Outcome]] = {}
        figures: dict[str, list[Path]] = {}
        videos: dict[str, Path] = {}
        planned, skipped = study_plan(p, rig)
        machines = {exp.id: machine for exp, machine in planned}
        ran = [exp for exp, _ in planned]
        videos_total = sum(1 for e in ran if e.has_video)
        total = len(ran) * (len(MODELS) + 1) + videos_total + 1
        done = 0

        def save(exp_id: str, model: str, outcome: Outcome) -> None:
            nonlocal done
            for name, run in outcome.runs.items():
                run.save(work / "data" / f"{exp_id}_{model}_{name}.npz")
            results.setdefault(exp_id, {})[model] = outcome
            done += 1
            _progress(done, total, f"{exp_id} {model}")

        _progress(done, total, "measuring")
        steps = [(e.id, m) for e in reversed(ran) for m in MODELS]  # long ones first
        measure_all(machines, steps, quick, jobs or os.cpu_count() or 1, save, scheduler)
        (work / "data" / VALUES).write_text(values_json(results))
        for exp in ran:
            _progress(done, total, f"{exp.id} figures")
            figures[exp.id] = exp.figures(results[exp.id], work / "figures", exp.id)
            done += 1
            shown = exp.video_runs(results[exp.id]["mujoco"])
            if shown:
                _progress(done, total, f"{exp.id} video")
                path = work / "videos" / f"{exp.id}.mp4"
                animate_runs(shown, path, machines[exp.id], fps=fps, size=size)
                videos[exp.id] = path
                done += 1
        _progress(done, total, "benchmark")
        board = benchmark.score(
            (*BUILT_IN, CASCADES[rig][0]),
            params=p,
            rig=rig,
            cases=QUICK_CASES if quick else None,
            limits=benchmark.UNTIMED,  # the study's own example: numbers free of the load
            jobs=jobs or None,
            scheduler=scheduler,
        )
        _progress(total, total, "done")
        lines = ["# The ball-and-beam study, reproduced", ""]
        lines += [
            f"Quick run: {quick}. Analytic = the course report's ODE; MuJoCo = the MJCF "
            "machine. Each table puts the report's published number beside ours from each "
            "model.",
            "",
        ]
        if rig != "report":
            lines += [
                f"Rig: `{rig}`. Skipped: {', '.join(e.id for e in skipped)}, "
                f"{SKIPPED_REASON}.",
                "",
            ]
        for exp in ran:
            lines += _section(exp, results, figures[exp.id], videos.get(exp.id))
        lines += _benchmark_section(board, p, rig)
        markdown = "\n".join(lines)
        (work / "report.md").write_text(markdown)
        (work / "report.html").write_text(to_html(markdown))
    print(summary_table(results))
    print(f"report: {out / 'report.md'} and {out / 'report.html'}")
    return results


def values_json(results: dict[str, dict[str, Outcome]]) -> str:
    """Every measured number as JSON: ``{experiment: {model: {quantity key: value}}}``.

    In the order of :data:`EXPERIMENTS` and :data:`MODELS`.

    Units are those of each experiment's quantities (their labels in the report); a value
    that is NaN or infinite (nothing measured, a loop that never settles) is ``null``.
    """
    doc = {
        exp.id: {
            model: {key: json_number(v) for key, v in results[exp.id][model].values.items()}
            for model in MODELS
        }
        for exp in EXPERIMENTS
        if exp.id in results
    }
    return json.dumps(doc, indent=1, allow_nan=False)


def summary_table(results: dict[str, dict[str, Outcome]]) -> str:
    """A table (Markdown, read as plain text): experiment, quantity, published, both models."""
    rows = [
        [exp.id, q.label, q.published]
        + [_fmt(results[exp.id][m].values.get(q.key, math.nan)) for m in MODELS]
        for exp in EXPERIMENTS
        if exp.id in results
        for q in exp.quantities
    ]
    return table(["exp", "quantity", "published", "analytic", "MuJoCo"], rows)
