# vidcolor: every target sets up what it needs (a venv in .venv) and then runs.
#   make demo   train briefly on the bundled (or ../shared) video, then track, score and draw pictures
#   make test   install and run the default test suite (what CI runs)
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
VIDCOLOR := $(VENV)/bin/vidcolor
ARGS ?=
# make bench runs bench_stream on short 720p videos (15 s and 60 s at 10 fps); the script's own defaults are the
# issue's 1- and 5-minute videos at 30 fps (about an hour here): make bench BENCH_STREAM_ARGS=
BENCH_STREAM_ARGS ?= --minutes 0.25 1 --fps 10

.PHONY: install browser test test-all train eval demo bench results clean

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch first and pinned: this spec resolves to the CPU wheel; anything else pulls a CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	# onnx: the ONNX export and runtime; external: the ResNet-18 (transformers) that tests embedder=module;
	# app: gradio for `vidcolor app`
	$(PY) -m pip install -q -e '.[test,cluster,tensorboard,onnx,external,app]'
	touch $@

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
	rm -rf outputs multirun bench_results .pytest_cache
