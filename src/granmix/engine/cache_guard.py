"""A guard against numba's stale on-disk cache (docs/design.md#numba-cache).

Numba keys a cached kernel on its own source file only (modification time and size). A kernel
that inlines or calls code of another file (the contact models of ``contact/`` inlined into
``forces.py`` and ``observe.py``, the loop calling the integrator) would keep running old
machine code after that other file changed. So, after the kernel modules are imported and
before any kernel runs (numba loads a cached kernel at its first call), :func:`clear_stale_cache`
hashes every engine source file; when the digest differs from the one stamped beside the
cache, it deletes the engine's cache files and stamps the new digest: numba compiles afresh.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

ENGINE = Path(__file__).resolve().parent
STAMP = "granmix-engine-sources.sha256"
CACHE_SUFFIXES = (".nbi", ".nbc")  # numba's index and data files


def sources_digest(root: Path = ENGINE) -> str:
    """SHA-256 over the relative path and bytes of every ``*.py`` file under ``root``."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()


def clear_stale_cache(digest: str, cache_dirs, prefixes) -> bool:
    """Delete the cache files named ``<prefix>.*.nbi|nbc`` in ``cache_dirs`` unless the stamp
    there says ``digest``; then stamp it. Returns whether anything was stale. An unwritable
    folder is left alone (numba then cannot cache there either)."""
    stale = False
    prefixes = tuple(f"{p}." for p in prefixes)
    for folder in {Path(d) for d in cache_dirs}:
        stamp = folder / STAMP
        try:
            if stamp.read_text() == digest:
                continue
        except OSError:
            pass
        stale = True
        try:
            for path in folder.iterdir():
                if path.suffix in CACHE_SUFFIXES and path.name.startswith(prefixes):
                    path.unlink(missing_ok=True)
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{STAMP}.{os.getpid()}"
            tmp.write_text(digest)
            os.replace(tmp, stamp)
        except OSError:
            continue
    return stale


def guard_engine_cache() -> bool:
    """Run :func:`clear_stale_cache` over the cache folders of the engine's loaded kernels."""
    dirs, prefixes = set(), set()
    for name, module in list(sys.modules.items()):
        if not name.startswith("granmix.engine") or module is None:
            continue
        for value in vars(module).values():
            path = getattr(getattr(value, "_cache", None), "_cache_path", None)
            if path is not None and getattr(value, "__module__", None) == name:
                dirs.add(path)
                prefixes.add(Path(module.__file__).stem)
    return clear_stale_cache(sources_digest(), dirs, prefixes)
