"""The one way every command writes a file: whole or not at all, and never through a planted link.

Every writer of the package (run, export-model, plan, plot, replay, render, regression, validate,
sweep) goes through this module; it uses the standard library alone.

The rules:

- **Folders.** An output folder is opened once, as a descriptor, and every file of the command is
  made relative to that descriptor (`openat`). Its last component must be a real folder: a
  symbolic link there is refused (`O_NOFOLLOW`), and so is one at every folder the command makes
  inside it (DIR/runs/RUN_ID of a sweep, DIR/CASE of the regression suite). The folders above the
  one named are the caller's own layout and are followed. The folder of a single output file
  (`-o out/scene.xml`) is followed too: only the file's own name is the command's.
- **Files.** A file is written to a new temporary beside it, `.NAME.<random>.partial`, created with
  `O_CREAT | O_EXCL | O_NOFOLLOW`, so a name planted in advance (a file, a link, a FIFO) is never
  opened: another random name is drawn. When it is whole the temporary is fsynced, renamed over
  NAME (a rename replaces a link at NAME; the link's target is untouched), and the folder is
  fsynced, so after a crash NAME is the old file or the new one, never half of either.
- **Writers that want a path** (ffmpeg, Rerun's file sink) get one inside a new private folder
  (mode 0700, a fresh random name, `.NAME.<random>.partial/NAME`); the file is renamed out of it
  when whole, and the private folder is removed whatever happens.
- **Appends and locks** (the sweep's write-ahead log, `.lock`, `.sweep.lock`) open their file with
  `O_NOFOLLOW | O_NONBLOCK` and take nothing but a regular file: a link, a FIFO or a device there
  is refused, so a lock can never create or truncate a file elsewhere.

Errors are `uuvtransport.errors.OutputError` (the folder or file cannot be used: bad input, exit 2)
or `WriteFailed` (a write that failed midway, e.g. a full disk: exit 1), each naming the path.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import secrets
import shutil
import stat
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from uuvtransport.errors import OutputError, WriteFailed
from uuvtransport.signals import shielded

__all__ = [
    "AtomicFile",
    "OutFolder",
    "PrivatePath",
    "atomic_file",
    "private_path",
    "read_regular",
    "write_bytes",
    "write_text",
]

_TRIES = 64  # fresh names drawn before giving up on a folder (each draw is 48 random bits)
_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC


def _temp_name(name: str, attempt: int) -> str:  # noqa: ARG001 - a test plants at attempt 0's name
    """The name of a temporary for NAME: `.NAME.<48 random bits>.partial` (a module function, so that
    a test can plant a link at the very name a writer will try first)."""
    return f".{name}.{secrets.token_hex(6)}.partial"


def _reason(exc: OSError) -> str:
    return exc.strerror or exc.__class__.__name__


def _write_failed(path: Path, exc: OSError) -> WriteFailed:
    """`WriteFailed` naming the file; its `strerror` is the cause's (e.g. "No space left on device")."""
    out = WriteFailed(f"{path}: could not be written ({_reason(exc)})")
    out.strerror = _reason(exc)
    return out


def _is_link_error(exc: OSError) -> bool:
    # O_NOFOLLOW on a symbolic link: ELOOP (Linux), EMLINK (FreeBSD), EFTYPE (NetBSD)
    return exc.errno in (errno.ELOOP, errno.EMLINK, getattr(errno, "EFTYPE", -1))


