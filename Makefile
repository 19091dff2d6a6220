# Two commands do all the set-up on a fresh machine:
#   make train   - create .venv if missing, install pinned deps, run `python train.py --algo ppo`
#   make test    - the same set-up, then the lint (make lint), the test suite and make test-zoo
#   make test-zoo - create .venv-zoo if missing, install zoo-requirements.lock (rl-zoo3, which cannot
#                  share requirements.lock), run tests/test_zoo.py there (a Zoo training run)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
ARGS   ?=
# The RL Zoo's own venv; NO_ZOO=1 makes `make test` leave it out
ZVENV  := .venv-zoo
ZPY    := $(ZVENV)/bin/python
ZSTAMP := $(ZVENV)/.installed
NO_ZOO ?=

.PHONY: install lint test test-zoo train evaluate paper bench figures clean

$(STAMP): requirements.lock pyproject.toml
	@test -x $(PY) || { echo "creating $(VENV) with $(PYTHON)..."; $(PYTHON) -m venv $(VENV); }
	@echo "upgrading pip in $(VENV)..."
	$(PY) -m pip install --quiet --upgrade pip
	@echo "installing requirements.lock into $(VENV) (about 1-2 min on a fresh machine)..."
	$(PY) -m pip install --quiet -r requirements.lock
	@echo "installing the project into $(VENV) (editable)..."
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)
	@echo "set-up done: $(VENV) is ready"

install: $(STAMP)

$(ZSTAMP): zoo-requirements.lock pyproject.toml
	test -x $(ZPY) || $(PYTHON) -m venv $(ZVENV)
	$(ZPY) -m pip install --quiet --upgrade pip
	$(ZPY) -m pip install --quiet -r zoo-requirements.lock
	$(ZPY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(ZSTAMP)

# ruff (pinned in requirements.lock): the lint rules and the formatting of pyproject.toml's [tool.ruff]
lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

test: $(STAMP) lint
	MPLBACKEND=Agg $(PY) -m pytest -n 2 -q $(ARGS)
ifeq ($(NO_ZOO),)
	$(MAKE) test-zoo
endif

# tests/test_zoo.py in .venv-zoo, where rl_zoo3 is installed (checked first, so the Zoo's training
# test cannot skip): python -m rl_zoo3.train on the shipped file, from a temporary folder
test-zoo: $(ZSTAMP)
	$(ZPY) -c "import rl_zoo3, stable_baselines3, torch; print('rl_zoo3', rl_zoo3.__version__, \
	'stable_baselines3', stable_baselines3.__version__, 'torch', torch.__version__)"
	MPLBACKEND=Agg $(ZPY) -m pytest -q tests/test_zoo.py $(ZOO_ARGS)

train: $(STAMP)
	$(PY) train.py --algo ppo $(ARGS)

evaluate: $(STAMP)
	MPLBACKEND=Agg $(PY) evaluate.py $(ARGS)

paper: $(STAMP)
	MPLBACKEND=Agg $(PY) evaluate.py --paper --out out/paper

bench: $(STAMP)
	$(PY) bench/bench_physics.py
	$(PY) bench/bench_env.py

clean:
	rm -rf $(VENV) $(ZVENV) .pytest_cache

# The stop's and the 90-degree move's figures (paper style: speeds, sway, torques of the direct
# version, the LP limit and the shipped policy): out/figures/{stop,move_90}/overview.png and channels.
figures: $(STAMP)
	MPLBACKEND=Agg $(PY) evaluate.py --env SlewCraneStop-v0 --controllers direct,optimal --out out/figures/stop
	MPLBACKEND=Agg $(PY) evaluate.py --env SlewCraneMove-v0 --target-angle 90 --controllers direct,optimal --out out/figures/move_90
