"""Where numba keeps compiled code: one cache directory per version of the compiled source.

numba invalidates a cached function only when its own file changes, not when a function it
calls (in another module) does, so an edited model could silently run stale machine code.
Keying the cache directory on a hash of the sources compiled code can see rules that out:
every module that compiles code (it imports numba or the package's ``jit``) and every module
of the package these import, at any depth, lazily or not. An edit to the rest (the command
line, the schema, loading and assembly, the figures, the reports, the learning environments'
Python side) keeps the cache, so the next run does not compile again.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
from pathlib import Path

# an import statement: ``from X import names`` (in parentheses, over lines) or ``import X``
_IMPORT = re.compile(r"^[ \t]*(?:from[ \t]+([\w.]+)[ \t]+import[ \t]+(\([^)]*\)|.*)"
                     r"|import[ \t]+([\w.]+))", re.MULTILINE)


def compiled_sources(root: Path) -> list[Path]:
    """The files of the package at ``root`` that compiled code can see: the modules that
    compile code (they import numba or the package's ``jit``) and every module of the package
    they import, transitively. A superset (an import in a docstring counts too), found by
    reading the import statements, not by importing."""
    files = {".".join(p.relative_to(root).with_suffix("").parts).removesuffix("__init__")
             .rstrip("."): p for p in root.rglob("*.py")}
    compiles, imports = set(), {}
    for name, path in files.items():
        here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        imports[name] = found = []
        text = path.read_bytes().decode("utf-8", "replace")   # a stray byte must not stop it
        for source, names, module in _IMPORT.findall(text):
            source = source or module
            if source == "numba" or source.startswith("numba.") or source.lstrip(".") == "jit":
                compiles.add(name)
            if source.startswith("."):   # relative: as many packages up as dots, less one
                dots = len(source) - len(source.lstrip("."))
                base = ".".join([*here[:len(here) - dots + 1], source[dots:]]).strip(".")
            elif source == "cooplift" or source.startswith("cooplift."):
                base = source.removeprefix("cooplift").lstrip(".")
            else:
                continue
            found.append(base)
            found.extend(f"{base}.{n}".lstrip(".") for n in re.findall(r"\w+", names))
    seen, todo = set(), sorted(compiles)
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(m for m in imports[name] if m in files)
    return sorted(files[name] for name in seen)


def source_key(root: Path) -> str:
    """A hash of the compiled sources of the package at ``root`` (their paths and bytes)."""
    digest = hashlib.sha1()
    for path in compiled_sources(root):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def configure() -> None:
    """Point numba's cache at a directory named by :func:`source_key` (unless the user chose
    one with NUMBA_CACHE_DIR), and turn numba's colouring of error messages off. Through the
    environment, so that numba need not be imported here (it reads both when imported; worker
    processes inherit them), and on numba's config too where numba is already imported (the
    cache directory; the colouring is then left as it is)."""
    # numba builds an error message for every overload it tries and rejects while typing;
    # with colorama installed, each colours it and so re-initialises the terminal twice
    # (10 000 times in a first compile of thesis/3.2.3, 3-5 % of it)
    os.environ.setdefault("NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING", "1")
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    cache = str(base / "cooplift" / "numba" / source_key(Path(__file__).parent))
    os.environ["NUMBA_CACHE_DIR"] = cache
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = cache
