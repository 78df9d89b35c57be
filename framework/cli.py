"""Command line: ``gsph run | list | compare | report | plot | export | bench``.

Bad input (unreadable file, invalid config, unwritable output, an existing output without
``--overwrite``, an output another run is writing) prints one line to stderr and exits
with code 2, before anything is written.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path

EXIT_BAD_INPUT = 2


class CLIError(Exception):
    """Bad input: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors: one line, exit 2
        raise CLIError(f"{self.prog}: {message}")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gsph", description="Godunov-type SPH: run, compare and inspect method variants.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="run one configuration and write a netCDF file")
    r.add_argument("config", nargs="?", help="run configuration (TOML)")
    r.add_argument("-o", "--output", help="output netCDF path (default: [run] output, else CONFIG.nc)")
    r.add_argument("--resume", metavar="OUT.nc", help="continue the run stored in OUT.nc from its last "
                   "snapshot (writes OUT.nc, or -o)")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value, e.g. --set method.axes=eigen (repeatable)")
    r.add_argument("--overwrite", action="store_true", help="replace an existing output (a netCDF file; "
                   "also [run] overwrite = true)")
    r.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar (default: only on a terminal)")
    sub.add_parser("list", help="list registered components with their descriptions and plugins")
    _add_study_commands(sub)
    _add_export_command(sub)
    _add_bench_command(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    warnings.formatwarning = lambda message, category, *args, **kwargs: f"warning: {message}\n"
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        if argv[:1] == ["bench"]:  # every option goes to the benchmarks' own parser
            return _bench(argv[1:])
        args = _parser().parse_args(argv)
        code = {"run": _run, "list": _list, "compare": _compare, "report": _report,
                "plot": _plot, "export": _export}[args.command](args)
        sys.stdout.flush()  # inside the try: a closed pipe is handled below, not at exit
        return code
    except CLIError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # `gsph list | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _load_config(path: str, overrides: list[str]):
    from pydantic import ValidationError  # noqa: PLC0415

    from framework.config import ConfigError, RunConfig, describe_validation_error  # noqa: PLC0415

    try:
        return RunConfig.load(path, overrides)
    except ConfigError as exc:
        raise CLIError(str(exc)) from None
    except ValidationError as exc:
        raise CLIError(describe_validation_error(exc)) from None


def _run(args) -> int:
    from framework.config import ConfigError  # noqa: PLC0415
    from framework.scheduler import Simulation  # noqa: PLC0415
    from framework.writer import SnapshotWriter  # noqa: PLC0415

    if (args.config is None) == (args.resume is None):
        raise CLIError("gsph run: give either CONFIG.toml or --resume OUT.nc")
    if args.resume:
        out = args.output or args.resume
        sim = _resume(args.resume, args.overrides, out)
        overwrite = args.overwrite or Path(out).resolve() == Path(args.resume).resolve()
        hint = "pass --overwrite"
    else:
        cfg = _load_config(args.config, args.overrides)
        out = args.output or cfg.run.output or str(Path(args.config).with_suffix(".nc"))
        sim = _checked_simulation(lambda: Simulation(cfg, writer=SnapshotWriter(out)))
        overwrite, hint = args.overwrite or cfg.run.overwrite, "pass --overwrite or set [run] overwrite = true"
    with _claim(out, overwrite, hint + " to replace it"):
        _ignore_stop_signals()
        try:
            ds = sim.run(progress=args.progress)
        except ConfigError as exc:  # e.g. a periodic box too small for the kernel, found at setup
            raise CLIError(str(exc)) from None
    status = ds.attrs["status"]
    print(f"{status}: {sim.step} steps to t = {sim.t:.6g} in {sim.wall_time:.2f} s -> {out}")
    if status != "completed":
        print(f"error: {ds.attrs['message']}", file=sys.stderr)
        return 130 if status == "interrupted" else 1
    return 0


def _checked(path: str, check) -> str:
    try:
        check(path)
    except OSError as exc:
        raise CLIError(str(exc)) from None
    return path


def _claim(path: str, overwrite: bool, hint: str):
    """The lock of a writable output path that may be (re)written: refuses a path another run
    holds, a non-netCDF or read-only file, and an existing file unless ``overwrite``."""
    from framework.writer import OutputLock, check_output_path, check_replaceable  # noqa: PLC0415

    _checked(path, check_output_path)
    lock = OutputLock(path)
    try:
        lock.acquire()
        check_replaceable(path, overwrite)
    except FileExistsError as exc:
        lock.release()
        raise CLIError(f"{exc}; {hint}") from None
    except OSError as exc:
        lock.release()
        raise CLIError(str(exc)) from None
    return lock


def _ignore_stop_signals() -> None:
    """Ignore stop signals from here to the process's exit, except while ``Simulation.run``
    handles them itself: one that comes after the run has written its file changes nothing."""
    from framework.scheduler import STOP_SIGNALS  # noqa: PLC0415

    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


def _checked_simulation(make):
    """A Simulation from ``make()``, whose up-front checks (memory, step count) are bad input."""
    from framework.scheduler import UpFrontCheckError  # noqa: PLC0415

    try:
        return make()
    except UpFrontCheckError as exc:
        raise CLIError(str(exc)) from None


def _resume(path: str, overrides: list[str], out: str):
    from pydantic import ValidationError  # noqa: PLC0415

    from framework.config import ConfigError, describe_validation_error  # noqa: PLC0415
    from framework.scheduler import Simulation  # noqa: PLC0415
    from framework.writer import SnapshotWriter  # noqa: PLC0415

    if not Path(path).is_file():
        raise CLIError(f"cannot resume: {path} does not exist")
    try:
        return _checked_simulation(lambda: Simulation.resume(path, overrides, writer=SnapshotWriter(out)))
    except ValidationError as exc:
        raise CLIError(describe_validation_error(exc)) from None
    except (ConfigError, ValueError, KeyError, OSError) as exc:
        raise CLIError(f"cannot resume {path}: {exc}") from None


def _list(args) -> int:
    from framework.components import KINDS  # noqa: PLC0415
    from framework.registry import get_registry  # noqa: PLC0415

    registry = get_registry()
    for kind in KINDS:
        print(f"{kind}:")
        for name, cls in registry.items(kind):
            print(f"  {name:<22} {cls.description}  [{registry.plugin(kind, name)}]")
    return 0


# -- studies: gsph compare | report | plot ------------------------------------------------------
def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _add_figure_options(p, field: bool = True, prefix: str = "") -> None:
    if field:
        p.add_argument("--field", choices=("density", "velocity", "pressure"), default="density",
                       help="field of the error axis (default: density)")
    p.add_argument("--norm", choices=("L1", "L2", "Linf"), default="L1", help=f"{prefix}error norm (default: L1)")
    p.add_argument("--plain", action="store_true",
                   help=f"{prefix}per-particle means instead of volume-weighted (integral) errors")


def _add_study_commands(sub) -> None:
    c = sub.add_parser("compare", help="run a study (a matrix of variants) into one netCDF file")
    c.add_argument("study", nargs="?", help="study configuration (TOML): [study], [base], [matrix], [[exclude]], "
                   "[[include]]")
    c.add_argument("-o", "--output", help="output netCDF path (default: [study] output, else STUDY.nc)")
    c.add_argument("--resume", metavar="OUT.nc", help="continue the study written to OUT.nc that was stopped or "
                   "killed: run only the variants not finished in OUT.nc.parts (with STUDY.toml: that study, "
                   "else the stored one)")
    where = c.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, metavar="N",
                       help="run the variants on a local Dask cluster of N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="submit the variants to an existing Dask "
                       "scheduler, e.g. tcp://10.0.0.5:8786")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a study value, e.g. --set base.run.cfl=0.2 or "
                   "--set 'matrix.problem.n_particles=[100,200]' (repeatable)")
    c.add_argument("--png", metavar="PATH", help="also draw the report figure to PATH")
    c.add_argument("--overwrite", action="store_true", help="replace an existing output (a netCDF file)")
    c.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar over variants (default: only on a terminal)")
    _add_figure_options(c)
    r = sub.add_parser("report", help="print a study's table (and optionally draw its figure)")
    r.add_argument("results", help="study output written by `gsph compare` (netCDF)")
    r.add_argument("--png", metavar="PATH", help="draw the figure (error vs cost, profiles, shock zoom) to PATH")
    r.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    _add_figure_options(r)
    g = sub.add_parser("plot", help="draw a study's figure (error vs cost, profiles, shock zoom), or one "
                       "snapshot of a run (profile against the exact solution, 2D map, radial profile)")
    g.add_argument("results", help="study output written by `gsph compare`, or run output written by "
                   "`gsph run` (netCDF)")
    g.add_argument("-o", "--output", metavar="PATH", help="figure path (default: RESULTS.png)")
    g.add_argument("--field", help="study: field of the error axis (density, velocity, pressure; default: "
                   "density); run: any per-particle variable, or rho, v, p, e, u, h (default: density)")
    g.add_argument("--time", type=float, metavar="T", help="run: the snapshot nearest T (default: the last)")
    _add_figure_options(g, field=False, prefix="study: ")


