"""Output files written completely or not at all: atomic files, checked folders, staged sets of files.

An output of ``prbcas`` is a set of files (the ``prb_n{N}.json`` of a fit, the ``.casadi`` files and
C code of an export) that belong together. A disk that fills, a file-size limit (``ulimit -f``), a
path the file system refuses or an interrupt must never leave a truncated file under its final
name, nor a mixture of old and new files. So:

* :func:`check_output_dir` checks, before any work and without creating anything, that the files
  can be created where they are asked for: the path is short enough, the nearest existing folder is
  a writable folder, no target is a folder itself;
* :func:`commit_files` writes every file into a hidden staging folder beside the targets, checks each
  one (its size read back from the file system, an optional reload such as
  ``casadi.Function.load``), and only then swaps them in by renames, with interrupts held back
  during the swap and the previous files restored if any rename fails. Either all files are the
  new ones or all are as before.

Two processes never commit into one folder at once: :func:`commit_files` holds an exclusive
``flock`` on the folder itself during the swap (no lock file is left behind), so the folder holds the
whole set of one of them. An input file is read by :func:`read_regular_file`: opened once, without
blocking, refused unless it is a regular file, and read up to a size limit (a FIFO or ``/dev/zero``
given as a config must neither hang the command nor fill its memory).

Errors are ``ValueError`` for a path that cannot be used (an input error, found before any solve)
and ``OSError`` for a write that failed (the previous files are unchanged).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import signal
import stat
import tempfile
import threading
import time
from pathlib import Path

#: Prefix of the staging folder that :func:`commit_files` creates beside the targets.
STAGING_PREFIX = ".prbcas-staging-"
#: Longest name :func:`tempfile.mkdtemp` gives the staging folder (prefix + 8 random characters).
_STAGING_NAME_LENGTH = len(STAGING_PREFIX) + 8


#: Longest a commit waits for another process's commit into the same folder (seconds).
LOCK_TIMEOUT = 120.0


class InputFileError(ValueError):
    """An input file that cannot be read: missing, not a regular file, unreadable or too large.

    ``missing`` is True when the path names no file.
    """

    def __init__(self, message: str, missing: bool = False):
        super().__init__(message)
        self.missing = missing


def read_regular_file(path, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file at ``path``, opened once and read up to ``limit`` bytes.

    The file is opened with ``O_NONBLOCK`` (so a FIFO cannot hang the open) and checked with
    ``fstat`` on the open descriptor (so the file checked is the file read): a FIFO, a device such as
    ``/dev/zero``, a socket or a directory is refused before anything is read, and a file longer
    than ``limit`` bytes is refused after reading at most ``limit + 1`` bytes.

    Parameters
    ----------
    path : str or Path
    limit : int
        Largest size accepted, in bytes.
    what : str
        What the file is ("config file", "model file", ...), for the messages.

    Raises
    ------
    InputFileError
        A ValueError whose one-line message names the file and what is wrong.
    """
    shown = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputFileError(f"{shown}: no such {what}", missing=True) from None
    except IsADirectoryError:
        raise InputFileError(f"{shown}: is a directory, expected a {what}") from None
    except OSError as exc:
        raise InputFileError(f"{shown}: cannot read the {what}: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise InputFileError(f"{shown}: is a directory, expected a {what}")
        if not stat.S_ISREG(mode):
            kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a device" if stat.S_ISCHR(mode)
                    or stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode) else "not a regular file")
            raise InputFileError(f"{shown}: is {kind}; the {what} must be a regular file")
        os.set_blocking(fd, True)
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise InputFileError(f"{shown}: cannot read the {what}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if size > limit:
        raise InputFileError(f"{shown}: the {what} is larger than {limit} bytes")
    return b"".join(chunks)


@contextlib.contextmanager
def folder_lock(folder, timeout: float | None = None):
    """Hold an exclusive ``flock`` on ``folder`` (an existing directory) while the block runs.

    Another process committing into the same folder waits (up to ``timeout`` seconds, by default
    :data:`LOCK_TIMEOUT`, then ``OSError``), so two commands never interleave their files. A file
    system without ``flock`` (some network mounts) gives no lock rather than an error.
    """
    fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0))
    timeout = LOCK_TIMEOUT if timeout is None else timeout
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise OSError(errno.EBUSY, f"another prbcas command has been writing into {folder} for "
                                               f"{timeout:g} s") from None
                time.sleep(0.05)
            except OSError as exc:
                if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL):
                    break
                raise
        yield
    finally:
        os.close(fd)  # releases the lock


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_and_sync(path: str, data: bytes) -> None:
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.chmod(path, 0o666 & ~_umask())
    size = os.stat(path).st_size
    if size != len(data):  # a write that the OS cut short without an error
        raise OSError(errno.EIO, f"{path} holds {size} of {len(data)} bytes after writing")


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then os.replace)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        _write_and_sync(tmp, data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


# -- checks before any work --------------------------------------------------------------------------
def _limit(folder: Path, name: str, default: int) -> int:
    try:
        return int(os.pathconf(folder, name))
    except (OSError, ValueError):
        return default


def check_output_dir(out_dir, names=()) -> Path:
    """Check, without creating anything, that files ``names`` can be written into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        The output folder; it and its missing parents are created only when the files are written.
    names : iterable of str
        The file names that will be written there.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        One line naming the path: too long for the file system, an existing non-folder on the way,
        no write permission, or a target that is a folder.
    """
    out = Path(out_dir)
    names = list(names)

    def refuse(why: str):
        shown = str(out) if len(str(out)) <= 120 else str(out)[:60] + "..." + str(out)[-40:]
        raise ValueError(f"output directory {shown!r} is not writable: {why}")

    absolute = Path(os.path.abspath(out))
    # The nearest existing ancestor (each step can itself fail: a component too long, a loop, ...).
    existing = absolute
    try:
        while not existing.exists():
            existing = existing.parent
    except OSError as exc:
        refuse(exc.strerror or str(exc))
    if not existing.is_dir():
        refuse("it exists and is not a directory" if existing == absolute
               else f"{str(existing)[-80:]!r} is not a directory")
    name_max = _limit(existing, "PC_NAME_MAX", 255)
    path_max = _limit(existing, "PC_PATH_MAX", 4096)
    for part in absolute.parts[1:]:
        if len(os.fsencode(part)) > name_max:
            refuse(f"a path component is {len(os.fsencode(part))} bytes long; at most {name_max} allowed")
    longest = max((len(os.fsencode(n)) for n in names), default=0) + _STAGING_NAME_LENGTH + 2
    if len(os.fsencode(str(absolute))) + longest >= path_max:
        refuse(f"the path is {len(os.fsencode(str(absolute)))} bytes long; the files written in it need "
               f"paths shorter than {path_max} bytes (PATH_MAX), so at most {path_max - longest - 1} allowed")
    if not os.access(existing, os.W_OK | os.X_OK):
        refuse(f"{str(existing)[-80:]!r} is not writable")
    try:  # access() can be wrong (read-only mounts, ACLs): create and remove a probe
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".prbcas-write-check.", suffix=".tmp")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        refuse(exc.strerror or str(exc))
    for name in names:
        target = absolute / name
        if (target.exists() or target.is_symlink()) and not target.is_file():
            raise ValueError(f"output file {str(target)[-100:]!r} exists and is not a regular file (a directory?); "
                             "remove it or choose another output directory")
    return out


