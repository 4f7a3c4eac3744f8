# resect: every target installs what it needs into .venv itself.
VENV    := .venv
PY      := $(VENV)/bin/python
PIP     := $(VENV)/bin/pip
STAMP   := $(VENV)/.deps-installed
CARGO   ?= cargo

.PHONY: demo test develop lint rust-test py-test fmt clean

$(STAMP): requirements-dev.txt
	python3 -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -r requirements-dev.txt
	touch $(STAMP)

# Build the extension in release mode and install the package into .venv.
develop: $(STAMP)
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin develop --release --quiet

demo: develop
	$(VENV)/bin/resect demo
	$(VENV)/bin/resect report examples/crane-monitoring

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --release -- -D warnings

rust-test:
	$(CARGO) test -p resect-core --release

py-test: develop
	$(PY) -m pytest

test: lint rust-test py-test

fmt:
	$(CARGO) fmt --all

clean:
	rm -rf $(VENV) target