class OutFolder:
    """An output folder held open as a descriptor; every file in it is made through that descriptor.

    Args:
        path: the folder.
        create: make it (and missing folders above it) if it does not exist.
        follow: follow a symbolic link at the folder's own name (True only for the folder of a
            single output file, which is the caller's layout, not the command's).
        root: a folder above `path` (or `path` itself): every component from `root` down to `path`,
            `root` included, must be a real folder, made here if missing (a sweep's DIR/runs/RUN_ID
            below DIR). Default: `path` alone is checked.
        what: what the folder is for, in the messages ("the run's files").
        in_the_way: the whole message when a file is in the way (default: from `what`).

    Raises:
        OutputError: an empty path, a file in the way, a symbolic link at a checked component, or a
            folder that cannot be opened or made.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        create: bool = True,
        follow: bool = False,
        root: str | Path | None = None,
        what: str = "the output",
        in_the_way: str | None = None,
    ) -> None:
        self.fd = -1
        if str(path) == "":
            raise OutputError(f"'': expected a folder for {what}, got an empty path")
        self.path = Path(path)
        self._what = what
        self._in_the_way = (
            in_the_way or f"{self.path}: expected a folder for {what}, but a file is in the way"
        )
        if root is None or Path(root) == self.path:
            self.fd = self._open_top(self.path, create, follow)
            return
        top = Path(root)
        try:
            below = self.path.relative_to(top).parts
        except ValueError:
            raise ValueError(f"{self.path} is not below {top}") from None
        fd = self._open_top(top, create, follow)
        try:
            here = top
            for part in below:
                here = here / part
                fd = self._open_child(fd, part, here, create, close_parent=True)
        except BaseException:
            os.close(fd)
            raise
        self.fd = fd

    # -------------------------------------------------------------------------------- opening

    def _refuse_link(self, p: Path) -> OutputError:
        return OutputError(
            f"{p}: a symbolic link; expected a real folder for {self._what} (links are not followed)"
        )

    def _open_top(self, p: Path, create: bool, follow: bool) -> int:
        name = p.name
        if follow or name in ("", ".", ".."):  # "/", ".", "..": never a link
            if create:
                self._makedirs(p)
            try:
                return os.open(p, _DIR_FLAGS)
            except FileNotFoundError:
                raise OutputError(f"{p}: no such folder") from None
            except NotADirectoryError:
                raise OutputError(self._in_the_way) from None
            except OSError as exc:
                raise OutputError(f"{p}: cannot use this folder ({_reason(exc)})") from None
        parent = p.parent
        if create:
            self._makedirs(parent)
        try:
            pfd = os.open(parent, _DIR_FLAGS)
        except FileNotFoundError:
            raise OutputError(f"{parent}: no such folder") from None
        except NotADirectoryError:
            raise OutputError(self._in_the_way) from None
        except OSError as exc:
            raise OutputError(f"{parent}: cannot use this folder ({_reason(exc)})") from None
        return self._open_child(pfd, name, p, create, close_parent=True)

    def _makedirs(self, p: Path) -> None:
        try:
            p.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            if p.is_symlink() and p.is_dir():
                return  # the caller's own link to a folder (followed above the checked names)
            raise OutputError(self._in_the_way) from None
        except OSError as exc:
            raise OutputError(f"{p}: cannot make this folder ({_reason(exc)})") from None

    def _open_child(self, pfd: int, name: str, p: Path, create: bool, *, close_parent: bool) -> int:
        try:
            if create:
                try:
                    os.mkdir(name, 0o777, dir_fd=pfd)
                except FileExistsError:
                    pass
            try:
                return os.open(name, _DIR_FLAGS | os.O_NOFOLLOW, dir_fd=pfd)
            except OSError as exc:
                if _is_link_error(exc):
                    raise self._refuse_link(p) from None
                if exc.errno == errno.ENOTDIR:
                    st = os.stat(name, dir_fd=pfd, follow_symlinks=False)
                    if stat.S_ISLNK(st.st_mode):
                        raise self._refuse_link(p) from None
                    raise OutputError(self._in_the_way) from None
                if exc.errno == errno.ENOENT:
                    raise OutputError(f"{p}: no such folder") from None
                raise OutputError(f"{p}: cannot use this folder ({_reason(exc)})") from None
        except OSError as exc:
            if isinstance(exc, OutputError):
                raise
            raise OutputError(f"{p}: cannot make this folder ({_reason(exc)})") from None
        finally:
            if close_parent:
                os.close(pfd)

    def sub(self, name: str, *, create: bool = True, what: str | None = None) -> OutFolder:
        """A folder inside this one (one component, never a link), made if missing."""
        _one_name(name)
        child = OutFolder.__new__(OutFolder)
        child.path = self.path / name
        child._what = what or self._what
        child._in_the_way = f"{child.path}: expected a folder for {child._what}, but a file is in the way"
        child.fd = -1
        child.fd = child._open_child(self.fd, name, child.path, create, close_parent=False)
        return child

    # ---------------------------------------------------------------------------------- files

    def atomic(self, name: str, *, fsync: bool = True) -> AtomicFile:
        """A new temporary for NAME, opened for writing (binary); `commit()` puts it in place."""
        return AtomicFile(self, name, fsync=fsync)

    def write_bytes(self, name: str, data: bytes, *, fsync: bool = True) -> Path:
        """NAME holds `data`, atomically; its path."""
        with self.atomic(name, fsync=fsync) as f:
            f.write(data)
        return self.path / name

    def write_text(self, name: str, text: str, *, fsync: bool = True) -> Path:
        """NAME holds `text` (UTF-8), atomically; its path."""
        return self.write_bytes(name, text.encode("utf-8"), fsync=fsync)

    def open_append(self, name: str) -> int:
        """A descriptor appending to NAME (made if missing; readable too): a regular file, never a link."""
        return self._open_regular(name, os.O_RDWR | os.O_APPEND | os.O_CREAT, "append to")

    def lock(self, name: str, busy: str) -> int:
        """Take the exclusive lock on NAME (made if missing; a regular file, never a link); its descriptor.

        The lock goes with the descriptor: closing it, or the process dying, lets it go.

        Raises:
            OutputError: `busy` when another process holds it; or NAME cannot be a lock file.
        """
        fd = self._open_regular(name, os.O_RDWR | os.O_CREAT, "lock")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputError(busy) from None
        except OSError as exc:
            os.close(fd)
            raise OutputError(f"{self.path / name}: cannot lock ({_reason(exc)})") from None
        return fd

    def _open_regular(self, name: str, flags: int, verb: str) -> int:
        _one_name(name)
        p = self.path / name
        try:
            fd = os.open(name, flags | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o666, dir_fd=self.fd)
        except OSError as exc:
            if _is_link_error(exc):
                raise OutputError(
                    f"{p}: a symbolic link; expected a regular file to {verb} (not followed)"
                ) from None
            if isinstance(exc, PermissionError):
                raise OutputError(f"{self.path}: cannot write into this folder ({_reason(exc)})") from None
            raise OutputError(f"{p}: cannot {verb} this file ({_reason(exc)})") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise OutputError(f"{p}: expected a regular file to {verb}, got a folder, device or pipe")
        os.set_blocking(fd, True)
        return fd

    def read_bytes(self, name: str, limit: int | None = None) -> bytes | None:
        """NAME's bytes (None if there is none); a link, FIFO or device there is refused."""
        _one_name(name)
        p = self.path / name
        try:
            fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, dir_fd=self.fd)
        except FileNotFoundError:
            return None
        except OSError as exc:
            if _is_link_error(exc):
                raise OutputError(
                    f"{p}: a symbolic link; expected the folder's own file (not followed)"
                ) from None
            raise OutputError(f"{p}: cannot read ({_reason(exc)})") from None
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise OutputError(f"{p}: expected a regular file, got a folder, device or pipe")
            os.set_blocking(fd, True)
            return f.read() if limit is None else f.read(limit)

    def is_link(self, name: str) -> bool:
        """Whether NAME here is a symbolic link."""
        try:
            return stat.S_ISLNK(os.stat(name, dir_fd=self.fd, follow_symlinks=False).st_mode)
        except FileNotFoundError:
            return False

    def unlink(self, name: str) -> None:
        """Remove NAME if it is there (a link is removed, never its target)."""
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name, dir_fd=self.fd)

    def sync(self) -> None:
        """fsync the folder (its entries: a rename made here survives a crash)."""
        with contextlib.suppress(OSError):  # some file systems cannot sync a folder; the data is synced
            os.fsync(self.fd)

    def _rename_in(self, tmp: str, name: str) -> None:
        try:
            os.rename(tmp, name, src_dir_fd=self.fd, dst_dir_fd=self.fd)
        except IsADirectoryError:
            raise OutputError(f"{self.path / name}: expected a file path, got a folder") from None

    # -------------------------------------------------------------------------------- closing

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def __enter__(self) -> OutFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


