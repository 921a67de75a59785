# polyshade: `make render` renders every scene in scenes/ into out/, `make test` runs the tests
# (the gate), `make test-fast` most of them in under a minute (the edit loop).
# Both create the virtual environment .venv and install what they need on first use.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
# setuptools warns of every editable install in a box of asterisks ("Editable installation"):
# a warning, filtered by its text, so that a new warning of setuptools still shows
PIP := PYTHONWARNINGS="ignore:Editable installation:UserWarning" $(BIN)/python -m pip
SOURCES := pyproject.toml $(shell find polyshade_cli -name "*.py")
# scenes/batch.toml is a manifest for polyshade batch, not a scene
SCENES := $(filter-out scenes/batch.toml,$(wildcard scenes/*.toml))
RENDERS := $(patsubst scenes/%.toml,out/%.png,$(SCENES))

.PHONY: render test test-fast golden bench study reliability lint clean docs
.DELETE_ON_ERROR:

render: $(RENDERS)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(PIP) install --quiet -e .
	touch $@

# The package's bytecode, compiled whenever a source changes: where PYTHONDONTWRITEBYTECODE is
# set Python never writes it, and would compile every module again at every start.
$(VENV)/.compiled: $(SOURCES) $(VENV)/.installed
	$(BIN)/python -m compileall -q polyshade_cli
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed
	$(PIP) install --quiet -e '.[test]'
	touch $@

out:
	mkdir -p out

# Each render writes out/SCENE.d, the meshes and material files it read (--depfile), which
# make reads back: an image is made again when its scene, a file it read or the code changes.
out/%.png: scenes/%.toml $(SOURCES) $(VENV)/.compiled | out
	$(BIN)/polyshade render $< -o $@ --depfile out/$*.d --quiet

-include $(RENDERS:.png=.d)

# The gate: lint, then every test; the 15 slowest, and one line of how many were skipped and
# why (the tests of ../shared/meshes, without that folder beside the repository).
test: $(VENV)/.installed-test $(VENV)/.compiled
	$(BIN)/ruff check .
	$(BIN)/python -m pytest --durations=15

# The edit loop: the same without the tests marked slow (long renders, several fresh
# interpreters) and with a tenth of the property tests' examples; stops at the first failure.
test-fast: $(VENV)/.installed-test $(VENV)/.compiled
	$(BIN)/ruff check .
	HYPOTHESIS_PROFILE=fast $(BIN)/python -m pytest -m "not slow" -x --durations=5

# The golden images of tests/cli/test_golden.py made again, when a change of them is meant.
golden: $(VENV)/.compiled
	cd tests && ../$(BIN)/python -m golden.make_golden

# make bench BASE=REV adds the A/B section: this tree against commit REV, interleaved.
bench: $(VENV)/.compiled
	$(BIN)/python benchmarks/bench.py $(if $(BASE),--base $(BASE))

$(VENV)/.installed-study: $(VENV)/.installed
	$(PIP) install --quiet -e '.[study]'
	touch $@

# Speed against accuracy on analytic scenes: docs/study/ (results.csv and the pictures).
study: $(VENV)/.installed-study $(VENV)/.compiled
	$(BIN)/polyshade study -o docs/study

# docs/reliability.md: the outcome of every input class of tests/reliability.py.
reliability: $(VENV)/.installed-test
	$(BIN)/python tests/reliability.py

lint: $(VENV)/.installed-test
	$(BIN)/ruff check .

clean:
	rm -rf out .pytest_cache scenes/out/batch scenes/.batch.toml.polyshade-record.json \
		scenes/.batch.toml.polyshade-record.lock

# Pictures and generated pages in the docs, each made by a command anyone can rerun.
docs: docs/methods.png docs/still-life.png docs/data-channels.md docs/cli.md

# docs/cli.md: every command and option, from the settings schema and the commands.
docs/cli.md: docs/make_cli_reference.py $(SOURCES) $(VENV)/.compiled
	$(BIN)/python docs/make_cli_reference.py

docs/methods.png: docs/make_methods_picture.py scenes/meshes/torus.ply $(SOURCES) $(VENV)/.compiled
	$(BIN)/python docs/make_methods_picture.py

# The study's chart again from its results.csv, without measuring again (make study does).
docs/study/speed-vs-accuracy.png: docs/make_study_plots.py docs/study/results.csv polyshade_cli/study/plots.py $(VENV)/.installed-study $(VENV)/.compiled
	$(BIN)/python docs/make_study_plots.py

docs/data-channels.md: docs/make_data_channels.py scenes/still-life.toml $(SOURCES) $(VENV)/.compiled
	$(BIN)/python docs/make_data_channels.py

docs/still-life.png: scenes/still-life.toml $(wildcard scenes/meshes/*) $(SOURCES) $(VENV)/.compiled
	$(BIN)/polyshade render $< -o $@ --quiet
