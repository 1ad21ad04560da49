"""The physics core: constants, equations, thrust, the flight envelope and trajectories.

numba's on-disk cache (``cache=True``) keys a compiled function by the content of its own
file only. A kernel of ``motion.py`` or ``flight.py`` has the code of ``equations.py``,
``lanes.py``, the atmosphere (``atmosphere/profiles.py``) and the constants compiled into
it, so after one of those changed (an edit, an upgrade over an old ``__pycache__``) numba
would load the old kernel and run the old physics. On first import this package therefore
compares the hash of all those sources with the one stamped beside their caches and, when
they differ, removes the caches of these modules (:func:`drop_stale_caches`): they are
compiled again once. Caches that numba keeps elsewhere (``NUMBA_CACHE_DIR``, or a user
cache for a read-only install) are not checked.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_HERE = Path(__file__).resolve().parent
#: Every source whose code numba compiles into the workbench's cached kernels (the Sobol'
#: series kernel of ``methods/sobol.py`` calls nothing outside its file: numba's own check).
JIT_SOURCES = tuple(_HERE / f"{m}.py" for m in ("constants", "equations", "lanes", "thrust",
                                                  "flight", "motion")) + (
    _HERE.parent / "atmosphere" / "profiles.py",)
#: The file beside the caches that holds the hash of :data:`JIT_SOURCES` they were made from.
STAMP = "haor-jit-sources.sha256"


def drop_stale_caches(sources, stamp: Path) -> bool:
    """Remove the numba caches (``<module>.*.nbi`` / ``.nbc`` in ``__pycache__``) of every
    module of ``sources`` unless ``stamp`` holds the SHA-256 of the sources' contents; then
    write it there. Returns whether caches were dropped. A folder that cannot be written
    is left as it is (numba then caches elsewhere)."""
    digest = hashlib.sha256()
    for path in sources:
        digest.update(Path(path).name.encode() + b"\0" + Path(path).read_bytes() + b"\0")
    current = digest.hexdigest()
    try:
        if stamp.read_text().strip() == current:
            return False
    except OSError:  # no stamp yet
        pass
    try:
        for folder in {Path(p).parent / "__pycache__" for p in sources}:
            modules = {Path(p).stem for p in sources if Path(p).parent == folder.parent}
            if folder.is_dir():
                for cache in folder.iterdir():
                    if cache.suffix in (".nbi", ".nbc") and cache.name.split(".")[0] in modules:
                        cache.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
        tmp.write_text(current + "\n")
        os.replace(tmp, stamp)
    except OSError:  # a read-only install: nothing of ours to clean
        return False
    return True


drop_stale_caches(JIT_SOURCES, _HERE / "__pycache__" / STAMP)