def _one_name(name: str) -> None:
    if not name or "/" in name or name in (".", ".."):
        raise ValueError(f"expected one file name, got {name!r}")


def _exclusive(folder: OutFolder, name: str, make: Callable[[str], Any]) -> tuple[str, Any]:
    """`make(tmp)` on a new name `.NAME.<random>.partial` that nothing held before; (tmp, its value)."""
    for attempt in range(_TRIES):
        tmp = _temp_name(name, attempt)
        try:
            return tmp, make(tmp)
        except FileExistsError:
            continue  # planted or taken: draw again (O_EXCL never opens what is there)
        except OSError as exc:
            raise OutputError(f"{folder.path}: cannot write into this folder ({_reason(exc)})") from None
    raise OutputError(f"{folder.path}: cannot make a temporary file for {name} ({_TRIES} names taken)")


class _Pending:
    """What AtomicFile and PrivatePath share: commit once, whole or not at all, under `shielded`;
    discard once; a context manager that commits on a normal exit and discards on an exception.
    A subclass sets `final` and `_done = False` and gives `_commit` and `_remove`."""

    final: Path
    _done: bool

    def commit(self) -> Path:
        """Put the file in place (see the subclass); the final path.

        Raises:
            WriteFailed: the data could not be put in place whole (what was written is removed).
        """
        if self._done:
            return self.final
        with shielded():  # put in place whole, or removed: never cut in two by a stop signal
            return self._commit()

    def _commit(self) -> Path:
        raise NotImplementedError

    def _remove(self) -> None:
        raise NotImplementedError

    @property
    def done(self) -> bool:
        """Whether it was committed or discarded."""
        return self._done

    def discard(self) -> None:
        """Remove what was written; the final name stays as it was."""
        if not self._done:
            self._done = True
            with shielded():
                self._remove()

    def __exit__(self, exc_type: Any, *rest: object) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


