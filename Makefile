# SPDX-License-Identifier: GPL-2.0-or-later
# All Python runs under Debian's interpreter, the one YADE is built for (never a pyenv/venv python3).
PYTHON := /usr/bin/python3
YADE   := /usr/bin/yade
DEB_PACKAGES := yade python3-numpy python3-scipy python3-pandas python3-matplotlib \
                python3-pytest python3-numba python3-vtk9 python3-tqdm \
                python3-threadpoolctl python3-yaml python3-jsonschema python3-pytest-xdist \
                snakemake xvfb
# a fresh folder per run: results are never overwritten (make run OUT=DIR to choose)
OUT ?= results/lspecimen_$(shell date +%Y%m%d-%H%M%S)
# make verify: the study (verification/study.yaml) on all local cores, one core per simulation;
# EXPERIMENTS=path.csv merges a user's experiments (verification/experiments.py)
CORES ?= $(shell nproc)
EXPERIMENTS ?=
SNAKEMAKE := snakemake -s verification/Snakefile --cores $(CORES) --keep-going --rerun-incomplete
SNAKEMAKE_LOCKS := .snakemake/locks
# the experiments file's absolute path, quoted for the shell (a path may hold spaces)
EXPERIMENTS_PATH = "$$(realpath -m -- "$(EXPERIMENTS)")"
VERIFY_CONFIG = $(if $(EXPERIMENTS),"experiments=$$(realpath -m -- "$(EXPERIMENTS)")")
# a study that ends without its report says so, and names a lock left behind
SNAKEMAKE_FAILED = { status=$$?; echo "make verify: the study did not finish (Snakemake exit \
	$$status; finished runs are kept and reused by the next make verify); make verify-interim \
	reports on the runs done so far" >&2; if [ -n "$$(ls -A $(SNAKEMAKE_LOCKS) 2>/dev/null)" ]; \
	then echo "make verify: Snakemake's lock is held ($(SNAKEMAKE_LOCKS)): another make verify is \
	running here, or a killed one left it; when none runs, make verify-unlock removes it" >&2; fi; \
	exit $$status; }

.PHONY: setup test run bench verify verify-quick verify-robustness verify-robustness-yade verify-robustness-step verify-rate-law verify-interim verify-unlock \
        verify-experiments clean slurm-up slurm-down verify-slurm test-slurm

# Idempotent and quiet when everything is present: only missing packages are installed.
setup:
	@missing=$$(for p in $(DEB_PACKAGES); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "setup: installing $$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing >/dev/null; \
	fi

# the test suite on every core (pytest-xdist; the tests sharing a module fixture stay on one
# worker, so that it is built once, tests/conftest.py): TEST_WORKERS=1 runs it in one process
TEST_WORKERS ?= $(CORES)
test: setup
	$(PYTHON) -m pytest $(if $(filter-out 1,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist loadgroup) $(PYTEST_ARGS)

run: setup
	$(PYTHON) yade_scripts/lspecimen.py --out $(OUT)

bench: setup
	$(PYTHON) -m benchmarks

# a malformed EXPERIMENTS file stops here, before any run, naming its column (exit 2)
verify-experiments:
	@$(if $(EXPERIMENTS),$(PYTHON) -m verification.study --check-experiments "$(EXPERIMENTS)" || exit 2,:)

verify: setup verify-experiments
	$(SNAKEMAKE) $(if $(VERIFY_CONFIG),--config $(VERIFY_CONFIG)) || $(SNAKEMAKE_FAILED)
	@echo "report: results/verification/report.md"

# The study files of their own, each on make verify's runs folder (whose finished runs it reuses):
# verify-NAME runs verification/study-NAME.yaml, report in results/verification-NAME/report.md.
#   robustness       the robustness of the findings that fail
#   robustness-yade  its YADE part alone, the load strip's width (162 runs)
#   robustness-step  lattice_ref's step and gamma on the four findings that fail (122 runs)
#   rate-law         the third remedy, the rate-dependent strength, against the reference (64 runs)
STUDY_TARGETS = verify-robustness verify-robustness-yade verify-robustness-step verify-rate-law
$(STUDY_TARGETS): verify-%: setup verify-experiments
	$(SNAKEMAKE) --config study=verification/study-$*.yaml $(VERIFY_CONFIG) || $(SNAKEMAKE_FAILED)
	@echo "report: results/verification-$*/report.md"

# the reduced study (about 20 minutes from nothing on 2 cores), then the checks of its outputs (pytest -m study)
verify-quick: setup verify-experiments
	$(SNAKEMAKE) --config study=verification/study-quick.yaml $(VERIFY_CONFIG)
	$(PYTHON) -m pytest -m study $(PYTEST_ARGS)
	@echo "report: results/verification-quick/report.md"

# the report on the runs done so far (while make verify runs, or after it stopped), nothing run:
# results/verification-interim/report.md (STUDY=verification/study-quick.yaml for the quick study)
STUDY ?= verification/study.yaml
verify-interim: setup verify-experiments
	$(PYTHON) -m verification.analysis interim --study $(STUDY) $(if $(EXPERIMENTS),--experiments $(EXPERIMENTS_PATH))

# removes the lock a killed Snakemake (kill -9, power loss) left, which stops every later make verify
verify-unlock: setup
	$(SNAKEMAKE) --unlock $(if $(VERIFY_CONFIG),--config $(VERIFY_CONFIG))

# The study on SLURM (docs/cluster.md), on a one-node cluster of this machine from Debian's packages
# (verification/cluster/slurm-up: as root, without systemd; its state, logs and SLURM_CONF in
# SLURM_STATE). make verify-slurm brings it up where it is not, runs the small study
# (verification/study-slurm.yaml) through the profile verification/profiles/slurm, and leaves the
# cluster up (make slurm-down stops it). On a real cluster run the profile's command instead.
SLURM_STATE ?= /tmp/verify-slurm
SLURM_UP_ARGS ?=
SLURM_STUDY ?= verification/study-slurm.yaml
slurm-up:
	verification/cluster/slurm-up --state $(SLURM_STATE) $(SLURM_UP_ARGS)

slurm-down:
	verification/cluster/slurm-down --state $(SLURM_STATE)

verify-slurm: setup verify-experiments slurm-up
	SLURM_CONF=$(SLURM_STATE)/etc/slurm.conf snakemake -s verification/Snakefile \
	  --profile verification/profiles/slurm --config study=$(SLURM_STUDY) $(VERIFY_CONFIG)
	@echo "report: results/verification-slurm/report.md (the cluster is still up: make slurm-down)"

# the tests on a one-node cluster (tests/test_slurm.py; as root: installs Debian's slurm packages,
# starts and stops its own daemons); .ci/run sets VERIFY_SLURM_REQUIRED=1, which fails them where
# SLURM cannot be installed instead of skipping them
test-slurm: setup
	VERIFY_SLURM_TEST=1 $(PYTHON) -m pytest tests/test_slurm.py $(PYTEST_ARGS)

clean:
	rm -rf .pytest_cache build
	find . -name __pycache__ -prune -exec rm -rf {} +
