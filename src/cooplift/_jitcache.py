"""Where numba keeps compiled code: one cache directory per version of the package's source.

numba invalidates a cached function only when its own file changes, not when a function it
calls (in another module) does, so an edited model could silently run stale machine code.
Keying the cache directory on a hash of every source file of the package rules that out.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def configure() -> None:
    """Point numba's cache at a directory named by the package's source hash (unless the user
    chose one with NUMBA_CACHE_DIR)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba  # noqa: PLC0415 (configured before any cooplift function is compiled)

    digest = hashlib.sha1()
    root = Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(base / "cooplift" / "numba" / digest.hexdigest()[:16])
