"""The guard against numba's stale cache: an edit of any engine source drops the engine's cache
files (numba keys a kernel on its own file only), and an unchanged tree keeps them."""

from granmix.engine.cache_guard import STAMP, clear_stale_cache, sources_digest


def _tree(tmp_path):
    src, cache = tmp_path / "engine", tmp_path / "engine" / "__pycache__"
    cache.mkdir(parents=True)
    (src / "forces.py").write_text("def f(): return 1\n")
    (src / "models.py").write_text("def g(): return 2\n")
    return src, cache


def _fill(cache):
    names = ["forces.pair_forces-37.py311.nbi", "forces.pair_forces-37.py311.1.nbc",
             "other.kernel-1.py311.nbi", "forces.cpython-311.pyc"]
    for name in names:
        (cache / name).write_bytes(b"x")
    return names


def test_an_edit_of_another_file_drops_the_kernel_cache(tmp_path):
    src, cache = _tree(tmp_path)
    _fill(cache)
    assert clear_stale_cache(sources_digest(src), [cache], ["forces"])  # no stamp yet: stale
    left = sorted(p.name for p in cache.iterdir())
    # only the engine's numba files went; another module's cache and Python's bytecode stay
    assert left == sorted([STAMP, "other.kernel-1.py311.nbi", "forces.cpython-311.pyc"])
    _fill(cache)
    assert not clear_stale_cache(sources_digest(src), [cache], ["forces"])  # unchanged tree
    assert (cache / "forces.pair_forces-37.py311.nbi").exists()
    (src / "models.py").write_text("def g(): return 3\n")  # inlined into forces' kernels
    assert clear_stale_cache(sources_digest(src), [cache], ["forces"])
    assert not (cache / "forces.pair_forces-37.py311.nbi").exists()
    assert (cache / STAMP).read_text() == sources_digest(src)


def test_the_engine_stamps_its_own_cache_on_import():
    from pathlib import Path

    from granmix.engine import loop

    folder = Path(loop.advance._cache._cache_path)  # wherever numba caches this kernel
    assert (folder / STAMP).read_text() == sources_digest()
