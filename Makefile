# Two commands from a fresh clone: `make demo` (the main job) and `make test`.
# Each creates .venv and installs the project into it when missing.
PY := $(shell for c in python3.12 $$(ls -d $$HOME/.pyenv/versions/3.12*/bin/python3.12 2>/dev/null) python3; do \
        $$c -c 'import sys, venv; assert sys.version_info >= (3, 11)' >/dev/null 2>&1 && { echo $$c; break; }; done)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: demo test test-all figures clean

$(STAMP): pyproject.toml
	@test -n "$(PY)" || { echo "no Python >= 3.11 found" >&2; exit 2; }
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -m planning.library  # steady map and compiled planner into the disk cache
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/screw-rover demo --out $(OUT)

figures: $(STAMP)
	$(BIN)/screw-rover figures --out $(OUT)/figures

test: $(STAMP)
	$(BIN)/python -m pytest

test-all: $(STAMP)
	$(BIN)/python -m pytest -m "" 

clean:
	rm -rf $(VENV) $(OUT)
