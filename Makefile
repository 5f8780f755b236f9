# Set-up and the two README commands: `make demo` (main job on the synthetic data) and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
RUN    ?= runs/demo

.PHONY: demo test install clean paper-quick

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[train,test,bench]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/topics-data synthetic --out $(RUN)/data --train 300 --val 100 --height 256 --width 512 --seed 0 --overwrite
	$(BIN)/topics-data stats $(RUN)/data --json $(RUN)/data-stats.json
	$(BIN)/topics-train --data $(RUN)/data --out $(RUN)/topics-14-1 --protocol 14-1 --taxonomy h6 \
		--epochs-base 40 --epochs-incremental 16 --json $(RUN)/topics-14-1.json
	$(BIN)/topics-export $(RUN)/topics-14-1/step5.pt -o $(RUN)/topics-14-1.onnx --data $(RUN)/data
	$(BIN)/topics-infer $(RUN)/data/leftImg8bit/val --recursive --model $(RUN)/topics-14-1.onnx --out $(RUN)/predictions
	$(BIN)/topics-bench $(RUN)/topics-14-1.onnx --json $(RUN)/bench.json

test: $(STAMP)
	$(BIN)/python -m pytest -q

paper-quick: $(STAMP)
	$(BIN)/python benchmarks/paper_tables.py --out runs/paper-quick --quick

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
