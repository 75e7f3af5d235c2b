"""Where numba keeps compiled code: one cache directory per version of the package's source.

numba invalidates a cached function only when its own file changes, not when a function it
calls (in another module) does, so an edited model could silently run stale machine code.
Keying the cache directory on a hash of every source file of the package rules that out.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


def configure() -> None:
    """Point numba's cache at a directory named by the package's source hash (unless the user
    chose one with NUMBA_CACHE_DIR). Through the environment, so that numba need not be
    imported here (it reads NUMBA_CACHE_DIR when imported; worker processes inherit it), and
    on numba's config too where numba is already imported."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    digest = hashlib.sha1()
    root = Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    cache = str(base / "cooplift" / "numba" / digest.hexdigest()[:16])
    os.environ["NUMBA_CACHE_DIR"] = cache
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = cache