# -- staged, all-or-nothing writes ---------------------------------------------------------------------
@contextlib.contextmanager
def _interrupts_held():
    """Hold SIGINT/SIGTERM/SIGHUP back for a short critical section (main thread, POSIX only)."""
    held = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP} if hasattr(signal, "pthread_sigmask") else set()
    if not held or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _sync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def commit_files(out_dir, files: dict, verify=None, remove=()) -> dict:
    """Write ``files`` into ``out_dir`` all together, or leave everything as it was.

    Parameters
    ----------
    out_dir : str or Path
        Destination folder, created (with its parents) if needed; created folders are removed again
        if the write fails.
    files : dict of str → bytes or callable
        File name → its bytes, or a callable ``write(path)`` that creates the file at ``path``
        (for writers such as ``casadi.Function.save`` that take a path).
    verify : callable, optional
        ``verify(name, path)`` raising an exception if the staged file ``path`` is not usable
        (for example, a reload). Called for every file before anything is replaced.
    remove : iterable of str, or callable
        Names of files in ``out_dir`` that belong to the same output but are not written this time
        (a stale file of a previous, larger export): removed in the same all-or-nothing swap. A
        callable ``remove(out_dir)`` returning them is called while the folder is locked.

    Returns
    -------
    dict of str → Path
        The final paths, in the order of ``files``.

    Raises
    ------
    OSError
        If any file could not be written or verified, or a rename failed; nothing is changed then.
    """
    out = Path(out_dir)
    created = []
    probe = Path(os.path.abspath(out))
    while not probe.exists():
        created.append(probe)
        probe = probe.parent
    staging = None
    try:
        out.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=out, prefix=STAGING_PREFIX))
        for name, content in files.items():
            path = staging / name
            if callable(content):
                content(str(path))
                if not path.is_file() or path.stat().st_size == 0:
                    raise OSError(errno.EIO, f"writing {name} produced no file")
            else:
                _write_and_sync(str(path), bytes(content))
            if verify is not None:
                try:
                    verify(name, path)
                except OSError:
                    raise
                except Exception as exc:
                    raise OSError(errno.EIO, f"{name} is incomplete after writing (disk full or file-size "
                                             f"limit?): {' '.join(str(exc).split())[:200]}") from None
        with folder_lock(out):  # the stale files are listed under the lock: another commit may just have ended
            stale = list(remove(out) if callable(remove) else remove)
            _swap(out, staging, list(files), [n for n in stale if n not in files])
        _sync_dir(out)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        for folder in created:  # deepest first: only the folders this call created, if still empty
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    shutil.rmtree(staging, ignore_errors=True)
    return {name: out / name for name in files}


def _swap(out: Path, staging: Path, names: list, stale: list) -> None:
    """Move the staged files over the targets (and stale ones away); undo every step on failure."""
    backup = staging / ".previous"
    backup.mkdir()
    done = []  # (name, had_previous)
    with _interrupts_held():
        try:
            for name in stale:
                if (out / name).is_file():
                    os.replace(out / name, backup / name)
                    done.append((name, True, False))
            for name in names:
                had = (out / name).is_file()
                if had:
                    try:
                        os.link(out / name, backup / name)
                    except OSError:  # no hard links on this file system: move it aside instead
                        os.replace(out / name, backup / name)
                os.replace(staging / name, out / name)
                done.append((name, had, True))
        except BaseException:
            for name, had, new in reversed(done):
                with contextlib.suppress(OSError):
                    if had:
                        os.replace(backup / name, out / name)
                    elif new:
                        os.unlink(out / name)
            raise
