"""`make bench`: run every benchmark and rewrite bench/RESULTS.md."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench import (implicit_cost, large_steps, scaling, scenes, self_collision, sweep, throughput,  # noqa: E402
                   under_load, work_precision)


def main():
    throughput.main([])
    implicit_cost.main([])
    large_steps.main([])
    self_collision.main([])
    scaling.main([])
    sweep.main([])
    scenes.main([])
    work_precision.main([])
    under_load.main([])


if __name__ == "__main__":
    main()
