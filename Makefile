# resect: every target installs what it needs into .venv itself.
VENV    := .venv
PY      := $(VENV)/bin/python
PIP     := $(VENV)/bin/pip
STAMP   := $(VENV)/.deps-installed
DEMO_STAMP := $(VENV)/.demo-deps-installed
CARGO   ?= cargo

.PHONY: demo test develop develop-demo lint rust-test py-test docs wheel fuzz fmt clean

$(PY):
	python3 -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

# The demo's set: maturin, numpy, matplotlib (requirements-demo.txt).
$(DEMO_STAMP): requirements-demo.txt | $(PY)
	$(PIP) install --quiet -r requirements-demo.txt
	touch $(DEMO_STAMP)

# The full dev stack for the tests and the docs (requirements-dev.txt, which includes the demo's set).
$(STAMP): requirements-dev.txt requirements-demo.txt | $(PY)
	$(PIP) install --quiet -r requirements-dev.txt
	touch $(STAMP) $(DEMO_STAMP)

# Build the extension in release mode and install the package into .venv. maturin develop hands every
# Requires-Dist of the package to pip, the extras' ones too (marked `extra == "test"` and so on), and pip logs
# "Ignoring ...: markers 'extra == ...' don't match your environment" for each of them; PIP_QUIET=1 leaves pip's
# warnings and errors only.
MATURIN_DEVELOP = VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH PIP_QUIET=1 \
	$(VENV)/bin/maturin develop --release --quiet --features test-panic

develop: $(STAMP)
	$(MATURIN_DEVELOP)

# The same build with the demo's set only.
develop-demo: $(DEMO_STAMP)
	$(MATURIN_DEVELOP)

demo: develop-demo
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

# The user guide and API reference (warnings are errors), with the Rust reference under site/rust/.
docs: develop
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict
	$(CARGO) doc -p resect-core --no-deps
	rm -rf site/rust && cp -r $${CARGO_TARGET_DIR:-target}/doc site/rust

# An abi3 wheel (release profile, LTO) in dist/ for $(MANYLINUX) (glibc 2.28 or newer): maturin builds it for that
# tag and checks its symbols, `auditwheel show` must report it manylinux-compliant (tests/wheel_audit.py prints its
# verdict), and it is installed into a clean venv and smoke-tested there.
MANYLINUX ?= manylinux_2_28
wheel: $(STAMP)
	rm -rf dist
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin build --release --quiet \
	  --compatibility $(MANYLINUX) --auditwheel check --out dist
	$(PY) tests/wheel_audit.py $(VENV)/bin/auditwheel dist/*.whl
	rm -rf dist/venv && python3 -m venv dist/venv
	dist/venv/bin/pip install --quiet dist/*.whl
	cd dist && venv/bin/python ../tests/wheel_smoke.py

# libFuzzer on every target for FUZZ_SECONDS each (not part of `make test`, which runs the seeded smoke run). The
# corpus of each target is kept in the repository (fuzz/corpus/<target>/) and grows from run to run; after each run
# it is minimized (`cargo fuzz cmin`) so that it stays small. An input that crashes a target is written to
# fuzz/regressions/<target>/ (read by the smoke run of `make test` too, so the test suite fails until it is fixed),
# the other targets still run, and `make fuzz` fails at the end. Inputs are at most FUZZ_MAX_LEN bytes, in the run
# and in the minimized corpus: a body reads at most 823 bytes (pnp), 974 (gpnp), 372 (camera_models) and 2,453
# (ransac with 30 points of raw floats; of tame numbers they take 833).
FUZZ_SECONDS ?= 600
FUZZ_MAX_LEN ?= 2048
FUZZ_TARGETS := pnp gpnp ransac camera_models
FUZZ_ENV = RUSTC_BOOTSTRAP=1 PATH=$(abspath .tools/bin):$$PATH
fuzz:
	test -x .tools/bin/cargo-fuzz || $(CARGO) install cargo-fuzz --locked --root .tools
	status=0; \
	for t in $(FUZZ_TARGETS); do \
	  mkdir -p fuzz/corpus/$$t fuzz/regressions/$$t; \
	  $(FUZZ_ENV) $(CARGO) fuzz run $$t $(abspath fuzz/corpus)/$$t $(abspath fuzz/regressions)/$$t -- \
	    -max_total_time=$(FUZZ_SECONDS) -max_len=$(FUZZ_MAX_LEN) -artifact_prefix=$(abspath fuzz/regressions)/$$t/ \
	    || status=1; \
	  $(FUZZ_ENV) $(CARGO) fuzz cmin $$t $(abspath fuzz/corpus)/$$t -- -max_len=$(FUZZ_MAX_LEN) || status=1; \
	done; \
	exit $$status

fmt:
	$(CARGO) fmt --all

clean:
	rm -rf $(VENV) target site dist
