# hairsim developer targets. `make demo` and `make test` are the two set-up commands.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

export VTK_DEFAULT_OPENGL_WINDOW ?= vtkEGLRenderWindow

.PHONY: venv demo test test-fast bench clean

venv: $(STAMP)

# Re-install only when the venv is missing or pyproject.toml changed.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,bench]'
	@echo "compiling the demo's kernels (once per install, a few minutes; later runs load them)"
	$(PY) -m hairsim run scenes/demo.toml --frames 1 --no-render --quiet --overwrite --out $(VENV)/warm-up
	rm -rf $(VENV)/warm-up
	touch $(STAMP)

# The default scene: a cloth draping over a ball, rendered to out/demo/video.mp4.
demo: $(STAMP)
	$(PY) -m hairsim run scenes/demo.toml --out out/demo --overwrite

test: $(STAMP)
	$(PY) -m pytest -q

# The fast subset (about a minute once the kernels are cached): everything not marked slow.
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

# Warp and Taichi (the peers) are large wheels that only the benchmarks use: installed
# here, best effort, not by `make venv`.
bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[peers]' || echo "peers (Warp, Taichi) not installed: their rows are skipped"
	$(PY) bench/run_all.py

clean:
	rm -rf $(VENV) out build *.egg-info
