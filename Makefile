# sphfem: every target builds .venv from nothing when it is missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test verify run bench clean-venv

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e '.[test]'
	touch $(STAMP)

# Test cases are small (a few thousand particles): one numba thread per test process avoids
# the parallel start-up cost that dominates there; the two cores go to two pytest-xdist workers
# instead (TEST_WORKERS=1 for a serial run). --dist loadfile keeps a test file, and so its
# module-scoped fixtures (one physics run shared by several tests), on one worker.
TEST_WORKERS ?= 2
test: $(STAMP)
	NUMBA_NUM_THREADS=$${NUMBA_NUM_THREADS:-1} $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile tests

# Options pass through ARGS, e.g. make verify ARGS="--quick" or ARGS="--case dike_dry".
verify: $(STAMP)
	$(PY) -m verification verify $(ARGS)

# A dike of your own (docs/case_file.md): make run CASE=my_dike.toml [ARGS="--out DIR --jobs 1"].
run: $(STAMP)
	@test -n "$(CASE)" || { echo 'usage: make run CASE=path/to/case.toml [ARGS="--out DIR"]' >&2; exit 2; }
	$(PY) -m verification run "$(CASE)" $(ARGS)

bench: $(STAMP)
	$(PY) -m verification bench $(ARGS)

clean-venv:
	rm -rf $(VENV)
