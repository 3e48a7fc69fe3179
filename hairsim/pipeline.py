"""A run as the command line and the sweeps do it: simulate (``runner``), then render the
frames and the video (``render``) when the run completed and rendering is on, and write
DIR/sim.usdc (``usd``) when ``[output] usd`` is on; last, DIR/report.html (``report``)
for a completed or diverged run when ``[output] report`` and ``opts.report`` (``hairsim run``;
sweep runs write none) are on, the folder still locked."""

from __future__ import annotations

import time

from . import runner
from .errors import OutputError


def run_and_render(scene_path, opts: runner.RunOptions) -> runner.RunResult:
    result = runner.run(scene_path, opts)
    if not (result.render or result.usd):
        return _report(result)
    status, files, error, render_s = "failed", [], None, None
    t0 = time.perf_counter()
    try:
        if result.render:
            from . import render

            cfg = result.scene.spec
            files = render.render_run(result.out, result.scene, cfg["render"], cfg["output"], result.video,
                                      frames=result.frames, write=result.writer.write)
            render_s = time.perf_counter() - t0
        if result.usd:  # DIR/sim.usdc ([output] usd), with the folder still locked
            from . import usd

            files = files + usd.export_run(result.out, result.scene, result.frames, write=result.writer.write)
        status = "completed"
    except KeyboardInterrupt as exc:
        status, error = "interrupted", exc
    except OutputError as exc:
        status, error = "io_error", exc
    finally:
        if result.render and render_s is None:
            render_s = time.perf_counter() - t0
        runner.finish_render(result, files, render_s, status, error)
    return _report(result)


def _report(result: runner.RunResult) -> runner.RunResult:
    """The last stage: DIR/report.html of a completed or diverged run (``hairsim.report``),
    then the run folder is released."""
    if not (result.report and result.status in ("completed", "diverged")):  # none, or the render stage failed
        result.writer.folder.close()  # idempotent: already released unless a report was due
        return result
    status, files, error = "failed", [], None
    try:
        from . import report

        files = [report.write(result.writer.folder, result.summary)]
        status = result.status
    except KeyboardInterrupt as exc:
        status, error = "interrupted", exc
    except OutputError as exc:
        status, error = "io_error", exc
    finally:
        runner.finish_report(result, files, status, error)
    return result