class AtomicFile(_Pending):
    """A file written to a new exclusive temporary and renamed into place when whole.

    A context manager: the body writes to it (it is a binary file object); a normal exit commits,
    an exception discards. `commit()` and `discard()` may also be called directly.

    Attributes:
        folder: where it goes; name: its final name; path: the temporary's path (for messages).
    """

    def __init__(self, folder: OutFolder, name: str, *, fsync: bool = True) -> None:
        _one_name(name)
        self.folder, self.name, self._fsync = folder, name, fsync
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
        with shielded():  # a stop signal never leaves a temporary without its owner
            self._tmp, fd = _exclusive(folder, name, lambda t: os.open(t, flags, 0o666, dir_fd=folder.fd))
            self.file: IO[bytes] = os.fdopen(fd, "wb")
        self.path = folder.path / self._tmp
        self.final = folder.path / name
        self._done = False

    def write(self, data: bytes) -> int:
        return self.file.write(data)

    def _commit(self) -> Path:
        """Flush, fsync and rename over the final name, then fsync the folder."""
        self._done = True
        try:
            self.file.flush()
            if self._fsync:
                os.fsync(self.file.fileno())
            self.file.close()
            self.folder._rename_in(self._tmp, self.name)
        except OSError as exc:
            self._remove()
            if isinstance(exc, OutputError):
                raise
            raise _write_failed(self.final, exc) from None
        except BaseException:
            self._remove()
            raise
        if self._fsync:
            self.folder.sync()
        return self.final

    def _remove(self) -> None:
        """Close and remove the temporary."""
        with contextlib.suppress(OSError):
            self.file.close()
        self.folder.unlink(self._tmp)

    def __enter__(self) -> IO[bytes]:
        return self.file


