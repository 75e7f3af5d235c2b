"""The compiled helpers (cooplift.jit): one helper called from Python and from compiled code
gives the same numbers in fresh and cached processes. The two callers get two compiled forms
(compiled code calls one without a CPython wrapper), which must not overwrite each other in
the on-disk cache."""

import json
import os
import subprocess
import sys

import numpy as np
from scipy.spatial.transform import Rotation

P, Q = (0.9, 0.1, -0.2, 0.3), (0.5, 0.5, 0.5, 0.5)

SCRIPT = f"""
import json, sys
from numba import njit
from cooplift.geometry import qmul

@njit(cache=True)
def compiled(p, q):
    return qmul(p, q)

p, q = {P}, {Q}
calls = {{"compiled": lambda: compiled(p, q), "python": lambda: qmul(p, q)}}
print(json.dumps([calls[c]() for c in sys.argv[1:]]))
"""


def test_a_helper_called_from_python_and_from_compiled_code_fresh_and_cached(tmp_path):
    script = tmp_path / "caller.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    p = Rotation.from_quat(np.roll(P, -1) / np.linalg.norm(P))
    q = Rotation.from_quat(np.roll(Q, -1))
    ref = np.roll((p * q).as_quat(), 1) * np.linalg.norm(P)   # scalar first, |p q| = |p| |q|
    for order in (["compiled", "python"], ["python", "compiled"], ["python", "compiled"]):
        out = subprocess.run([sys.executable, str(script), *order], env=env, cwd=tmp_path,
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
        for quat in json.loads(out.stdout):
            quat = np.array(quat) * np.sign(quat[0] * ref[0])
            np.testing.assert_allclose(quat, ref, rtol=0, atol=1e-15)


def _compiled_functions(module):
    """The numba dispatchers defined in ``module`` (a helper's twin included)."""
    from numba.core.registry import CPUDispatcher

    found = [v for v in vars(module).values() if isinstance(v, CPUDispatcher)
             and v.py_func.__module__ == module.__name__]
    return found + [f.compiled for f in found if hasattr(f, "compiled")]


def _globals_read(code):
    """The global names a function's code (its nested functions included) reads."""
    names = set(code.co_names)
    for const in code.co_consts:
        if hasattr(const, "co_names"):
            names |= _globals_read(const)
    return names


def test_the_cache_key_covers_every_module_compiled_code_reads():
    """Every module that defines compiled code, and the module of every function, class or
    module such code reads as a global, is among the sources the cache directory is keyed on
    (_jitcache.compiled_sources reads them off the import statements, without importing)."""
    import importlib
    import inspect
    import pkgutil
    from pathlib import Path

    import cooplift
    from cooplift._jitcache import compiled_sources

    root = Path(cooplift.__file__).parent
    keyed = {p.resolve() for p in compiled_sources(root)}
    modules = [importlib.import_module(m.name) for m in
               pkgutil.walk_packages(cooplift.__path__, "cooplift.")
               if m.name != "cooplift.__main__"]   # which would run the command line
    functions = [f for m in modules for f in _compiled_functions(m)]
    assert len(functions) > 150   # the plant, the laws, the kernels, their helpers
    read = set()
    for f in functions:
        assert Path(inspect.getfile(f.py_func)).resolve() in keyed, f.py_func.__qualname__
        for name in _globals_read(f.py_func.__code__):
            value = f.py_func.__globals__.get(name)
            source = value if inspect.ismodule(value) else inspect.getmodule(value)
            if source is not None and source.__name__.startswith("cooplift"):
                read.add(Path(source.__file__).resolve())
    assert read and read <= keyed, sorted(map(str, read - keyed))


def test_an_edit_outside_the_compiled_sources_keeps_the_cache(tmp_path):
    """The cache key changes with an edit to a compiled module or to any module it imports,
    not with an edit to the command line, the schema or the assembly (whose records reach
    compiled code as arguments, typed at each call); a new compiling module brings its
    imports in."""
    import shutil
    from pathlib import Path

    import cooplift
    from cooplift._jitcache import source_key

    pkg = tmp_path / "cooplift"
    shutil.copytree(Path(cooplift.__file__).parent, pkg)

    def key_after(path, text):
        with open(pkg / path, "a") as f:
            f.write(text)
        return source_key(pkg)

    key = source_key(pkg)
    for path, changes in [("cli.py", False), ("reproduce.py", False), ("loading.py", False),
                          ("schema/team.py", False), ("assembly.py", False),   # run time values
                          ("envs/copies.py", False),     # calls kernels, compiles none
                          ("vec3.py", True),             # imported by compiled modules
                          ("models/vehicle.py", True),   # compiles code itself
                          ("loading.py", False)]:
        new = key_after(path, "\nEDITED = 1\n")
        assert (new != key) == changes, path
        key = new
    (pkg / "models" / "new_law.py").write_text("from ..jit import jit\nfrom .. import loading\n")
    assert key_after("loading.py", "\nEDITED = 2\n") != key   # now compiled code imports it


def test_numba_disable_jit_runs_the_same_code_as_plain_python(tmp_path):
    """NUMBA_DISABLE_JIT=1 (the README's way to debug the compiled core) runs the kernels as
    Python: 0.05 s of four structures, fixed-step and Dormand-Prince, give the compiled bits,
    the geometric loop of 3.2.3 within 1e-11 relative (measured 1.6e-12: its libm calls differ
    from LLVM's in the last bits). It raised AttributeError before (integrate._NRT)."""
    import cooplift as cl

    names = ["thesis/3.2.2", "thesis/5.5.3-a", "vehicles/4.2.5-rotors", "thesis/3.2.3"]
    short = {"simulation.t_final": 0.05}
    code = ("import sys, numpy as np, cooplift as cl; "
            "np.savez(sys.argv[1], *[cl.simulate(cl.variant(cl.load_scenario(n), "
            f"{short!r})).states for n in sys.argv[2:]])")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    done = subprocess.run([sys.executable, "-c", code, str(tmp_path / "plain.npz"), *names],
                          env=env, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    plain = np.load(tmp_path / "plain.npz")
    for k, name in enumerate(names):
        Y = cl.simulate(cl.variant(cl.load_scenario(name), short)).states
        Y_plain = plain[f"arr_{k}"]
        assert Y.shape == Y_plain.shape == (6, Y.shape[1]), name
        if name == "thesis/3.2.3":
            np.testing.assert_allclose(Y_plain, Y, rtol=0, atol=1e-11 * np.abs(Y).max())
        else:
            np.testing.assert_array_equal(Y_plain, Y, err_msg=name)
