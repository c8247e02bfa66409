"""Writing results all or nothing.

A single file goes to a temporary file beside it that is renamed when complete (:func:`atomic_path`): a reader sees
the previous file or the complete new one, never a half-written file.  A command's set of results goes to a hidden
staging folder inside the output folder (:func:`staged_directory`); only when every result is complete, and every
destination has been checked, are they renamed into place, and if a rename fails part-way the ones already moved
are put back, so the output folder ends with all the new results or exactly what it held before.

Every operating-system error on the way (a full disk, a read-only file system, no permission, a file too large, a
file where a folder is needed ...) becomes an :class:`~lineanalog.errors.OutputError` naming the path.
:func:`check_output_directory` and :func:`check_output_file` make the checks that can be made before any work, so a
command can refuse a bad ``-o`` before it solves anything.
"""

from __future__ import annotations

import contextlib
import errno as errno_codes
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path

from lineanalog.errors import OutputError

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_path", "staged_directory", "check_output_directory",
           "check_output_file", "output_error", "STAGING_PREFIX"]

STAGING_PREFIX = ".lineanalog-"
"""Prefix of the hidden folders :func:`staged_directory` makes inside the output folder (and always removes)."""


def output_error(error: OSError, path=None, reason: str | None = None, note: str | None = None) -> OutputError:
    """An :class:`OutputError` for ``error``, naming ``path`` (default: the file the error names): ``"{path}:
    {reason}: {what the system said} ({errno name}); {note}"``."""
    if path is None and isinstance(error.filename, (str, os.PathLike)):
        path = error.filename
    code = error.errno
    text = error.strerror or str(error) or type(error).__name__
    name = errno_codes.errorcode.get(code) if code is not None else None
    detail = f"{text} ({name})" if name else text
    if reason:
        detail = f"{reason}: {detail}"
    if note:
        detail = f"{detail}; {note}"
    return OutputError(detail, path=path, errno=code)


def _exists(path: Path) -> bool:
    """``path`` exists, as a file, a folder or a link (dangling links included)."""
    try:
        os.lstat(path)
    except FileNotFoundError:
        return False
    except NotADirectoryError:  # a component above it is a file
        return False
    return True


def _first_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    path = Path(os.path.abspath(path))
    while not _exists(path) and path.parent != path:
        path = path.parent
    return path


def _check_writable_folder(folder: Path, shown) -> None:
    if not os.access(folder, os.W_OK | os.X_OK):
        code = errno_codes.EROFS if _read_only_file_system(folder) else errno_codes.EACCES
        where = "this folder" if Path(os.path.abspath(folder)) == Path(os.path.abspath(shown)) else _display(folder)
        raise OutputError(f"cannot write in {where}: {os.strerror(code)} ({errno_codes.errorcode[code]})",
                          path=shown, errno=code)


def _read_only_file_system(folder: Path) -> bool:
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):
        return False


def _display(path: Path) -> str:
    """``path`` as the user wrote it where possible (relative to the current folder), else absolute."""
    path = Path(os.path.abspath(path))
    try:
        return str(path.relative_to(Path.cwd())) or "."
    except ValueError:
        return str(path)


def _check_parents(target: Path, shown) -> Path:
    """The nearest existing ancestor of ``target``; an error if it is not a folder."""
    existing = _first_existing(target.parent)
    if not existing.is_dir():
        raise OutputError(f"{_display(existing)} is a file, so no folder can be made below it",
                          path=shown, errno=errno_codes.ENOTDIR)
    return existing


def check_output_directory(directory, names=()) -> None:
    """Refuse, before any work, an output folder that cannot take the results.

    ``directory`` must be a folder or not exist yet (then every missing folder above it is made when results are
    written, so none of its existing ancestors may be a file), and the folder that will hold it must be writable.
    ``names`` are the results that will be written (relative paths): none may be an existing folder, or lie below an
    existing file.  Raises :class:`OutputError` naming the path.  Nothing is created.
    """
    directory = Path(directory)
    try:
        _check_output_directory(directory, names)
    except OSError as error:  # a folder above that cannot even be looked into
        raise output_error(error, directory) from error


