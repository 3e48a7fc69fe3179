"""A run folder that one process owns and that nothing escapes.

``RunFolder.open(DIR)`` refuses a DIR (or an existing ``mesh/`` or ``frames/`` in it)
that is a symlink, takes an exclusive ``flock`` on ``DIR/.hairsim.lock`` and holds it
until :meth:`RunFolder.close` (or the process ends): a second run, resume or render
into the same folder is refused at once, naming the holder's pid.

Every write goes through the folder: a temporary file created next to its target with
``O_EXCL | O_NOFOLLOW`` relative to a directory descriptor opened with ``O_NOFOLLOW``
(so no symlink inside DIR is ever followed), fsynced, then renamed over the target.
Files are created with mode 0666 filtered by the umask (0644 by default). A failed
write raises :class:`~hairsim.errors.OutputError` naming the path and the OS error.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import itertools
import os
import re
import stat
from pathlib import Path

from .errors import OutputError, SceneError

LOCK = ".hairsim.lock"
#: Sub-folders a run writes into (checked for symlinks when the folder is opened).
SUBDIRS = ("mesh", "frames")

#: Temporary files a killed writer leaves: ours (.NAME.*.tmp) and the video encoder's.
_STALE = re.compile(r"^\.(.+\.tmp|video\..+\.(mp4|gif))$")
_NOFOLLOW_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
_counter = itertools.count()


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class RunFolder:
    """An open, locked run folder (see the module docstring)."""

    def __init__(self, path: Path, root_fd: int, lock_fd: int):
        self.path, self._root, self._lock = Path(path), root_fd, lock_fd
        self._subdirs: dict[str, int] = {}

    @classmethod
    def open(cls, path, create: bool = True) -> "RunFolder":
        """Open (and with ``create``, make) DIR and lock it; every refusal is a
        SceneError naming the folder (exit 2: the folder is unusable before the run)."""
        path = Path(path)
        where = str(path)
        if path.is_symlink():
            raise SceneError(where, "the output folder is a symlink; give the real folder (nothing is written "
                                    "through symlinks)")
        if path.exists() and not path.is_dir():
            raise SceneError(where, "the output path exists and is not a folder")
        try:
            if create:
                path.mkdir(parents=True, exist_ok=True)
            root = os.open(path, _NOFOLLOW_DIR)
        except FileNotFoundError:
            raise SceneError(where, "no such run folder") from None
        except OSError as exc:
            raise SceneError(where, f"cannot use the output folder: {exc.strerror}") from None
        try:
            lock = _take_lock(root, where)
        except BaseException:
            os.close(root)
            raise
        folder = cls(path, root, lock)
        try:
            for sub in SUBDIRS:
                if os.path.islink(path / sub):
                    raise SceneError(f"{path / sub}", "is a symlink inside the run folder; refusing to write "
                                                      "outside it (remove the link)")
                if os.path.exists(path / sub) and not os.path.isdir(path / sub):
                    raise SceneError(f"{path / sub}", "is not a folder; the run writes its files there")
            if not os.access(path, os.W_OK):
                raise SceneError(where, "the output folder is not writable")
        except BaseException:
            folder.close()
            raise
        return folder

    # -- reading ----------------------------------------------------------------
    def names(self) -> list[str]:
        """The entries of DIR, the lock file left out."""
        return sorted(n for n in os.listdir(self._root) if n != LOCK)

    def is_empty(self) -> bool:
        return not self.names()

    def read(self, rel: str) -> bytes | None:
        """A file's bytes, or None when it does not exist (symlinks are not followed)."""
        d, name = self._dir(rel, create=False)
        if d is None:
            return None
        try:
            fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=d)
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise OutputError(self.path / rel, exc.strerror or str(exc)) from None
        with os.fdopen(fd, "rb") as fh:
            return fh.read()

    # -- writing ----------------------------------------------------------------
    def write(self, rel: str, data: bytes) -> None:
        """Replace ``DIR/rel`` with ``data`` atomically (readers see the old or the new
        file, never a part)."""
        d, name = self._dir(rel, create=True)
        tmp = f".{name}.{os.getpid()}.{next(_counter)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666, dir_fd=d)
            try:
                _write_all(fd, data)
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, name, src_dir_fd=d, dst_dir_fd=d)
        except OSError as exc:
            _unlink_quietly(tmp, d)
            raise OutputError(self.path / rel, exc.strerror or str(exc)) from None
        except BaseException:
            _unlink_quietly(tmp, d)
            raise

    def overwrite(self, rel: str, data: bytes) -> None:
        """Rewrite an existing file in place (truncate, write, fsync): the fallback when
        the disk is too full for a temporary copy, since the file's own blocks are freed
        first. Not atomic; used only for a summary that would otherwise stay stale."""
        self._in_place(rel, os.O_WRONLY, lambda fd: (os.ftruncate(fd, 0), _write_all(fd, data)))

    def append(self, rel: str, data: bytes) -> None:
        """Append ``data`` to ``DIR/rel`` and fsync it (the journal's commit point)."""
        self._in_place(rel, os.O_WRONLY | os.O_CREAT | os.O_APPEND, lambda fd: _write_all(fd, data), create=True)

    def truncate(self, rel: str, size: int) -> None:
        self._in_place(rel, os.O_WRONLY, lambda fd: os.ftruncate(fd, size))

    def _in_place(self, rel: str, flags: int, change, create: bool = False) -> None:
        """Open ``rel`` (never through a symlink or a hard link), ``change(fd)``, fsync."""
        d, name = self._dir(rel, create=create)
        if d is None:
            raise OutputError(self.path / rel, "No such file or directory")
        try:
            fd = os.open(name, flags | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666, dir_fd=d)
            try:
                _own_file(fd, self.path / rel)
                change(fd)
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            raise OutputError(self.path / rel, exc.strerror or str(exc)) from None

    def remove(self, rel: str) -> None:
        """Delete a regular file of the folder (never through a symlink, never the lock,
        never a folder; missing is fine)."""
        d, name = self._dir(rel, create=False)
        if d is None or rel == LOCK:
            return
        try:
            if stat.S_ISDIR(os.stat(name, dir_fd=d, follow_symlinks=False).st_mode):
                return
        except OSError:
            return
        try:
            os.unlink(name, dir_fd=d)  # a symlink itself is removed, never its target
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise OutputError(self.path / rel, exc.strerror or str(exc)) from None

    def remove_empty_subdirs(self) -> None:
        for sub in SUBDIRS:
            try:
                os.rmdir(sub, dir_fd=self._root)
                self._close_subdir(sub)
            except OSError:
                pass

    def remove_stale_temps(self) -> list[str]:
        """Delete temporary files a killed process left (``.NAME.*.tmp``); this folder
        is locked, so no other writer owns them."""
        removed = []
        for sub in ("",) + SUBDIRS:
            d, _ = self._dir(f"{sub}/x" if sub else "x", create=False)
            if d is None:
                continue
            for name in os.listdir(d):
                if _STALE.match(name):
                    _unlink_quietly(name, d)
                    removed.append(f"{sub}/{name}" if sub else name)
        return removed

    def close(self) -> None:
        for sub in list(self._subdirs):
            self._close_subdir(sub)
        for fd in (self._lock, self._root):
            if fd is not None:
                os.close(fd)
        self._lock = self._root = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- internals ----------------------------------------------------------------
    def _dir(self, rel: str, create: bool):
        """(directory fd, file name) for ``rel`` = NAME or SUB/NAME; (None, name) when
        SUB does not exist and ``create`` is false."""
        if not run_path(rel):
            raise OutputError(self.path / rel, "not a run-folder path")
        parts = rel.split("/")
        if len(parts) == 1:
            return self._root, parts[0]
        sub, name = parts
        if sub not in self._subdirs:
            try:
                self._subdirs[sub] = os.open(sub, _NOFOLLOW_DIR, dir_fd=self._root)
            except FileNotFoundError:
                if not create:
                    return None, name
                try:
                    os.mkdir(sub, 0o777, dir_fd=self._root)
                    self._subdirs[sub] = os.open(sub, _NOFOLLOW_DIR, dir_fd=self._root)
                except OSError as exc:
                    raise OutputError(self.path / sub, exc.strerror or str(exc)) from None
            except OSError as exc:
                reason = "is a symlink or not a folder" if exc.errno in (errno.ELOOP, errno.ENOTDIR) else exc.strerror
                raise OutputError(self.path / sub, reason) from None
        return self._subdirs[sub], name

    def _close_subdir(self, sub: str) -> None:
        fd = self._subdirs.pop(sub, None)
        if fd is not None:
            os.close(fd)


