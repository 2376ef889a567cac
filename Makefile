# The two commands of the quick start. Each creates .venv and installs the
# project with every extra (simulator plots, gain design, tests, RF bus,
# campaigns on Dask) when pyproject.toml is newer than the install.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
EXTRAS := sim,design,test,rf,campaign
OUT ?= runs/demo

.PHONY: demo test test-slow clean

$(PY):
	python3 -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[$(EXTRAS)]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/scarab swarm raft-2x3 --out $(OUT) --speed max

test: $(STAMP)
	$(PY) -m pytest

test-slow: $(STAMP)
	$(PY) -m pytest -m slow

clean:
	rm -rf $(VENV) runs build *.egg-info
