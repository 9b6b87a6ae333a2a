# grasplab: `make help` lists the targets.
SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

PY := .venv/bin/python
STAMP := .venv/.setup-done
DATA ?= data
WORKERS ?= 2
SCENES ?= 32

help: ## list the targets
	@grep -hE '^[a-zA-Z0-9_-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-18s %s\n", $$1, $$2}'

setup: $(STAMP) ## create .venv, install the four packages (editable), torch 2.13.0 CPU and Debian deps, at the versions of requirements.lock

$(STAMP): scripts/setup.sh scripts/lock.py requirements.lock requirements-dev.txt packages/*/pyproject.toml
	bash scripts/setup.sh
	touch $(STAMP)

lock: ## re-resolve the set-up in .venv without the lock (installed versions kept where allowed; UPGRADE=1: the newest) and pin it in requirements.lock
	GRASPLAB_LOCK= UPGRADE="$(UPGRADE)" bash scripts/setup.sh
	$(PY) scripts/lock.py --write requirements.lock
	touch $(STAMP)

test: setup ## set up, then lint (ruff, whole tree), the imports contract and the test suite (slow tests: make test-slow)
	.venv/bin/ruff check .
	.venv/bin/lint-imports --no-cache
	$(PY) -m pytest -q tests

test-isolated: setup ## models, then evaluation, each installed alone beside core in a fresh venv (.venv-isolated/), its tests run there
	bash scripts/test_isolated.sh models evaluation

test-slow: setup ## the tests marked slow (long end-to-end runs), opt-in
	$(PY) -m pytest -q -m slow tests

demo: setup ## set up, then run the main job on the embedded pybullet_data objects
	bash pipelines/demo.sh "$(DATA)" "$(WORKERS)"

dataset-fork01: setup ## a small ACRONYM-FORK01 scene set from the embedded library -> $(DATA)/demo/fork01
	bash pipelines/dataset.sh fork01 "$(DATA)" "$(WORKERS)" $(SCENES)

dataset-col: setup ## the same scenes with COL labels (Collision-GraspNet training set) -> $(DATA)/demo/col
	bash pipelines/dataset.sh col "$(DATA)" "$(WORKERS)" $(SCENES)

dataset-crv: dataset-col ## curvature channels for the default COL views (ACRONYM-FORK01-CRV) + a picture
	.venv/bin/datagen render --dataset $(DATA)/demo/col --views-per-scene 2 --features curvature --out $(DATA)/demo/col-crv-views.zarr --workers $(WORKERS)
	.venv/bin/datagen validate $(DATA)/demo/col-crv-views.zarr
	.venv/bin/datagen curvature $(DATA)/demo/col --scene 0 --out $(DATA)/demo/col_scene0_crv.ply
	.venv/bin/datagen show-scene $(DATA)/demo/col 0 --crv --out $(DATA)/demo/col_scene0_crv.png

library: setup ## build the full embedded object library into $(DATA)/library
	.venv/bin/datagen objects --source pybullet --out $(DATA)/library --workers $(WORKERS)

bench: setup ## benchmarks (ratios against in-process baselines) -> reports/*.json
	$(PY) benchmarks/bench_grasps.py reports/bench_grasps.json
	$(PY) benchmarks/bench_physics_fidelity.py reports/physics_fidelity.json
	$(PY) benchmarks/embedded_success_rates.py reports/embedded_success_rates.json
	$(PY) benchmarks/bench_scenes.py reports/bench_scenes.json
	$(PY) benchmarks/bench_render.py reports/bench_render.json
	$(PY) benchmarks/bench_collision.py reports/bench_collision.json
	$(PY) benchmarks/bench_contact.py reports/bench_contact.json
	$(PY) benchmarks/bench_curvature.py reports/bench_curvature.json
	bash scripts/setup_graspnetapi.sh .venv-graspnetapi
	$(PY) benchmarks/bench_eval.py reports/bench_eval.json
	$(PY) benchmarks/bench_nms.py reports/bench_nms.json

experiment-collision: setup ## the Collision-GraspNet experiment (160 COL scenes, held-out scenes, refinement) -> reports/experiment_collision.json
	bash pipelines/experiment_collision.sh "$(DATA)" "$(WORKERS)"

readme-figures: ## write the measured figures of README.md and docs/scale.md from the committed reports/*.json
	$(PY) scripts/readme_figures.py

PROFILE ?= smoke

reproduce-collision: setup ## thesis §5.3 (Tables 5.7-5.9) as a recipe: PROFILE=smoke|cpu|full -> $(DATA)/reproduce/
	bash pipelines/reproduce_collision.sh "$(PROFILE)" "$(DATA)" "$(WORKERS)"

reproduce-baseline: setup ## thesis §5.1 (Tables 5.1-5.2): Contact-GraspNet, +/- MFCM, +/- augmentation: PROFILE=smoke|cpu|full
	bash pipelines/reproduce_baseline.sh "$(PROFILE)" "$(DATA)" "$(WORKERS)"

reproduce-curvature: setup ## thesis §5.2 (Table 5.3): Contact-GraspNet vs Contact-GraspNet-CRV: PROFILE=smoke|cpu|full
	bash pipelines/reproduce_curvature.sh "$(PROFILE)" "$(DATA)" "$(WORKERS)"

CPU_SCENES ?= 400
CPU_STEPS ?= 1000
CPU_GN_STEPS ?= 800
SHIP ?=

train-cpu: setup ## the `cpu` training profile: data + Contact-GraspNet + GraspNet + Collision-GraspNet on one core, AP per split -> $(DATA)/cpu/ (SHIP=checkpoints: refresh the demo's)
	SHIP="$(SHIP)" bash pipelines/train_cpu.sh "$(DATA)" $(CPU_SCENES) $(CPU_STEPS) $(CPU_GN_STEPS)

lint-docker: setup ## lint docker/Dockerfile.* with hadolint (rules in .hadolint.yaml)
	.venv/bin/hadolint docker/Dockerfile.cpu docker/Dockerfile.cuda

docker-test: ## build the CPU image and run the test suite inside it (needs docker)
	docker build -f docker/Dockerfile.cpu -t grasplab:cpu .
	docker run --rm grasplab:cpu make test

docs: setup ## regenerate docs/schema.md from the schema definition and the artefact kinds
	$(PY) -c "from grasplab_core.spec import spec_as_markdown as s; from grasplab_core.artefacts import spec_as_markdown as f; import pathlib; p=pathlib.Path('docs/schema.md'); t=p.read_text(); a=t.index('<!-- spec -->'); p.write_text(t[:a]+'<!-- spec -->\n'+s()+'\n'+f())"

clean: ## remove the venv and generated data
	rm -rf .venv .venv-isolated $(DATA) .pytest_cache

.PHONY: help setup lock test demo dataset-fork01 dataset-col dataset-crv library bench docs clean reproduce-collision \
	reproduce-baseline reproduce-curvature lint-docker docker-test test-slow test-isolated readme-figures experiment-collision
