# vidcolor: every target sets up what it needs (a venv in .venv) and then runs.
#   make demo   train briefly on the bundled (or ../shared) video, then track, score and draw pictures
#   make test   install and run the default test suite (what CI runs, after make lint)
#   make lint   ruff over the tree (lint, import order, line length, and its formatter's check) and mypy on the
#               public API; make format applies the formatter
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
VIDCOLOR := $(VENV)/bin/vidcolor
ARGS ?=
# make bench runs bench_stream on short 720p videos (15 s and 60 s at 10 fps); the script's own defaults are the
# issue's 1- and 5-minute videos at 30 fps (about an hour here): make bench BENCH_STREAM_ARGS=
BENCH_STREAM_ARGS ?= --minutes 0.25 1 --fps 10

# the type-checked public surface (pyproject's [tool.mypy]; the package ships py.typed): the API, its errors and
# config, and the modules behind what it returns and takes (the preset, StepTracker, suggest_frames, the command
# bodies of outputs / evaluation.run, the app's door)
TYPED := src/vidcolor/__init__.py src/vidcolor/api.py src/vidcolor/resources.py src/vidcolor/config.py \
	src/vidcolor/errors.py src/vidcolor/outputs.py src/vidcolor/presets.py src/vidcolor/tasks/segments.py \
	src/vidcolor/tasks/annotations.py src/vidcolor/evaluation/run.py src/vidcolor/app/engine.py

.PHONY: install browser lint format test test-all train eval demo bench results clean

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch first and pinned: this spec resolves to the CPU wheel; anything else pulls a CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	# onnx: the ONNX export and runtime; external: the ResNet-18 (transformers) that tests embedder=module;
	# app: gradio for `vidcolor app`; dev: ruff and mypy for `make lint`
	$(PY) -m pip install -q -e '.[test,dev,cluster,tensorboard,onnx,external,app]'
	touch $@

lint: install
	$(VENV)/bin/ruff check src tests scripts setup.py
	$(VENV)/bin/ruff format --check src tests scripts setup.py
	MYPYPATH=src $(VENV)/bin/mypy $(TYPED)

format: install
	$(VENV)/bin/ruff format src tests scripts setup.py

# Debian's chromium + chromium-driver for the app's browser tests (as root with apt-get; else they are skipped)
browser:
	bash scripts/install_browser.sh

test: install browser
	$(PY) -m pytest -q

test-all: install browser
	$(PY) -m pytest -q -m ''

train: install
	$(VIDCOLOR) train $(ARGS)

eval: install
	$(VIDCOLOR) eval $(ARGS)

demo: install
	bash scripts/demo.sh $(ARGS)

bench: install
	$(PY) scripts/bench_data.py
	$(PY) scripts/bench_propagate.py
	$(PY) scripts/bench_metrics.py
	$(PY) scripts/bench_track.py
	$(PY) scripts/bench_stream.py $(BENCH_STREAM_ARGS)

results: install
	bash scripts/results.sh $(ARGS)

clean:
	rm -rf outputs multirun bench_results .pytest_cache .mypy_cache .ruff_cache build
