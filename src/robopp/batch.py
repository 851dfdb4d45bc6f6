"""Convert a folder of CAM files: find them, name their programs, convert them in parallel.

``robopp batch`` is a thin layer over this module:

- :func:`discover` lists the CLS and G-code files below a folder (suffixes of
  :mod:`robopp.pipeline`), sorted by relative path, so every run sees them in one order.
- :func:`plan` gives each file a program name valid for the controller (the name ``convert``
  and ``post`` give it: :meth:`robopp.emit.Emitter.name_for`, 8 characters on Yaskawa and
  Fanuc, 24 on KUKA) and unique across the batch. The outputs go flat into the output folder,
  as the controller's job memory is one flat namespace.
- :func:`convert_job` is the work function: it parses, converts and renders one file and
  returns the texts, and the γ map as image bytes when asked (it writes nothing, so it can
  run on another machine).
- :func:`run_batch` runs the work function on a process pool (or a Dask cluster) and
  writes each result atomically in the calling process as it arrives. The pool is made once
  per batch; each worker process loads the robot once (:func:`load_cell`) and is handed the
  files one at a time as it gets free.
"""

from __future__ import annotations

import os
import time
import traceback
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

from robopp.errors import EmitError, RobotppError
from robopp.pipeline import CLS_SUFFIXES, GCODE_SUFFIXES, ConvertOptions

__all__ = ["BatchItem", "BatchJob", "Cell", "FileResult", "discover", "program_names", "plan", "load_cell",
           "convert_job", "is_up_to_date", "run_batch"]


@dataclass(frozen=True)
class BatchItem:
    """One input file of a batch and where its program goes.

    Attributes
    ----------
    source : Path
        The CAM file.
    relative : str
        Its path below the input folder, ``/``-separated (the sort key and report name).
    name : str
        Program name (unique in the batch).
    output : Path
        Main program file in the output folder (``NAME.JBI``, ``NAME.LS``, ...).
    """

    source: Path
    relative: str
    name: str
    output: Path


@dataclass(frozen=True)
class BatchJob:
    """Everything the work function needs, picklable: one file plus the batch settings.

    ``robot`` is a profile name or TOML path; ``frame`` and ``tool`` (4x4 [m] or None)
    are the cell options, applied in the worker (each worker loads the profile itself).
    ``plot_format`` is the image format of the γ map the worker draws (``".png"``, ``".pdf"``,
    ``".svg"``); None draws none (and imports no matplotlib).
    """

    item: BatchItem
    robot: str
    frame: object
    tool: object
    options: ConvertOptions
    suffix: str
    plot_format: str | None = None


@dataclass
class FileResult:
    """What became of one file.

    Attributes
    ----------
    item : BatchItem
    status : str
        ``"ok"``, ``"skipped"`` (output newer than input) or ``"failed"``.
    files : dict of str to str
        Rendered program texts, main first (empty unless the work function succeeded).
    written : list of Path
        Files written.
    points : int or None
    cycle_time_s : float or None
    message : str
        The error for a failed file (``file:line: ...`` for syntax errors).
    warnings : list of str
    report : dict
        The convert report (``robopp convert --report``) of the file.
    seconds : float or None
        Time the work function spent on the file [s] (None: skipped); for the time-left estimate
        of the progress line, not in the report (which stays the same from run to run).
    plot_image : bytes or None
        The γ map in the job's ``plot_format`` (None: not asked for, or the file failed); written
        by :func:`run_batch` and dropped once written, never in the report.
    """

    item: BatchItem
    status: str
    files: dict = field(default_factory=dict)
    written: list = field(default_factory=list)
    points: int | None = None
    cycle_time_s: float | None = None
    message: str = ""
    warnings: list = field(default_factory=list)
    report: dict = field(default_factory=dict)
    seconds: float | None = None
    plot_image: bytes | None = None

    def summary(self) -> dict:
        """The JSON-ready record of ``robopp batch --report``."""
        return {"file": self.item.relative, "program": self.item.name, "output": str(self.item.output),
                "status": self.status, "points": self.points, "cycle_time_s": self.cycle_time_s,
                "message": self.message, "written": [str(p) for p in self.written],
                "warnings": self.warnings, "report": self.report}


