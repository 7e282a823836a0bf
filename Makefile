# bistiff: every target creates .venv when absent and installs from the lock, so a fresh clone needs nothing else.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= runs
export MPLBACKEND := Agg

.PHONY: reproduce test bench lint docs mutate clean chromium cc

$(STAMP): pyproject.toml requirements.lock
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

reproduce: $(STAMP)
	$(VENV)/bin/bistiff reproduce --out $(OUT)

test: $(STAMP) chromium cc
	$(PY) -m pytest -q -n 2 -p no:cacheprovider tests --summary-json build/test-summary.json

# the report's browser test needs a headless Chromium: Debian's package, installed when missing (as root)
chromium:
	@command -v chromium >/dev/null 2>&1 || { apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium >/dev/null; }

# compiled CasADi functions (bistiff.nlp.compiled; their tests, the compiled MPC) need a C compiler: Debian's gcc
cc:
	@command -v cc >/dev/null 2>&1 || { apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends gcc libc6-dev >/dev/null; }

bench: $(STAMP) cc
	$(PY) -m pip install -q --disable-pip-version-check -r requirements-bench.lock
	$(PY) -m benchmarks.run --out $(OUT)/bench $(if $(ONLY),--only $(ONLY))

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks examples tools
	$(VENV)/bin/mypy

docs: $(STAMP)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements-docs.lock
	$(VENV)/bin/mkdocs build --strict

mutate: $(STAMP)  # not in CI: hours on two cores; resumable (build/mutate); scores in docs/testing.md
	$(PY) -m pip install -q --disable-pip-version-check -r requirements-mutate.lock
	$(PY) -m tools.mutate $(MUTATE_ARGS)

clean:
	rm -rf $(VENV) $(OUT) build src/*.egg-info
