# sawyer-grasp developer commands. Needs only python3 and make.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
TORCH_VERSION ?= 2.13.0
# pytest-xdist processes for `make test` (one per core on the 2-core machines CI runs on; the
# tests share one fresh cache folder, set up before the workers start: tests/conftest.py)
TEST_WORKERS ?= 2

.PHONY: install test lint typecheck browser demo bench meshes clean rehearsal mutants

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# the CPU build of torch first: a bare "torch" requirement would pull a multi-GB CUDA build
	$(PY) -m pip install -qq "torch==$(TORCH_VERSION)"
	$(PY) -m pip install -qq -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

typecheck: $(STAMP)
	$(VENV)/bin/mypy

test: lint typecheck browser
	$(VENV)/bin/pytest -q -n $(TEST_WORKERS) --dist loadgroup

# The report's HTML is rendered by headless Chromium in a test (skipped when there is none).
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	  (command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ] && \
	   apt-get install -y -qq chromium >/dev/null 2>&1) || \
	  echo "note: no chromium (Debian: apt install chromium); the browser test will be skipped"

OUT ?= out
SIM_TRIALS ?= 10
REPORT_TRIALS ?= 3
SIM_ROBOT_PORT ?= 9097

# The handout's 18 grasps: three per metric on the pawn and the nozzle, with plans and pictures,
# each then executed on the simulated Sawyer (lift, and place without toppling).
demo: $(STAMP)
	@for obj in pawn nozzle; do for metric in gravity ferrari_canny robust_force_closure; do \
	  echo "== $$obj, top 3 by $$metric"; \
	  $(VENV)/bin/sawyer-grasp plan --object $$obj --metric $$metric --top 3 \
	    --out $(OUT)/$$obj-$$metric.json --png $(OUT)/$$obj-$$metric.png || exit 1; \
	  echo "-- simulated on the Sawyer: $(SIM_TRIALS) trials each, 5 mm / 2 deg calibration noise"; \
	  $(VENV)/bin/sawyer-grasp simulate --plan $(OUT)/$$obj-$$metric.json --trials $(SIM_TRIALS) \
	    --pose-noise 0.005 --yaw-noise 2 || exit 1; \
	done; done
	@echo "== the pawn's robust-FC plan again in the environment's fast physics profile (README: 'Physics profiles')"
	@$(VENV)/bin/sawyer-grasp simulate --plan $(OUT)/pawn-robust_force_closure.json --trials 3 \
	  --pose-noise 0.005 --yaw-noise 2 --profile fast
	@echo "== SawyerGrasp-v0: the baselines a learned policy has to beat, and the shipped success model (same 20 seeded episodes)"
	@$(VENV)/bin/sawyer-grasp evaluate --episodes 20 --policy random \
	  --policy analytic:robust_force_closure --policy predictor:shipped --policy oracle
	@echo "== replaying the pawn's robust-FC plan on the Sawyer: a dry run (every motion checked)"
	@$(VENV)/bin/sawyer-grasp replay $(OUT)/pawn-robust_force_closure.json | grep "^grasp"
	@$(MAKE) --no-print-directory rehearsal OUT=$(OUT)
	@echo "== course-format sample grasps of the pawn, scored"
	@$(VENV)/bin/sawyer-grasp score --object pawn --grasps meshes/data/pawn_grasps.npz
	@echo "== the experiment report (pawn and nozzle, 3 grasps per metric, $(REPORT_TRIALS) trials each)"
	@$(VENV)/bin/sawyer-grasp report --out $(OUT)/report --objects pawn,nozzle --trials $(REPORT_TRIALS) \
	  --grasp-data pawn:meshes/data/pawn_grasps.npz
	@echo "== no AR tag: the cube's size and pose from the simulated depth camera, planned and grasped"
	@$(VENV)/bin/sawyer-grasp perceive --scene cube --seed 3 --png $(OUT)/cube-seen.png --out $(OUT)/cube-seen.json
	@$(VENV)/bin/sawyer-grasp plan --from-camera $(OUT)/cube-seen.json --metric robust_force_closure \
	  --top 2 --out $(OUT)/cube-from-camera.json
	@$(VENV)/bin/sawyer-grasp simulate --plan $(OUT)/cube-from-camera.json --trials 1
	@echo "== learned policies against analytic top-1 (the same 20 seeded episodes; the wrist camera's pose cue for the residual policy that reads it)"
	@$(VENV)/bin/sawyer-grasp evaluate --episodes 20 --pose-cue camera --policy analytic:robust_force_closure \
	  --policy predictor:shipped --policy pretrained --policy pretrained:residual-camera
	@echo "plans and pictures are in $(OUT)/"