def discover(in_dir: Path) -> list[Path]:
    """CLS and G-code files below ``in_dir`` (any depth), sorted by relative path.

    Hidden files and folders (name starting with ``.``) are left out.

    Raises
    ------
    RobotppError
        ``in_dir`` is not a folder.
    """
    in_dir = Path(in_dir)
    if not in_dir.is_dir():
        raise RobotppError(f"{in_dir}: not a folder")
    suffixes = set(CLS_SUFFIXES) | set(GCODE_SUFFIXES)
    found = []
    for path in in_dir.rglob("*"):
        relative = path.relative_to(in_dir)
        if any(part.startswith(".") for part in relative.parts):
            continue
        if path.suffix.lower() in suffixes and path.is_file():
            found.append(path)
    return sorted(found, key=lambda p: p.relative_to(in_dir).as_posix())


def program_names(relatives: list[str], emitter, profile) -> list[str]:
    """Unique controller program names for files, in the given order.

    Each name is the one ``convert`` gives the file's stem (:meth:`Emitter.name_for
    <robopp.emit.Emitter.name_for>`: upper case, runs of other characters one ``_``, ``P``
    before a digit, cut to :meth:`Emitter.name_max <robopp.emit.Emitter.name_max>`). A name
    already taken gets the suffix ``_2``, ``_3``, ... (the stem cut to make room), so the
    first file in sorted order keeps the plain name.

    Parameters
    ----------
    relatives : list of str
        Relative paths, in the batch order (sorted).
    emitter : Emitter
        The output format.
    profile : Profile
        The robot (its controller's longest name).

    Returns
    -------
    list of str
        One name per path, all distinct.

    Raises
    ------
    RobotppError
        A stem without a letter or digit (``___.cls``), which names no program.
    """
    name_max = emitter.name_max(profile)
    taken: set[str] = set()
    names = []
    for relative in relatives:
        try:
            base = emitter.name_for(Path(relative).stem, profile)
        except EmitError as error:
            raise RobotppError(f"{relative}: the file name gives no program name: {error}") from None
        name, k = base, 1
        while name in taken:
            k += 1
            tail = f"_{k}"
            name = (base if name_max is None else base[:name_max - len(tail)].rstrip("_")) + tail
        taken.add(name)
        names.append(name)
    return names


def plan(in_dir: Path, out_dir: Path, suffix: str, profile) -> list[BatchItem]:
    """The batch: every input file below ``in_dir`` with its program name and output path.

    ``suffix`` is the output format (``".JBI"``, ``".LS"``, a plugin's) and ``profile`` the
    robot; outputs are ``out_dir / emitter.file_name(NAME)`` (``NAME.JBI``, ``NAME.src``), all
    in one folder.
    """
    from robopp.emit import get_emitter

    emitter = get_emitter(suffix)
    in_dir, out_dir = Path(in_dir), Path(out_dir)
    sources = discover(in_dir)
    relatives = [p.relative_to(in_dir).as_posix() for p in sources]
    names = program_names(relatives, emitter, profile)
    return [BatchItem(source=s, relative=r, name=n, output=out_dir / emitter.file_name(n))
            for s, r, n in zip(sources, relatives, names)]


@dataclass(frozen=True)
class Cell:
    """The robot a batch converts for, in its cell, as one process loaded it (:func:`load_cell`).

    Attributes
    ----------
    profile : Profile or None
        The profile with the batch's frame and tool; None when loading it failed.
    error : Exception or None
        Why loading failed: every file then fails with it, as when each file loaded the robot.
    warnings : tuple of warnings.WarningMessage
        The warnings loading gave, shown again with each file's own.
    error_traceback : traceback or None
        Where loading failed (each file's raise starts from it again, so none grows on the last).
    """

    profile: object
    error: Exception | None
    warnings: tuple
    error_traceback: object = None


def load_cell(robot: str, frame=None, tool=None) -> Cell:
    """Load the robot ``robot`` (profile name or TOML path) with the cell options ``frame`` and
    ``tool`` (4x4 [m] or None: the profile's), once for all the files a process converts."""
    from robopp.robot.profile import load_profile, with_cell

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            profile, error = with_cell(load_profile(robot), T_base_workpiece=frame, T_flange_tcp=tool), None
        except Exception as failure:  # noqa: BLE001 - each file reports it, as convert_job does
            profile, error = None, failure
    return Cell(profile, error, tuple(caught), None if error is None else error.__traceback__)


def _cell_profile(cell: Cell):
    """The cell's profile, its loading warnings issued again; raises what loading raised."""
    for warning in cell.warnings:
        warnings.warn_explicit(warning.message, warning.category, warning.filename, warning.lineno)
    if cell.error is not None:
        raise cell.error.with_traceback(cell.error_traceback)
    return cell.profile


