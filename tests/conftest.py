"""Shared test configuration: hypothesis profiles (derandomized in CI)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

from hypothesis import HealthCheck, settings

# generated URDFs and convex decompositions go to a fresh folder, not the user's cache, removed
# when the run ends. Subprocesses of the tests inherit it through the environment, and so do
# pytest-xdist's workers (`make test` runs two): this file is loaded in the controlling process
# before they start, so they share one cache and a shape built by one is read by the other.
# Tests that start a local Ray cluster are marked xdist_group("ray") and `make test` runs with
# --dist loadgroup, which keeps them on one worker: Ray does not support two local clusters on
# one machine at once (their randomly chosen ports can collide; ray PR 45836, issue 53906).
if "SAWYER_GRASP_CACHE" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="sawyer-grasp-test-cache-")
    os.environ["SAWYER_GRASP_CACHE"] = _cache
    atexit.register(shutil.rmtree, _cache, True)

settings.register_profile(
    "ci",
    derandomize=True,
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", max_examples=60, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else os.environ.get("HYPOTHESIS_PROFILE", "dev"))
