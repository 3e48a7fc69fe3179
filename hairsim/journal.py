"""The run's journal, ``DIR/journal.jsonl``: the one commit point per frame.

Line 1 is the run's header (what ``summary.json`` holds besides the frames: scene and
its sha256, versions, integrator, the run's flags). Every later line commits one frame:
its summary row and the files written for it, each with its size and sha256. A frame
counts as written once its line is appended and fsynced; its files are written before
the line and the checkpoint after it. A kill at any instant therefore leaves the
checkpoint at the journal's last frame or the one before, and ``summary.json``,
``sim.pvd`` and the ``files`` list can always be rebuilt from the journal.
``recover`` does that for ``--resume`` and verifies every file it relies on.
"""

from __future__ import annotations

import json
import math

from .errors import SceneError
from .output import json_line
from .rundir import RunFolder, digest, run_path

JOURNAL = "journal.jsonl"


class Journal:
    """The header and the committed frames of a run (rows[k] is frame k's summary row)."""

    def __init__(self, folder: RunFolder, header: dict):
        self.folder, self.header = folder, header
        self.rows: list[dict] = []
        self.frame_files: list[dict] = []  # per frame: {rel: [size, sha256]}
        self._ends: list[int] = []  # byte offset after each frame's line
        self._size = 0

    @classmethod
    def start(cls, folder: RunFolder, header: dict) -> "Journal":
        journal = cls(folder, header)
        line = json_line({"header": header})
        folder.write(JOURNAL, line)
        journal._size = len(line)
        return journal

    def commit(self, frame: int, row: dict, files: dict) -> None:
        """Append frame ``frame``'s line; ``files`` maps rel path -> bytes written."""
        if frame != len(self.rows):
            raise ValueError(f"frame {frame} committed after {len(self.rows) - 1}")
        record = {rel: [len(data), digest(data)] for rel, data in files.items()}
        line = json_line({"frame": frame, "row": row, "files": record})
        self.folder.append(JOURNAL, line)
        self._size += len(line)
        self.rows.append(row)
        self.frame_files.append(record)
        self._ends.append(self._size)

    def files(self) -> set[str]:
        return {rel for record in self.frame_files for rel in record}

    # -- --resume ---------------------------------------------------------------
    @classmethod
    def read(cls, folder: RunFolder) -> "Journal":
        """The committed lines of DIR's journal; a torn last line (a kill inside the
        append) is dropped, anything else malformed refuses the folder."""
        where = str(folder.path / JOURNAL)
        data = folder.read(JOURNAL)
        if data is None:
            raise SceneError(str(folder.path), "nothing to resume: no journal.jsonl from a previous hairsim run")
        lines = data.split(b"\n")
        complete = lines[:-1]  # the part after the last newline is torn (or empty)
        try:
            header = json.loads(complete[0])["header"]
            if not isinstance(header, dict):
                raise ValueError
        except (IndexError, ValueError, KeyError, TypeError):
            raise SceneError(where, "the journal has no header line; the folder is not a resumable run") from None
        journal = cls(folder, header)
        journal._size = len(complete[0]) + 1
        for number, raw in enumerate(complete[1:], start=2):
            try:
                entry = json.loads(raw)
                frame, row, files = entry["frame"], entry["row"], entry["files"]
                ok = (type(frame) is int and frame == len(journal.rows) and _row_ok(row, journal.rows)
                      and isinstance(files, dict) and all(_file_ok(rel, v) for rel, v in files.items()))
            except (ValueError, KeyError, TypeError):
                ok = False
            if not ok:
                raise SceneError(where, f"line {number} is not frame {len(journal.rows)}'s record; the folder was "
                                        "modified (start again with --overwrite)")
            journal._size += len(raw) + 1
            journal.rows.append(row)
            journal.frame_files.append(files)
            journal._ends.append(journal._size)
        return journal

    def rewind(self, frame: int) -> None:
        """Keep frames 0..frame (the checkpoint's), dropping later lines from the file."""
        del self.rows[frame + 1:], self.frame_files[frame + 1:], self._ends[frame + 1:]
        self._size = self._ends[frame]
        self.folder.truncate(JOURNAL, self._size)

    def verify(self) -> None:
        """Every file a committed frame wrote is there with its size and sha256."""
        for frame, record in enumerate(self.frame_files):
            for rel, (size, sha) in record.items():
                data = self.folder.read(rel)
                if data is None:
                    raise SceneError(str(self.folder.path / rel), f"frame {frame}'s file is missing; cannot resume "
                                                                  "(start again with --overwrite)")
                if len(data) != size or digest(data) != sha:
                    raise SceneError(str(self.folder.path / rel), f"frame {frame}'s file was changed since it was "
                                                                  "written; cannot resume (start again with --overwrite)")


#: A summary row's numbers (None where a solver reports nothing, as in frame 0).
_ROW_NUMBERS = ("kinetic", "potential", "max_speed", "max_strain", "wall_s")
_ROW_COUNTS = ("substeps",)


def _row_ok(row, rows: list) -> bool:
    """A frame's row as the runner writes it: finite numbers, whole counts, and a time
    after the previous frame's (frame 0 at t >= 0)."""
    if not isinstance(row, dict):
        return False
    t = row.get("t")
    if type(t) not in (int, float) or not math.isfinite(t) or t < 0 or (rows and not t > rows[-1]["t"]):
        return False
    numbers = all(type(row.get(k)) in (int, float) and math.isfinite(row[k]) for k in _ROW_NUMBERS)
    return numbers and all(type(row.get(k)) is int and row[k] >= 0 for k in _ROW_COUNTS)


def _file_ok(rel, record) -> bool:
    return (run_path(rel) and isinstance(record, list) and len(record) == 2 and type(record[0]) is int
            and isinstance(record[1], str))