def _check_output_directory(directory: Path, names) -> None:
    if _exists(directory):
        if not directory.is_dir():
            raise OutputError("exists and is a file; -o needs a folder (a new or an existing one)", path=directory,
                              errno=errno_codes.ENOTDIR)
        _check_writable_folder(directory, directory)
        for name in names:
            _check_destination(directory, Path(name))
        return
    existing = _check_parents(directory, directory)
    _check_writable_folder(existing, directory)


def check_output_file(path) -> None:
    """Refuse, before any work, an output file that cannot be written: an existing folder of that name, a file
    where a folder is needed above it, a folder that is not writable.  Raises :class:`OutputError`."""
    path = Path(path)
    try:
        if path.is_dir():
            raise OutputError("is a folder; -o needs a file name here", path=path, errno=errno_codes.EISDIR)
        existing = _check_parents(path, path)
        _check_writable_folder(existing, path)
    except OSError as error:
        raise output_error(error, path) from error


def _check_destination(directory: Path, relative: Path) -> None:
    """A result ``relative`` can be renamed into ``directory``: no component above it is a file, it is no folder."""
    target = directory / relative
    for parent in list(relative.parents)[-2::-1]:  # the folders between directory and the result, outermost first
        place = directory / parent
        if _exists(place) and not place.is_dir():
            raise OutputError(f"is a file, so the result {relative.as_posix()} cannot be written below it",
                              path=place, errno=errno_codes.ENOTDIR)
    if _exists(target) and target.is_dir() and not target.is_symlink():
        raise OutputError("is a folder, so the result of that name cannot be written", path=target,
                          errno=errno_codes.EISDIR)
    existing = _first_existing(target.parent)
    _check_writable_folder(existing, target)


def _make_folders(folder: Path) -> list[Path]:
    """Make ``folder`` and any missing folder above it; returns those made, outermost first."""
    missing = []
    current = Path(folder)
    while not _exists(current) and current.parent != current:
        missing.append(current)
        current = current.parent
    made = []
    try:
        for path in reversed(missing):
            os.mkdir(path)
            made.append(path)
    except BaseException:
        _remove_folders(made)
        raise
    return made


def _remove_folders(made) -> None:
    """Remove the folders in ``made`` (outermost first) that are empty, innermost first."""
    for path in reversed(made):
        with contextlib.suppress(OSError):
            os.rmdir(path)


