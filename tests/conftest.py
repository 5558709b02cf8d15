import atexit
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# XLA's CPU backend with LLVM's optimisation off: the tests' models and kernels are tiny, so their
# compilation, not their running, is most of the suite's time (a fine-tuning test: 71 s -> 45 s).
# What a computation computes does not depend on it; set before JAX is imported, and inherited by
# the CLI subprocesses.
_FAST_COMPILE = "--xla_backend_optimization_level=0 --xla_llvm_disable_expensive_passes=true"
if "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_FAST_COMPILE}".strip()

# One XLA compilation cache for the whole run, set before JAX is imported (and inherited by the
# CLI subprocesses): many tests build the same small models and kernels, and each new jit
# closure would compile them again (a 4-step training run: 29 s compiling, 6 s from the cache).
# Trace counts, which the no-recompilation tests assert on, are unaffected.
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="jgt-test-xla-")
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.3")
    if "jax" in sys.modules:  # imported already (by a plugin): configure it directly
        import jax

        jax.config.update("jax_compilation_cache_dir", _cache)
        least = float(os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"])
        jax.config.update("jax_persistent_cache_min_compile_time_secs", least)


def pytest_collection_modifyitems(config, items):
    """A test of the quick loop (not marked slow) that runs past 60 s has hung: fail it."""
    import pytest

    for item in items:
        if item.get_closest_marker("slow") is None and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(60))
