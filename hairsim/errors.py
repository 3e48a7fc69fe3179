"""One exception type per domain; each carries what it is about.

Library code raises these; only :mod:`hairsim.cli` turns them into a one-line message
and an exit code.
"""

from __future__ import annotations


class HairsimError(Exception):
    """Base class of every error hairsim raises on purpose."""


class MeshError(HairsimError):
    """A mesh file cannot be read or is not a valid spring network.

    ``path`` is the file, ``problem`` what is wrong with it.
    """

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class SceneError(HairsimError):
    """A scene file or scene value is invalid. ``where`` names the file and key."""

    def __init__(self, where: str, problem: str):
        self.where = where
        self.problem = problem
        super().__init__(f"{where}: {problem}")


class SimulationDiverged(HairsimError):
    """The state became non-finite or unbounded.

    Attributes
    ----------
    t : float
        Simulated time of the failed check [s].
    frame : int
        Index of the frame that could not be completed.
    worst : list of (int, float)
        The worst particles (index, speed [m/s]); inf/nan speeds come first.
    stable_dt : float or None
        The estimated largest stable substep for explicit integrators [s].
    suggestion : str
        A suggested fix.
    """

    def __init__(self, t, frame, worst, stable_dt, suggestion, reason="non-finite state"):
        self.t = float(t)
        self.frame = int(frame)
        self.worst = list(worst)
        self.stable_dt = stable_dt
        self.suggestion = suggestion
        self.reason = reason
        worst_txt = ", ".join(f"#{i} (speed {s:.3g} m/s)" for i, s in self.worst)
        dt_txt = f"; estimated stable dt {stable_dt:.3g} s" if stable_dt else ""
        super().__init__(
            f"simulation diverged ({reason}) at t = {self.t:.6g} s in frame {self.frame}; "
            f"worst particles: {worst_txt}{dt_txt}. {suggestion}"
        )


class OutputError(HairsimError):
    """Writing or reading a run's files failed (full disk, permissions, a folder that
    turned into a symlink). ``path`` is the file, ``reason`` the OS error; the CLI
    exits 4 and the frames written before stay valid."""

    def __init__(self, path, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like an interrupt (the CLI exits 143)."""
