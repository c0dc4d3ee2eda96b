# Everything a fresh machine needs: `make demo` and `make test` create .venv when missing,
# from requirements.lock: the exact versions the suite last passed with (`make lock`
# refreshes it on purpose), so a dependency's new release cannot break them.
PY      := .venv/bin/python
VENV_OK := .venv/.installed
LOCK    := requirements.lock
LATEST  := .venv-latest/bin/python

.PHONY: demo test test-portable test-slow test-latest lock mutate lint bench browser clean-venv

$(VENV_OK): pyproject.toml $(LOCK)
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --quiet "$$(grep '^pip==' $(LOCK))"
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -r $(LOCK)
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(VENV_OK)

demo: $(VENV_OK)
	.venv/bin/lvstab demo

test: $(VENV_OK) browser
	.venv/bin/ruff check .
	$(PY) -m pytest -q -n 2 --dist loadgroup --durations=15

# The numerical tests again under forced CPU kernels (scripts/test_portable.py): this
# machine standing in for others, since BLAS, LAPACK and vector loops pick theirs by CPU.
test-portable: $(VENV_OK)
	$(PY) scripts/test_portable.py

# Headless Chromium (Debian's package) renders the report in the tests.
browser:
	@command -v chromium >/dev/null || { \
	  if [ "$$(id -u)" = 0 ]; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	  else echo "chromium missing: sudo apt-get install chromium (the report test needs it)"; fi; }

# The suite in a fresh environment with the newest releases pyproject.toml allows (not
# the lock): what next month's lock would hold. Not part of .ci/run (an install of its own).
test-latest: browser
	rm -rf .venv-latest
	python3 -m venv .venv-latest
	$(LATEST) -m pip install --quiet --upgrade pip
	$(LATEST) -m pip install --quiet torch==2.13.0
	$(LATEST) -m pip install --quiet -e ".[dev]"
	$(LATEST) -m pytest -q -n 2 --dist loadgroup -p no:cacheprovider

# Refresh requirements.lock on purpose: the newest releases, only if the suite passes in them.
lock: test-latest
	$(LATEST) scripts/write_lock.py $(LATEST)

test-slow: $(VENV_OK)
	$(PY) -m pytest -q -m slow

# Plausible bugs put in one at a time; every one must fail a test (scripts/mutate.py).
mutate: $(VENV_OK)
	$(PY) scripts/mutate.py

bench: $(VENV_OK)
	$(PY) benchmarks/assembly.py

clean-venv:
	rm -rf .venv .venv-latest
