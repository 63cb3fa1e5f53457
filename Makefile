# pellicle: two commands on a fresh machine.
#   make run   build (release) and run the default scene's whole job: both twisted
#              endpoints and the band between them (paths/default.h5 and .png)
#   make test  cargo tests (with the ignored mount tests of tests/faults.rs where
#              this machine can mount a tmpfs) and the Python tests
#   make gallery  the thesis's figures of Ch. 4 and two of shapes without axial symmetry in docs/gallery (about three minutes)
#   make fuzz  every reader on over 10^6 generated inputs (tests/fuzz.rs at
#              200 times the budget of make test; about 30 minutes on the 2-core VM)
#   make test-slurm  a sweep on a single-node Slurm started here (root, Debian's
#              slurm packages; about a minute); .ci/run runs it after make test
# The bundled HDF5 (hdf5-metno, feature `static`) is compiled with cmake, which a
# fresh machine lacks: a project-local virtual environment provides it, together
# with the Python packages of scripts/ and the reader package python/ (pellicle,
# installed editable), and is put first on PATH for every step.

VENV := .venv
PY := $(CURDIR)/$(VENV)/bin/python
export PATH := $(CURDIR)/$(VENV)/bin:$(PATH)
BIN := target/release/pellicle

.PHONY: run test test-slurm fuzz build venv clean gallery

venv: $(VENV)/.installed

$(VENV)/.installed: scripts/requirements.txt python/pyproject.toml
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -r scripts/requirements.txt
	$(VENV)/bin/pip install --quiet -e python
	touch $@

build: venv
	cargo build --release

run: build
	$(BIN) neb configs/default.toml -o paths/default.h5
	$(PY) scripts/plot_path.py paths/default.h5 -o paths/default.png

test: build
	cargo test --release
	@# the tests that need a tmpfs mount (ignored by cargo test): run where
	@# this machine lets us mount one, else said so
	@d=$$(mktemp -d) && if mount -t tmpfs -o size=64k tmpfs $$d 2>/dev/null && umount $$d; then \
	  rmdir $$d; cargo test --release --test faults -- --ignored; \
	else rmdir $$d; echo "make test: no tmpfs mount here (needs root): the full-disk and read-only tests of tests/faults.rs stay ignored"; fi
	PELLICLE_BIN=$(CURDIR)/$(BIN) $(PY) -m pytest -q scripts

fuzz: build
	PELLICLE_FUZZ_SCALE=200 cargo test --release --test fuzz -- --nocapture --test-threads 1

test-slurm: build
	PELLICLE_BIN=$(CURDIR)/$(BIN) PYTHON=$(PY) bash scripts/slurm/test.sh

gallery: build
	PELLICLE_BIN=$(CURDIR)/$(BIN) $(PY) scripts/gallery.py -o docs/gallery

clean:
	cargo clean
	rm -rf $(VENV) paths/*.h5 paths/*.png
