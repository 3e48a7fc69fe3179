"""A run as the command line and the sweeps do it: simulate (``runner``), then render the
frames and the video (``render``) when the run completed and rendering is on."""

from __future__ import annotations

import time

from . import runner
from .errors import OutputError


def run_and_render(scene_path, opts: runner.RunOptions) -> runner.RunResult:
    result = runner.run(scene_path, opts)
    if not result.render:
        return result
    status, files, error = "failed", [], None
    t0 = time.perf_counter()
    try:
        from . import render

        cfg = result.scene.spec
        files = render.render_run(result.out, result.scene, cfg["render"], cfg["output"], result.video,
                                  frames=result.frames, write=result.writer.write)
        status = "completed"
    except KeyboardInterrupt as exc:
        status, error = "interrupted", exc
    except OutputError as exc:
        status, error = "io_error", exc
    finally:
        runner.finish_render(result, files, time.perf_counter() - t0, status, error)
    return result