def convert_job(job: BatchJob, cell: Cell | None = None) -> FileResult:
    """The work function: parse, convert and render one file; write nothing.

    ``cell`` is the robot as this process loaded it for the batch (:func:`load_cell`); None
    loads ``job.robot`` with ``job.frame`` and ``job.tool`` for this file alone (a job on a
    Dask worker). Never raises for a bad file: a :class:`RobotppError` becomes
    ``status="failed"`` with its message; any other exception too, with ``"internal error"``
    and the traceback in the message (a bug, but one file's bug does not stop the batch).
    With ``job.plot_format`` the γ map is drawn here too (:func:`robopp.redundancy.plot_gamma_map`)
    and returned as image bytes, as the worker may be on another machine.
    """
    from robopp.pipeline import convert_toolpath, input_date, read_source

    item = job.item
    started = time.perf_counter()
    cell = cell if cell is not None else load_cell(job.robot, job.frame, job.tool)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            profile = _cell_profile(cell)
            toolpath, parse_warnings = read_source(item.source.read_text(encoding="latin-1"), source=str(item.source),
                                                   options=job.options)       # the text goes once read
            result = convert_toolpath(toolpath, profile, name=item.name, suffix=job.suffix, options=job.options,
                                      created=input_date(item.source), gamma_map=job.plot_format is not None,
                                      parse_warnings=parse_warnings, timing_profiles=False)
            image = None if job.plot_format is None else _gamma_map_image(result, job.plot_format)
        except RobotppError as error:
            return FileResult(item, "failed", message=str(error), warnings=_messages(caught),
                              seconds=time.perf_counter() - started)
        except Exception as error:  # noqa: BLE001 - reported per file; the batch goes on
            detail = "".join(traceback.format_exception(error)).rstrip()
            return FileResult(item, "failed", message=f"internal error: {type(error).__name__}: {error}\n{detail}",
                              warnings=_messages(caught), seconds=time.perf_counter() - started)
    report = result.report
    return FileResult(item, "ok", files=result.files, points=report["points"],
                      cycle_time_s=report["cycle_time_s"], warnings=_messages(caught), report=report,
                      seconds=time.perf_counter() - started, plot_image=image)


def _gamma_map_image(result, plot_format: str) -> bytes:
    """The γ map of a conversion as the bytes of an image file (``plot_format``: ``".png"``, ...),
    as ``convert --plot`` saves it (:func:`robopp.fileio.figure_bytes`)."""
    from robopp.fileio import figure_bytes
    from robopp.redundancy import plot_gamma_map

    return figure_bytes(plot_gamma_map(result.selection, result.toolpath), plot_format)


def _messages(caught) -> list[str]:
    return sorted({str(w.message) for w in caught})


def is_up_to_date(item: BatchItem) -> bool:
    """True when the item's main output exists and is not older than its input."""
    try:
        return item.output.stat().st_mtime >= item.source.stat().st_mtime
    except FileNotFoundError:
        return False


#: The robot of the batch a worker process converts for (:func:`_start_worker`).
_worker_cell: Cell | None = None


def _start_worker(robot: str, frame, tool) -> None:
    """Start a worker process of a batch's pool: one BLAS thread (:mod:`robopp.blas`) and no
    forked child (:mod:`robopp.forking`; the pool is the parallelism), and the robot loaded once,
    for every file it is given."""
    from robopp.blas import single_blas_thread
    from robopp.forking import allow_forking

    global _worker_cell
    single_blas_thread()
    allow_forking(False)
    _worker_cell = load_cell(robot, frame, tool)


def _convert_in_worker(job: BatchJob) -> FileResult:
    return convert_job(job, _worker_cell)


def _local(jobs: list[BatchJob], n_jobs: int, robot: str, frame, tool) -> Iterator[FileResult]:
    """The results of ``jobs``, converted in this process (``n_jobs`` 1) or on one pool of
    ``n_jobs`` worker processes for the whole batch, each handed a file as it gets free."""
    if not jobs:
        return
    if n_jobs == 1 or len(jobs) == 1:
        cell = load_cell(robot, frame, tool)
        for job in jobs:
            yield convert_job(job, cell)
        return
    with ProcessPoolExecutor(max_workers=min(n_jobs, len(jobs)), initializer=_start_worker,
                             initargs=(robot, frame, tool)) as pool:
        futures = [pool.submit(_convert_in_worker, job) for job in jobs]
        for future in as_completed(futures):
            yield future.result()