def _check_plotting(png: str | None) -> None:
    if png is None:
        return
    from framework.writer import check_output_path  # noqa: PLC0415

    try:
        import matplotlib  # noqa: F401, PLC0415
    except ImportError:
        raise CLIError("drawing figures needs matplotlib: pip install 'gsph[plot]'") from None
    _checked(png, check_output_path)


def _figure(ds, png: str, args) -> None:
    from framework.plots import save_report  # noqa: PLC0415

    save_report(ds, png, field=args.field, norm=args.norm, weighted=not args.plain)
    print(f"figure -> {png}")


def _compare(args) -> int:
    from framework.config import ConfigError  # noqa: PLC0415
    from framework.study import StudyConfig, StudyStore, compare, table  # noqa: PLC0415

    if args.study is None and args.resume is None:
        raise CLIError("gsph compare: give STUDY.toml, or --resume OUT.nc")
    if args.resume and args.output:
        raise CLIError("gsph compare: --resume continues OUT.nc in place; -o does not apply")
    store = StudyStore(args.resume) if args.resume else None
    if store is not None and not store.exists():
        raise CLIError(f"cannot resume: {args.resume} has no unfinished study ({store.path} does not exist)")
    try:
        study = StudyConfig.load(args.study if args.study else store.stored_study(), args.overrides)
    except ConfigError as exc:
        raise CLIError(str(exc)) from None
    except (OSError, ValueError, KeyError) as exc:
        raise CLIError(f"cannot resume {args.resume}: {exc}") from None
    out = args.resume or args.output or study.study.output or str(Path(args.study).with_suffix(".nc"))
    _check_plotting(args.png)
    if args.workers or args.scheduler:
        try:
            import distributed  # noqa: F401, PLC0415
        except ImportError:
            raise CLIError("--workers and --scheduler need dask[distributed]: pip install 'gsph[dist]'") from None
    lock = _claim(out, args.overwrite or store is not None, "pass --overwrite to replace it")
    try:
        if store is None and StudyStore(out).exists() and not args.overwrite:
            raise CLIError(f"a stopped study of {out} is in {StudyStore(out).path}: continue it with "
                           f"--resume {out}, or pass --overwrite to start again")
        try:
            ds = compare(study, workers=args.workers, scheduler=args.scheduler, progress=args.progress,
                         output=out, resume=store is not None)
        except ConfigError as exc:  # e.g. an unreachable scheduler
            raise CLIError(str(exc)) from None
        _ignore_stop_signals()  # the study is on disk: a signal from here on changes nothing
    finally:
        lock.release()
    print(table(ds, norm=args.norm, weighted=not args.plain))
    n, done = ds.attrs["n_variants"], ds.attrs["n_completed"]
    resumed = f", {ds.attrs['n_resumed']} of them from the stopped study" if ds.attrs["n_resumed"] else ""
    print(f"{ds.attrs['status']}: {done} of {n} variants completed{resumed} in {ds.attrs['wall_time']:.1f} s "
          f"({ds.attrs['executor']}; speed-up {ds.attrs['speedup']:.2f}x over the serial sum "
          f"{ds.attrs['serial_time']:.1f} s) -> {out}")
    for i in range(n):
        if str(ds["status"].values[i]) == "failed":
            print(f"warning: variant {i} ({ds['label'].values[i]}) failed: {ds['message'].values[i]}",
                  file=sys.stderr)
    if args.png and done:
        _figure(ds, args.png, args)
    if ds.attrs["status"] == "interrupted":
        kept = int(sum(str(s) != "interrupted" for s in ds["status"].values))
        print(f"error: study {ds.attrs['message']}: {kept} of {n} variants finished and are kept; continue with "
              f"gsph compare --resume {out}", file=sys.stderr)
        return 130
    return 0 if done else 1