class PrivatePath(_Pending):
    """A path for a writer that opens files by name (ffmpeg, Rerun): `.NAME.<random>.partial/NAME`.

    The private folder is new (made with `mkdir`, which never follows or reuses what is there) and
    only its owner may enter it (mode 0700), so nothing can be planted at the path it hands out.
    `commit()` renames the file out over NAME in the output folder; `discard()` (or a failure)
    removes the private folder and everything in it.
    """

    def __init__(self, folder: OutFolder, name: str, *, fsync: bool = True) -> None:
        _one_name(name)
        self.folder, self.name, self._fsync = folder, name, fsync
        with shielded():
            self._dir, _ = _exclusive(folder, name, lambda t: os.mkdir(t, 0o700, dir_fd=folder.fd))
        self.path = folder.path / self._dir / name
        self.final = folder.path / name
        self._done = False

    def _commit(self) -> Path:
        """Put the written file in place (fsynced); WriteFailed where the writer left no regular file
        at `path`."""
        self._done = True
        try:
            dfd = os.open(self._dir, _DIR_FLAGS | os.O_NOFOLLOW, dir_fd=self.folder.fd)
            try:
                fd = os.open(
                    self.name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, dir_fd=dfd
                )
                try:
                    if not stat.S_ISREG(os.fstat(fd).st_mode):
                        raise WriteFailed(f"{self.final}: the writer left no regular file")
                    if self._fsync:
                        os.fsync(fd)
                finally:
                    os.close(fd)
                os.rename(self.name, self.name, src_dir_fd=dfd, dst_dir_fd=self.folder.fd)
            finally:
                os.close(dfd)
        except IsADirectoryError:
            self._remove()
            raise OutputError(f"{self.final}: expected a file path, got a folder") from None
        except OSError as exc:
            self._remove()
            if isinstance(exc, OutputError):
                raise
            raise _write_failed(self.final, exc) from None
        self._remove()
        if self._fsync:
            self.folder.sync()
        return self.final

    def _remove(self) -> None:
        """Remove the private folder and what the writer left in it."""
        with contextlib.suppress(OSError):
            # the private folder is ours alone (0700, a fresh name): removing what is in it is safe
            shutil.rmtree(self._dir, dir_fd=self.folder.fd)

    def __enter__(self) -> Path:
        return self.path


# ------------------------------------------------------------------------- single output files


class _FileIn:
    """An `AtomicFile` or `PrivatePath` that also owns (and closes) its folder."""

    def __init__(self, inner: AtomicFile | PrivatePath, folder: OutFolder) -> None:
        self.inner, self._folder = inner, folder

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def commit(self) -> Path:
        try:
            return self.inner.commit()
        finally:
            self._folder.close()

    def discard(self) -> None:
        try:
            self.inner.discard()
        finally:
            self._folder.close()

    def __enter__(self) -> Any:
        return self.inner.__enter__()

    def __exit__(self, exc_type: Any, *rest: object) -> None:
        try:
            self.inner.__exit__(exc_type, *rest)
        finally:
            self._folder.close()


def _file_folder(path: Path) -> OutFolder:
    # the folder of a single output file is the caller's layout (followed); the file's name is ours
    return OutFolder(path.parent, follow=True, what=f"{path.name}")


def atomic_file(path: str | Path, *, fsync: bool = True) -> Any:
    """An `AtomicFile` for one output file (its folder made if missing); commit or use as a context."""
    p = Path(path)
    folder = _file_folder(p)
    try:
        return _FileIn(AtomicFile(folder, p.name, fsync=fsync), folder)
    except BaseException:
        folder.close()
        raise


def private_path(path: str | Path, *, fsync: bool = True) -> Any:
    """A `PrivatePath` for one output file written by a program that opens it by name."""
    p = Path(path)
    folder = _file_folder(p)
    try:
        return _FileIn(PrivatePath(folder, p.name, fsync=fsync), folder)
    except BaseException:
        folder.close()
        raise


def write_bytes(path: str | Path, data: bytes, *, fsync: bool = True) -> Path:
    """One output file holds `data`, atomically (see the module's rules); its path."""
    with atomic_file(path, fsync=fsync) as f:
        f.write(data)
    return Path(path)


def write_text(path: str | Path, text: str, *, fsync: bool = True) -> Path:
    """One output file holds `text` (UTF-8), atomically; its path."""
    return write_bytes(path, text.encode("utf-8"), fsync=fsync)


def read_regular(path: str | Path, limit: int) -> bytes:
    """A small input file's bytes: a regular file of at most `limit` bytes (FIFOs and devices refused).

    Raises:
        FileNotFoundError: there is none.
        ValueError: not a regular file, or larger than `limit` (the message says which).
        OSError: it cannot be read.
    """
    st = os.stat(path)  # stat, not open: opening a FIFO would block
    if not stat.S_ISREG(st.st_mode):
        raise ValueError("expected a regular file (not a folder, device or pipe)")
    if st.st_size > limit:
        raise ValueError(f"expected a file of at most {limit} bytes, got {st.st_size}")
    with open(path, "rb") as f:
        raw = f.read(limit + 1)  # bounded even if it grows after the stat
    if len(raw) > limit:
        raise ValueError(f"expected a file of at most {limit} bytes")
    return raw
