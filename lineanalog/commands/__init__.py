"""The command line: one module per ``lineanalog`` subcommand; each defines ``register(subparsers)``.

The top layer, with :mod:`lineanalog.cli`: may import everything; nothing else in lineanalog imports it.
"""

from __future__ import annotations

__all__ = ["add_netlist_argument", "add_memory_argument", "add_format_argument", "add_quiet_argument",
           "add_store_arguments", "check_store_arguments", "figure_formats", "Stages", "ChunkProgress",
           "load_network", "check_output"]


def add_netlist_argument(parser) -> None:
    parser.add_argument("netlist", help="a netlist file (TOML), or the name of a bundled netlist")


def add_memory_argument(parser) -> None:
    parser.add_argument("--max-memory", default=None, metavar="SIZE",
                        help="the most memory the solve may need, e.g. 4GB or 512MiB (default: 80%% of the memory "
                             "available now); the size is estimated before any work and a larger job refused, and "
                             "a refinement of the cells that would pass it is not made (a warning says so)")


def add_format_argument(parser) -> None:
    parser.add_argument("--format", action="append", default=None, metavar="FORMAT",
                        help="figure formats besides PNG: svg, pdf (repeatable, or a comma list: --format svg,pdf); "
                             "each figure is written as NAME.png and NAME.svg ...")


def add_quiet_argument(parser) -> None:
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")


def add_store_arguments(parser, *, run: str, items: str, chunk_default: str) -> None:
    """The options of a command that writes chunks of variants to a study store (``sweep``, ``cohort``): resume,
    overwrite, where to run (``--workers`` or ``--scheduler``) and the chunk size; ``run`` names what is stopped
    and resumed ("study", "run"), ``items`` what a chunk holds ("variants", "subjects")."""
    parser.add_argument("--resume", action="store_true",
                        help=f"finish the stopped {run} in RESULTS.partial: chunks complete there are skipped")
    parser.add_argument("--overwrite", action="store_true",
                        help=f"replace an existing RESULTS (once the new {run} is complete) and any stopped one")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="start a local Dask cluster of N single-threaded worker processes")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="use the running Dask cluster whose scheduler is at ADDRESS (e.g. tcp://host:8786)")
    parser.add_argument("--chunk-size", type=int, default=None, metavar="K",
                        help=f"{items} per chunk (default: {chunk_default})")


def check_store_arguments(args) -> None:
    """Refuse ``--workers`` and ``--chunk-size`` below 1 before any work."""
    from lineanalog.errors import LineanalogError

    if args.workers is not None and args.workers < 1:
        raise LineanalogError(f"--workers must be at least 1, got {args.workers}")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise LineanalogError(f"--chunk-size must be at least 1, got {args.chunk_size}")


class ChunkProgress:
    """A tqdm bar over the items of a study store's chunks (``sweep``'s variants, ``cohort``'s subjects) on stderr,
    with the rate and the time left; none when stderr is not a terminal or with ``--quiet``.  A resumed run starts
    at the items already done; failures show beside the bar."""

    def __init__(self, quiet: bool, unit: str, desc: str):
        import sys

        self.enabled = not quiet and sys.stderr.isatty()
        self.unit, self.desc = unit, desc
        self.bar = None
        self.plan = None
        self.chunks_done = 0

    def start(self, plan, done) -> None:
        import sys

        self.plan = plan
        self.chunks_done = len(done)
        if not self.enabled:
            return
        from tqdm import tqdm

        initial = sum(plan.chunk(i).stop - plan.chunk(i).start for i in done)
        self.bar = tqdm(total=plan.n, initial=initial, unit=self.unit, file=sys.stderr, desc=self.desc,
                        dynamic_ncols=True, smoothing=0.1)

    def update(self, info) -> None:
        self.chunks_done = info.chunks_done
        if self.bar is not None:
            if getattr(info, "failed", 0):
                self.bar.set_postfix_str(f"{info.failed} failed", refresh=False)
            self.bar.update(info.variants_done - self.bar.n)  # the rate and the time left follow the updates

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def figure_formats(args) -> tuple:
    """The figure formats asked for with ``--format`` (PNG first and always); checked before any work."""
    from lineanalog.plotting import parse_formats

    return parse_formats(getattr(args, "format", None))


class Stages:
    """A progress bar over a command's stages (tqdm, on stderr): shown only when stderr is a terminal and
    ``--quiet`` was not given, so pipes, logs and tests see nothing.

    >>> with Stages(["solve", "figures"], quiet=True) as stages:
    ...     stages.next("solve")
    ...     stages.next("figures")
    """

    def __init__(self, names, quiet: bool = False, desc: str = "lineanalog"):
        import sys

        self.names = list(names)
        self.desc = desc
        self.bar = None
        if not quiet and sys.stderr.isatty():
            try:
                from tqdm import tqdm
            except ImportError:  # the bar is a convenience: without tqdm the command runs as before
                return
            self.bar = tqdm(total=len(self.names), file=sys.stderr, desc=desc, unit="stage", dynamic_ncols=True,
                            leave=False,  # erased when done: the command's own report follows on stdout
                            bar_format="{desc}: {n_fmt}/{total_fmt} stages |{bar}| {elapsed} elapsed{postfix}")

    def next(self, name: str) -> None:
        """Mark the stage before ``name`` done and show ``name`` as running."""
        if self.bar is not None:
            if self.bar.postfix:
                self.bar.update(1)
            self.bar.set_postfix_str(name)

    def close(self) -> None:
        """Remove the bar (before the command prints its report); closing again does nothing."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def check_output(folder, names=()) -> None:
    """Refuse a ``-o`` folder that cannot take the results before any work is done (a file, a folder below a file,
    a folder not writable, a result name that is an existing folder); see
    :func:`lineanalog.io.files.check_output_directory`."""
    from lineanalog.io.files import check_output_directory

    check_output_directory(folder, names)


def load_network(spec: str):
    """A network from a file path, or from a bundled netlist name when no such file exists.  The name is matched
    exactly (never as a pattern); an unknown one gets an error listing the bundled names."""
    from pathlib import Path

    from lineanalog import examples
    from lineanalog.errors import NetlistError
    from lineanalog.io.netlist import read_netlist

    if not spec.strip():
        raise NetlistError("no netlist given: name a file, or one of the bundled netlists: "
                           + ", ".join(examples.names()))
    path = Path(spec)
    if path.exists() or spec.endswith(".toml") or "/" in spec:
        return read_netlist(path)
    try:
        return read_netlist(examples.path(spec))
    except KeyError as error:
        raise NetlistError(f"no such file, and {error.args[0]}", source=spec) from None