def _load_study_output(path: str):
    from framework.config import ConfigError  # noqa: PLC0415
    from framework.study import load  # noqa: PLC0415

    try:
        return load(path)
    except ConfigError as exc:
        raise CLIError(str(exc)) from None


def _report(args) -> int:
    from framework.study import table  # noqa: PLC0415

    _check_plotting(args.png)
    ds = _load_study_output(args.results)
    print(table(ds, norm=args.norm, weighted=not args.plain, fmt="markdown" if args.markdown else "text"))
    if args.png:
        _figure(ds, args.png, args)
    return 0


def _plot(args) -> int:
    from framework.plots import FIELD_ALIASES, save_run_plot  # noqa: PLC0415
    from framework.study import FIELDS  # noqa: PLC0415

    png = args.output or str(Path(args.results).with_suffix(".png"))
    _check_plotting(png)
    ds = _load_plot_input(args.results)
    field = FIELD_ALIASES.get(args.field, args.field) or "density"
    if "variant" in ds.dims:
        if field not in FIELDS:
            raise CLIError(f"gsph plot: a study's --field is one of {', '.join(FIELDS)}, got {args.field!r}")
        args.field = field
        _figure(ds, png, args)
        return 0
    try:
        save_run_plot(ds, png, field=field, time=args.time)
    except ValueError as exc:
        raise CLIError(f"gsph plot: {exc}") from None
    print(f"figure -> {png}")
    return 0


