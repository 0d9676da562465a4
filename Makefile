# sievepack: every target installs what it needs (LIGGGHTS from Debian, Python packages into .venv).
# Re-running is quick: the venv is rebuilt only when pyproject.toml changes.

PYTHON  ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
SUDO    := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
JOBS    ?= 1
export MPLBACKEND := Agg

.PHONY: setup solver test test-cluster demo bench clean-runs study-accuracy study-batch study-count study-height study-ratio \
        study-gsd study-impact study-rolling paper study-count-bed study-height-bed study-interval \
        study-ratio-n1000 study-ratio-n2000 study-ratio-n10000 study-ratio-n20000
SCALE   ?= full

setup: $(STAMP) solver

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[test]'
	@touch $@

# LIGGGHTS 3.8 from Debian; paraview is only a recommendation, so leave it out.
solver:
	@command -v liggghts >/dev/null 2>&1 || { \
	  echo "installing LIGGGHTS (Debian package liggghts)"; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends liggghts >/dev/null; }
	@command -v liggghts >/dev/null 2>&1 || { echo "liggghts is still missing after apt-get" >&2; exit 1; }

# The tests' files go to tmpfs where the machine has one: this machine's ext4 is mounted with
# `discard`, where the suite's thousands of small dumps and their deletion cost seconds of wall time
# (docs/benchmarks.md, The test suite). One directory per clone, which pytest clears at each start.
TEST_TMP := $(shell d=/dev/shm; [ -d $$d ] && [ -w $$d ] && echo --basetemp=$$d/sievepack-tests-$$(echo '$(CURDIR)' | md5sum | cut -c1-8))

test: setup
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup $(TEST_TMP)

# The Slurm path on a real single-node Slurm (tests/cluster/slurm-up.sh installs and starts it; the
# tests skip, saying why, where it cannot start). `make test` runs these too.
test-cluster: setup
	$(BIN)/python -m pytest -q tests/cluster

demo: setup
	$(BIN)/python -m sievepack.studies.demo

bench: setup
	$(BIN)/python -m sievepack.studies.bench

clean-runs:
	@echo "runs/ holds results; remove them by hand if you mean it: rm -r runs/NAME"

# What accuracy costs in time, on three specimens (studies/accuracy.toml): docs/accuracy.md. Finished runs
# are reused, so an interrupted study resumes; SCALE=quick runs the whole pipeline in a few minutes.
study-accuracy: setup
	$(BIN)/python -m sievepack.studies.accuracy --scale $(SCALE) --jobs $(JOBS)

# Rolling resistance against porosity, coordination and order, both engines: docs/rolling.md. Runs are
# recorded in docs/rolling-runs.json as they finish, so a study cut short resumes, on any clone.
study-rolling: setup
	$(BIN)/python -m sievepack.studies.rolling --scale $(SCALE) --jobs $(JOBS)

# One run's core-porosity interval against eight seeds of three specimens: docs/interval.md (docs/metrics.md,
# The interval). Records in docs/interval-runs.json; `--reanalyze` measures this machine's runs again.
study-interval: setup
	$(BIN)/python -m sievepack.studies.interval --scale $(SCALE) --jobs $(JOBS)

# The impact check against measured peak overlaps: docs/impact.md (README, Impact check).
study-impact: setup
	$(BIN)/python -m sievepack.studies.impact --jobs $(JOBS)

# Paper studies: `make study-batch SCALE=quick JOBS=2`; finished points are reused on a rerun.
study-batch study-count study-count-bed study-height study-height-bed study-ratio study-ratio-n1000 study-ratio-n2000 \
  study-ratio-n10000 study-ratio-n20000 study-gsd: setup
	$(BIN)/sievepack study studies/$(@:study-%=%).toml --scale $(SCALE) --jobs $(JOBS)

# All studies, then one report in docs/paper[-quick]/: `make paper SCALE=quick JOBS=2` runs end to end
# in minutes; the full scale takes hours (README, Studies). A failed point does not stop the others.
paper: setup
	-$(MAKE) -k --no-print-directory study-batch study-count study-count-bed study-height study-height-bed study-ratio \
	  study-ratio-n1000 study-ratio-n2000 study-ratio-n10000 study-ratio-n20000 study-gsd SCALE=$(SCALE) JOBS=$(JOBS)
	$(BIN)/sievepack paper --scale $(SCALE)
