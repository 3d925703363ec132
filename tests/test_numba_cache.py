"""numba's disk cache cannot go stale: an edit to an inlined kernel recompiles its callers."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sb3_quadmarl import jit
from sb3_quadmarl.dynamics import eom, mixer
from sb3_quadmarl.envs import errors, tasks

pytestmark = pytest.mark.slow  # trains models or runs the CLIs end to end

JIT_FILE = Path(jit.__file__)

# a two-module package as the dynamics are: the caller inlines a kernel of another file
HELPER = "from numba import njit\n\n@njit(cache=True, inline='always')\ndef k():\n    return {value}\n"
CALLER = "from numba import njit\nfrom kpkg.helper import k\n\n@njit(cache=True)\ndef f():\n    return k() + 1.0\n"
INIT = textwrap.dedent(f"""
    import importlib.util, os
    from pathlib import Path
    if os.environ.get("STAMP_PACKAGE") == "1":  # load sb3_quadmarl/jit.py alone: no torch import
        spec = importlib.util.spec_from_file_location("quadmarl_jit", {str(JIT_FILE)!r})
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        mod.register_kernel_package(Path(__file__).parent)
""")


def _write_package(root: Path, value: float) -> None:
    pkg = root / "kpkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text(INIT)
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "helper.py").write_text(HELPER.format(value=value))


def _run(root: Path, stamp_package: bool) -> float:
    env = {**os.environ, "PYTHONPATH": str(root), "STAMP_PACKAGE": "1" if stamp_package else "0"}
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", "import kpkg.caller as c; print(c.f())"], env=env,
                         capture_output=True, text=True, timeout=300, check=True)
    return float(out.stdout.strip())


@pytest.mark.parametrize("stamp_package", [False, True], ids=["numba's stamp", "package stamp"])
def test_an_edit_to_an_inlined_kernel_reaches_its_cached_caller(tmp_path: Path, stamp_package: bool) -> None:
    """Edit the inlined helper between two processes: numba's own stamp keeps the caller's stale
    machine code (what happened to rk4_step after an edit of mixer.py); the package stamp does not."""
    _write_package(tmp_path, 1.0)
    assert _run(tmp_path, stamp_package) == 2.0
    assert list((tmp_path / "kpkg" / "__pycache__").glob("caller.f-*.nbi")), "the caller was cached on disk"
    _write_package(tmp_path, 5.0)
    assert _run(tmp_path, stamp_package) == (6.0 if stamp_package else 2.0)
    assert _run(tmp_path, stamp_package) == (6.0 if stamp_package else 2.0)  # and the recompiled cache is reused


def test_the_stamp_follows_every_kernel_source(tmp_path: Path) -> None:
    """A copy of the package's kernel folders gets a new stamp when the mixer changes, and the same
    stamp when nothing changed."""
    for folder in jit.KERNEL_DIRS:
        shutil.copytree(jit.PACKAGE_ROOT / folder, tmp_path / folder, ignore=shutil.ignore_patterns("__pycache__"))
    try:
        jit.register_kernel_package(tmp_path, jit.KERNEL_DIRS)
        assert jit.sources_stamp(tmp_path.resolve()) == jit.sources_stamp(jit.PACKAGE_ROOT)
        path = tmp_path / "dynamics" / "mixer.py"
        path.write_text(path.read_text() + "\n# an edit\n")
        jit.sources_stamp.cache_clear()
        assert jit.sources_stamp(tmp_path.resolve()) != jit.sources_stamp(jit.PACKAGE_ROOT)
    finally:
        jit._ROOTS.pop(tmp_path.resolve(), None)
        jit.sources_stamp.cache_clear()


@pytest.mark.parametrize("kernel", [eom.rk4_step, eom.equations_of_motion, mixer.allocate_thrusts, errors.compute_errors,
                                    tasks.decoupled_moments], ids=lambda k: k.py_func.__name__)
def test_every_cached_kernel_of_the_package_uses_the_package_stamp(kernel) -> None:  # noqa: ANN001
    locator = kernel._cache._impl.locator
    assert isinstance(locator, jit._PackageStamp), type(locator).__name__  # keyed on the package's kernels, not its own file