@contextlib.contextmanager
def _signals_held():
    """Hold SIGINT and SIGTERM while the block runs (in the main thread), then act on any that came: renaming the
    results into place and removing the staging folder are not cut half-way."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending, previous = [], {}
    for number in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(number)
        if handler is None or handler == signal.SIG_IGN:  # set outside Python (cannot be put back), or ignored
            continue
        previous[number] = handler
        signal.signal(number, lambda received, frame: pending.append(received))
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        for number in dict.fromkeys(pending):
            signal.raise_signal(number)


def _remove_tree(path: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        shutil.rmtree(path)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``, on error removed.

    Missing folders above ``path`` are made, and removed again on error.  An operating-system error becomes an
    :class:`OutputError` naming ``path``.
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise OutputError("is a folder, so a file of that name cannot be written", path=path,
                              errno=errno_codes.EISDIR)
        _check_parents(path, path)
        made = _make_folders(path.parent)
    except OSError as error:
        raise output_error(error, path) from error
    temporary = None
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
        os.close(handle)
        temporary = Path(temporary)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp creates 0600; results are ordinary files
        yield temporary
        os.replace(temporary, path)
    except OSError as error:
        raise output_error(error, path) from error
    finally:
        if temporary is not None and _exists(temporary):
            with contextlib.suppress(OSError):
                temporary.unlink()
        if made and not _exists(path):
            _remove_folders(made)


def atomic_write_text(path, text: str) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(text, encoding="utf-8")


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)


def _in_final_place(error, staging: Path, directory: Path) -> OutputError:
    """The error (:class:`OSError` or :class:`OutputError`) of writing into the staging folder, naming the result's
    final place instead of its place in the staging folder."""
    path = error.path if isinstance(error, OutputError) else error.filename
    shown = directory
    if isinstance(path, (str, os.PathLike)):
        try:
            shown = directory / Path(os.path.abspath(path)).relative_to(os.path.abspath(staging))
        except ValueError:
            shown = path
    note = f"nothing in {directory} was changed"
    if isinstance(error, OutputError):
        return OutputError(f"{error.reason}; {note}", path=shown, errno=error.errno)
    return output_error(error, shown, note=note)


@contextlib.contextmanager
def staged_directory(directory):
    """Collect a command's results in a staging folder; move them into ``directory`` all or none.

    Yields the staging folder (hidden, inside ``directory``), where the command writes its results.  When the block
    ends without error, every destination is checked (no result may be an existing folder or lie below a file);
    then each result is renamed into place, the file it replaces kept until all are in, and if any rename fails
    the results already moved are taken back out and the previous files restored.  On any error, interruption
    included, ``directory`` is left as it was: the staging folder is removed, and so is ``directory`` itself (and
    any folder above it) if it did not exist.  Operating-system errors become :class:`OutputError` naming the path.
    """
    directory = Path(directory)
    check_output_directory(directory)
    try:
        made = _make_folders(directory)
    except OSError as error:
        raise output_error(error, directory) from error
    staging, committed = None, False
    try:
        try:
            staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=directory))
        except OSError as error:
            raise output_error(error, directory) from error
        try:
            yield staging
        except (OSError, OutputError) as error:
            raise _in_final_place(error, staging, directory) from error
        with _signals_held():
            try:
                _commit(staging, directory)
                committed = True
            finally:
                _clean_up(staging, made, committed)
                staging = None
    finally:
        if staging is not None or not committed:
            with _signals_held():
                _clean_up(staging, made, committed)


def _clean_up(staging, made, committed: bool) -> None:
    """Remove the staging folder, and, unless the results were moved in, the folders made for them."""
    if staging is not None:
        _remove_tree(staging)
    if not committed:
        _remove_folders(made)


def _commit(staging: Path, directory: Path) -> None:
    """Rename every file of ``staging`` into ``directory``: all, or none (the previous files restored)."""
    results = sorted(p.relative_to(staging) for p in staging.rglob("*") if not p.is_dir() or p.is_symlink())
    for relative in results:
        try:
            _check_destination(directory, relative)
        except OutputError as error:
            raise OutputError(f"{error.reason}; nothing in {directory} was changed", path=error.path,
                              errno=error.errno) from None
    backups = None
    done = []  # [target, backup or None, folders made, moved]
    try:
        for count, relative in enumerate(results):
            target = directory / relative
            step = [target, None, [], False]
            done.append(step)
            step[2] = _make_folders(target.parent)
            if _exists(target):
                if backups is None:
                    backups = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}previous-", dir=directory))
                step[1] = backups / str(count)
                _keep(target, step[1])
            os.replace(staging / relative, target)
            step[3] = True
    except BaseException as error:
        failed = done[-1][0] if done else directory
        _restore(done)
        if isinstance(error, OSError):
            raise output_error(error, failed, "cannot move the result into place",
                               f"nothing in {directory} was changed") from error
        raise
    finally:
        if backups is not None:
            _remove_tree(backups)


def _keep(target: Path, backup: Path) -> None:
    """Keep the file ``target`` is about to replace: a hard link (``target`` stays in place), else a rename."""
    try:
        os.link(target, backup, follow_symlinks=False)
    except OSError:
        os.replace(target, backup)


def _restore(done) -> None:
    """Undo the renames of :func:`_commit`, last first."""
    for target, backup, made, moved in reversed(done):
        with contextlib.suppress(OSError):
            if moved and backup is None:
                os.unlink(target)
            if backup is not None and _exists(backup) and (moved or not _exists(target)):
                os.replace(backup, target)
        _remove_folders(made)
