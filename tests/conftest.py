import os
import sys

import jax

jax.config.update("jax_enable_x64", True)

# The independent numpy/scipy reference lives in tests/reference.
sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("SWGJAX_FAST", "1")  # notebooks run in their fast mode under pytest
# main() of the CLI tests enables the compilation cache: not in the user's cache, not mid-session
os.environ.setdefault("SWGJAX_CACHE_DIR", "off")
