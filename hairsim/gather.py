"""The files a sweep's worker sends back (``hairsim sweep --gather``), written by the
client: only inside the run's own folder, and atomically.

A worker's reply names its files by their paths relative to the run folder. The client
does not trust those names: an absolute path, an empty, ``.`` or ``..`` part, a
backslash or a NUL refuses the whole run before anything is written, and no folder or
file is created through a symbolic link. So a cluster can fill ``DIR/runs/<id>/`` with
whatever it likes, but cannot write anywhere else through ``--gather``.
"""

from __future__ import annotations

import os
import shutil
import uuid
from pathlib import Path, PurePosixPath


def replace_dir(src: Path, dst: Path) -> None:
    """Put folder ``src`` at ``dst`` in one rename; an older ``dst`` is moved aside first
    and deleted after, so a reader sees either the old run or the new one, never a mix."""
    old = None
    if dst.exists() or dst.is_symlink():
        old = dst.with_name(f".old-{dst.name}-{uuid.uuid4().hex[:8]}")
        os.replace(dst, old)
    os.replace(src, dst)
    if old is not None:
        if old.is_symlink():
            old.unlink()
        else:
            shutil.rmtree(old, ignore_errors=True)


def file_name(rel) -> PurePosixPath:
    """A gathered file's name as a relative path that stays inside its run folder;
    ValueError for anything else."""
    if not isinstance(rel, str) or not rel or "\0" in rel or "\\" in rel:
        raise ValueError(f"refused gathered file {rel!r}: not a relative file name")
    if rel.startswith("/") or any(part in ("", ".", "..") for part in rel.split("/")):
        raise ValueError(f"refused gathered file {rel!r}: it would be outside the run folder")
    return PurePosixPath(rel)


def _folder(root: Path, rel: str, parts) -> Path:
    """Create the folders ``parts`` under ``root``, none of them through a symbolic link."""
    folder = root
    for part in parts:
        folder = folder / part
        if folder.is_symlink():
            raise ValueError(f"refused gathered file {rel!r}: {part!r} is a symbolic link")
        folder.mkdir(exist_ok=True)
    real = folder.resolve()
    if real != root.resolve() and root.resolve() not in real.parents:
        raise ValueError(f"refused gathered file {rel!r}: it would be outside the run folder")
    return folder


def write_gathered(files: dict, target: Path) -> None:
    """Write a run's ``files`` ({relative name: bytes}) into a new private folder next to
    ``target``, then rename it onto ``target`` (``replace_dir``). Every name is checked
    (``file_name``) before anything is written; ValueError when one is refused (nothing
    is left behind), OSError when the files cannot be written."""
    names = {rel: file_name(rel) for rel in files}
    if not all(isinstance(data, (bytes, bytearray)) for data in files.values()):
        raise ValueError("refused gathered files: their contents must be bytes")
    tmp = target.with_name(f".tmp-{target.name}-{uuid.uuid4().hex[:8]}")
    tmp.mkdir(parents=True)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_BINARY", 0)
    try:
        for rel, name in names.items():
            folder = _folder(tmp, rel, name.parts[:-1])
            with os.fdopen(os.open(folder / name.name, flags, 0o644), "wb") as fh:
                fh.write(files[rel])
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    replace_dir(tmp, target)
