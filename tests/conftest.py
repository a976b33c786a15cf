import atexit
import os
import shutil
import sys
import tempfile

# A JAX persistent compilation cache for this test run only: the pytest-xdist workers,
# the notebook kernels and the test subprocesses inherit the environment, so a program
# compiled in one of them is loaded, not compiled again, by the others. The directory is
# made by the first process (the xdist controller or the single pytest process) and
# removed when it exits; it is never reused by a later run.
if "SWGJAX_TEST_JAX_CACHE" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="swgjax-test-jax-cache-")
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
    os.environ["SWGJAX_TEST_JAX_CACHE"] = _cache
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
    os.environ["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"] = "0"

import jax  # noqa: E402  (after the cache settings, which JAX reads on import)

jax.config.update("jax_enable_x64", True)

# The independent numpy/scipy reference lives in tests/reference.
sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("SWGJAX_FAST", "1")  # notebooks run in their fast mode under pytest
# main() of the CLI tests enables the compilation cache: not in the user's cache, not mid-session
os.environ.setdefault("SWGJAX_CACHE_DIR", "off")