def run_path(rel) -> bool:
    """A name a run writes: NAME, or SUB/NAME with SUB one of ``SUBDIRS`` (no empty,
    '.' or '..' part, no backslash): what the folder, the journal and --overwrite accept."""
    parts = rel.split("/") if isinstance(rel, str) else []
    return (1 <= len(parts) <= 2 and all(p not in ("", ".", "..") and "\\" not in p for p in parts)
            and (len(parts) == 1 or parts[0] in SUBDIRS))


def _take_lock(root: int, where: str) -> int:
    try:
        fd = os.open(LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666, dir_fd=root)
    except OSError as exc:
        raise SceneError(where, f"cannot lock the output folder: {exc.strerror}") from None
    try:
        _own_file(fd, where)
    except OutputError:
        os.close(fd)
        raise SceneError(where, f"{LOCK} is not a plain file of this folder (a hard link?); remove it") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        raise SceneError(where, f"the folder is in use by another hairsim process (pid {holder}); wait for it "
                                "or choose another --out") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def _own_file(fd: int, where) -> None:
    """Refuse to write into a file that is not a regular file with one link: a hard link
    would carry the write outside the folder."""
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
        raise OutputError(where, "is not a plain file of the run folder (a hard link or a special file)")


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _unlink_quietly(name: str, dir_fd: int) -> None:
    try:
        os.unlink(name, dir_fd=dir_fd)
    except OSError:
        pass