def _dask(jobs: list[BatchJob], scheduler: str) -> Iterator[FileResult]:
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError:
        raise RobotppError("--scheduler needs Dask distributed: pip install 'robopp[dask]'") from None
    try:
        client = Client(scheduler, timeout="10s")
    except OSError as error:
        raise RobotppError(f"cannot reach the Dask scheduler at {scheduler}: {error}") from None
    with client:
        futures = client.map(convert_job, jobs, pure=False)
        for _, result in dask_completed(futures, with_results=True):
            yield result


def run_batch(items: list[BatchItem], *, robot: str, frame=None, tool=None, options: ConvertOptions,
              suffix: str, profile, n_jobs: int | None = None, force: bool = False,
              scheduler: str | None = None, plots: dict[str, Path] | None = None,
              on_result: Callable[[FileResult], None] | None = None) -> list[FileResult]:
    """Convert and write the items; one file's failure does not stop the others.

    Parameters
    ----------
    items : list of BatchItem
        From :func:`plan`.
    robot, frame, tool : str, ndarray (4, 4) or None
        Profile name or path and the cell options [m], as given to ``load_robot``.
    options : ConvertOptions
    suffix : str
        Output format (``".JBI"``, ``".LS"``, ...).
    profile : Profile
        The loaded profile (gives the line end for writing).
    n_jobs : int, optional
        Worker processes; default ``os.cpu_count()``. 1 converts in this process.
    force : bool
        Convert even when the output is newer than the input, and overwrite program files
        that belong to another program (``write_program(force=True)``).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a Dask distributed scheduler to run the work function on
        instead of the local process pool (the workers need robopp installed; results come
        back here and are written here).
    plots : dict of str to Path, optional
        The γ-map file of each program, by program name (``robopp.cli.options.plot_files``);
        the worker draws it in the file's suffix and it is written here, after the program.
        A failed or skipped file gets none.
    on_result : callable, optional
        Called with each :class:`FileResult` as it is done (progress).

    Returns
    -------
    list of FileResult
        In the order of ``items``.
    """
    from robopp.emit import write_program

    results: dict[str, FileResult] = {}
    todo = []
    for item in items:
        if not force and is_up_to_date(item):
            results[item.relative] = FileResult(item, "skipped", written=[], message="output is newer than input")
            if on_result is not None:
                on_result(results[item.relative])
        else:
            plot = (plots or {}).get(item.name)
            todo.append(BatchJob(item, robot, frame, tool, options, suffix,
                                 plot_format=None if plot is None else plot.suffix.lower()))
    main_names = {item.name for item in items}
    claimed: dict[str, str] = {}
    stream = _dask(todo, scheduler) if scheduler else _local(todo, n_jobs or os.cpu_count() or 1, robot, frame, tool)
    for result in stream:
        if result.status == "ok":
            _write(result, profile, main_names, claimed, write_program, force, (plots or {}).get(result.item.name))
        results[result.item.relative] = result
        if on_result is not None:
            on_result(result)
    return [results[item.relative] for item in items]


def _write(result: FileResult, profile, main_names: set, claimed: dict, write_program, force: bool,
           plot: Path | None) -> None:
    """Write one converted result and its γ map (to ``plot``), unless a part program's name is
    another program's."""
    item = result.item
    for part in list(result.files)[1:]:
        owner = claimed.get(part.upper())
        if part.upper() in main_names or owner is not None:
            other = f"the part of {owner}" if owner else "another file's program"
            result.status = "failed"
            result.message = (f"{item.source}: part program {part} has the name of {other} in this batch; "
                              f"rename one of the files or raise --max-points")
            return
    try:
        result.written = write_program(result.files, item.output, profile, force=force)
    except (RobotppError, OSError) as error:
        result.status = "failed"
        result.message = f"{item.output}: {error}"
        return
    for part in list(result.files)[1:]:
        claimed[part.upper()] = item.relative
    result.files = {}
    if plot is not None and result.plot_image is not None:
        from robopp.fileio import write_bytes_atomic

        try:
            write_bytes_atomic({plot: result.plot_image})
        except OSError as error:
            result.status = "failed"
            result.message = f"{plot}: {error}"
        else:
            result.written.append(plot)
        result.plot_image = None
