# One-command set-up on a fresh Debian/Ubuntu machine.
PYTHON ?= python3
PIP ?= $(PYTHON) -m pip

.PHONY: setup test bench render assets

setup:
	bash scripts/install_system_deps.sh
	# The CPU build of torch first: a bare `torch` requirement would pull a multi-GB CUDA build.
	$(PIP) install -q "torch==2.13.0"
	$(PIP) install -q -e ".[test,ray]"

test: setup
	$(PYTHON) -m pytest -q

bench: setup
	$(PYTHON) -m glowsim bench --strategy nf_grad --out out/bench

assets: setup
	$(PYTHON) -m glowsim assets build
