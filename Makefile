# Quickstart: `make demo` and `make test`; each sets up .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT := out

.PHONY: bench-sweep reproduce-quick setup demo test bench verify verify-all clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# libcosimpy (tests/test_masters.py) comes as prebuilt wheels; where pip finds none for the machine,
	# install without it, and those tests skip saying why
	$(BIN)/python -m pip install --quiet -e '.[test,masters]' || $(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/hoverfmu build --out $(OUT)/fmus
	$(BIN)/hoverfmu run --species hawkmoth --controller es --objective z2 --w0 0.2 --t-end 10 \
		--fmu-dir $(OUT)/fmus --plot --out $(OUT)/demo
	@echo "demo: $(OUT)/demo/trace.csv, $(OUT)/demo/summary.json, $(OUT)/demo/plot.png"

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_cosim.py

bench-sweep: $(STAMP)
	$(BIN)/python benchmarks/bench_sweep.py

verify: $(STAMP)
	$(BIN)/hoverfmu verify --all

verify-all: $(STAMP)
	$(BIN)/python benchmarks/accuracy.py

clean:
	rm -rf $(OUT) .pytest_cache

reproduce-quick: $(STAMP)
	$(BIN)/hoverfmu reproduce --quick --out $(OUT)/report
	mkdir -p docs/report-quick && cp $(OUT)/report/*.md $(OUT)/report/*.html $(OUT)/report/*.json $(OUT)/report/*.png docs/report-quick/