# One lift-only and one place trial of the cube's plan over rosbridge against the simulated
# Sawyer (sawyer-grasp sim-robot, in real time): the whole real-robot path, on a laptop.
rehearsal: $(STAMP)
	@echo "== rehearsing a lab session: the cube's plan over rosbridge against sawyer-grasp sim-robot (real time)"
	@mkdir -p $(OUT)
	@printf 'object: cube\ntag_id: 3\ntranslation: [0, 0, 0]\nrotation_xyzw: [0, 0, 0, 1]\nfinger_slot: 3\n' \
	  > $(OUT)/cube-tag.yaml
	@$(VENV)/bin/sawyer-grasp plan --object cube --top 1 --out $(OUT)/cube.json > /dev/null
	@rm -f $(OUT)/rehearsal-lift.jsonl $(OUT)/rehearsal-place.jsonl
	@$(VENV)/bin/sawyer-grasp sim-robot --object cube --tag $(OUT)/cube-tag.yaml --port $(SIM_ROBOT_PORT) \
	  > $(OUT)/sim-robot.log 2>&1 & pid=$$!; \
	  for i in $$(seq 120); do grep -q "on ws://" $(OUT)/sim-robot.log && break; sleep 0.5; done; \
	  head -c 300 $(OUT)/sim-robot.log | grep "on ws://"; \
	  replay="$(VENV)/bin/sawyer-grasp replay $(OUT)/cube.json --backend rosbridge --host 127.0.0.1 \
	    --port $(SIM_ROBOT_PORT) --tag $(OUT)/cube-tag.yaml --execute --auto"; \
	  $$replay --log $(OUT)/rehearsal-lift.jsonl && $$replay --place --log $(OUT)/rehearsal-place.jsonl; \
	  status=$$?; kill $$pid; wait $$pid; exit $$status
	@$(VENV)/bin/sawyer-grasp trials summarize $(OUT)/rehearsal-lift.jsonl
	@$(VENV)/bin/sawyer-grasp trials summarize $(OUT)/rehearsal-place.jsonl

bench: $(STAMP)
	$(PY) bench/bench_metrics.py
	$(PY) bench/bench_planner.py
	$(PY) bench/bench_rays.py
	$(PY) bench/bench_sim.py
	$(PY) bench/bench_fidelity.py
	$(PY) bench/bench_shapes.py --every 90
	$(PY) bench/bench_profiles.py --random 6 --trials 2
	$(PY) bench/bench_safety.py --repeats 3
	$(PY) bench/bench_scale.py
	$(PY) bench/bench_vision.py
	$(PY) bench/bench_env_memory.py --count 300 --every 50
	$(PY) bench/bench_env_memory.py --objects bundled --episodes 600 --every 100
	@# the peer env needs legacy gym and pkg_resources; only the benchmark installs them
	-$(PY) -m pip install -qq "gym==0.26.2" "setuptools<81"
	$(PY) bench/bench_env.py

meshes: $(STAMP)
	$(PY) -m meshes.generate
	$(PY) -m analytic_planner.grasp_data

# Mutation testing of the modules where a silent bug is dangerous (not part of `make test`; about
# an hour on two cores). Fails when a module's score drops below mutation/scores.json.
MUTMUT_VERSION ?= 3.10.0
mutants: $(STAMP)
	@$(PY) -c "import mutmut" 2>/dev/null || $(PY) -m pip install -qq "mutmut==$(MUTMUT_VERSION)"
	$(PY) mutation/run.py $(MUTANTS_ARGS)

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache build *.egg-info