def _load_plot_input(path: str):
    """A study output, else the output of a single run (loaded into memory)."""
    from framework.config import ConfigError  # noqa: PLC0415
    from framework.study import load  # noqa: PLC0415

    try:
        return load(path)
    except ConfigError as exc:
        if not Path(path).is_file():
            raise CLIError(str(exc)) from None
    from framework.output import open_run  # noqa: PLC0415

    try:
        ds = open_run(path)
    except (OSError, ValueError) as exc:
        raise CLIError(f"cannot read {path} as netCDF: {exc}") from None
    if "config" not in ds.attrs or not ds.sizes.get("time"):
        raise CLIError(f"{path} is neither a study output (`gsph compare`) nor a run output with a snapshot "
                       "(`gsph run`)")
    return ds


# -- ParaView files: gsph export ----------------------------------------------------------------
def _add_export_command(sub) -> None:
    e = sub.add_parser("export", help="write a run output as ParaView files: VTU snapshots with a PVD "
                       "collection, or one XDMF time series")
    e.add_argument("results", help="run output written by `gsph run` (netCDF)")
    e.add_argument("--format", required=True, choices=("vtu", "xdmf"),
                   help="vtu: one .vtu per snapshot and a .pvd of their times; xdmf: one .xdmf file")
    e.add_argument("-o", "--output", metavar="OUT", help="the .pvd or .xdmf path (default: RESULTS.pvd or "
                   "RESULTS.xdmf; the .vtu files go beside it)")
    e.add_argument("--time", type=float, nargs="+", metavar="T", help="only the snapshots at these stored "
                   "times (default: every snapshot)")
    e.add_argument("--overwrite", action="store_true", help="replace existing files")


def _export(args) -> int:
    from framework.export import ExportError, export  # noqa: PLC0415

    try:
        files = export(args.results, args.format, args.output, args.time, args.overwrite)
    except ExportError as exc:
        raise CLIError(f"gsph export: {exc}") from None
    print(f"{len(files) - (args.format == 'vtu')} snapshot(s) -> {files[0]}")
    return 0


# -- benchmarks: gsph bench ----------------------------------------------------------------------
def _add_bench_command(sub) -> None:
    sub.add_parser("bench", add_help=False, help="run the performance benchmarks: python -m bench "
                   "with the same options (gsph bench --help lists them; docs/performance.md)")


def _bench(options: list[str]) -> int:
    """``python -m bench`` in a child process: the benchmarks are not part of the framework."""
    return subprocess.call([sys.executable, "-m", "bench", *options])


if __name__ == "__main__":
    sys.exit(main())
