# Everything a fresh machine needs: `make demo` and `make test` create .venv when missing.
PY      := .venv/bin/python
VENV_OK := .venv/.installed

.PHONY: demo test test-portable test-slow mutate lint bench browser clean-venv

$(VENV_OK): pyproject.toml
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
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

test-slow: $(VENV_OK)
	$(PY) -m pytest -q -m slow

# Plausible bugs put in one at a time; every one must fail a test (scripts/mutate.py).
mutate: $(VENV_OK)
	$(PY) scripts/mutate.py

bench: $(VENV_OK)
	$(PY) benchmarks/assembly.py

clean-venv:
	rm -rf .venv
