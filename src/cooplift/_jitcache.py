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
    chose one with NUMBA_CACHE_DIR), and turn numba's colouring of error messages off.
    Through the environment, so that numba need not be imported here (it reads both when
    imported; worker processes inherit them), and on numba's config too where numba is
    already imported (the cache directory; the colouring is then left as it is)."""
    # numba builds an error message for every overload it tries and rejects while typing;
    # with colorama installed, each colours it and so re-initialises the terminal twice
    # (10 000 times in a first compile of thesis/3.2.3, 3-5 % of it)
    os.environ.setdefault("NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING", "1")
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
