# Everything a fresh machine needs: `make demo` and `make test` create .venv when missing.
PY      := .venv/bin/python
VENV_OK := .venv/.installed

.PHONY: demo test test-slow lint bench clean-venv

$(VENV_OK): pyproject.toml
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(VENV_OK)

demo: $(VENV_OK)
	.venv/bin/lvstab demo

test: $(VENV_OK)
	.venv/bin/ruff check .
	$(PY) -m pytest -q

test-slow: $(VENV_OK)
	$(PY) -m pytest -q -m slow

bench: $(VENV_OK)
	$(PY) benchmarks/assembly.py

clean-venv:
	rm -rf .venv
