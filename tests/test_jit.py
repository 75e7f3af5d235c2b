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
