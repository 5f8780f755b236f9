# Set-up and the two README commands: `make demo` (main job on the synthetic data) and `make test` (lint, then the tests).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
RUN    ?= runs/demo

.PHONY: demo test lint install clean paper-quick

# The project requires Python 3.11 (pyproject: requires-python >=3.11,<3.12): check before making the venv.
$(STAMP): pyproject.toml setup.py
	@found=$$($(PYTHON) -c 'import sys; print("Python %d.%d.%d" % sys.version_info[:3])' 2>/dev/null) || found="not a runnable interpreter"; \
	case "$$found" in "Python 3.11."*) ;; *) \
		echo "error: topics needs Python 3.11 but PYTHON=$(PYTHON) is $$found; point PYTHON= at a 3.11 interpreter, e.g. make $(or $(MAKECMDGOALS),install) PYTHON=/usr/bin/python3.11" >&2; \
		exit 1;; esac
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[train,test,bench]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/topics-data synthetic --out $(RUN)/data --train 300 --val 100 --height 256 --width 512 --seed 0 --overwrite
	$(BIN)/topics-data stats $(RUN)/data --json $(RUN)/data-stats.json
	$(BIN)/topics-train --data $(RUN)/data --out $(RUN)/topics-14-1 --protocol 14-1 --taxonomy h6 \
		--epochs-base 24 --epochs-incremental 8 --json $(RUN)/topics-14-1.json
	$(BIN)/topics-export $(RUN)/topics-14-1/step5.pt -o $(RUN)/topics-14-1.onnx --data $(RUN)/data
	$(BIN)/topics-infer $(RUN)/data/leftImg8bit/val --recursive --model $(RUN)/topics-14-1.onnx --out $(RUN)/predictions
	$(BIN)/topics-bench $(RUN)/topics-14-1.onnx --json $(RUN)/bench.json

# ruff (pyflakes, isort, complexity; settings in pyproject.toml), then the whole suite
lint: $(STAMP)
	$(BIN)/ruff check .

test: lint
	$(BIN)/python -m pytest -q

paper-quick: $(STAMP)
	$(BIN)/python benchmarks/paper_tables.py --out runs/paper-quick --quick

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis .ruff_cache
