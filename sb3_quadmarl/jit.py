"""numba's on-disk cache, keyed on every source a kernel can inline (numba's own stamp is the kernel file's
mtime and size, so an edit to an inlined ``mixer.py`` left its cached callers stale): each ``cache=True`` kernel
under a registered root is stamped with a hash of the root's kernel folders. Import it before any kernel."""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from numba.core import caching

PACKAGE_ROOT = Path(__file__).resolve().parent
KERNEL_DIRS = ("dynamics", "envs")  # every folder whose files the package's kernels import
_ROOTS: dict[Path, tuple[str, ...]] = {}


def register_kernel_package(root: Path, kernel_dirs: tuple[str, ...] = (".",)) -> None:
    """Stamp the cached kernels of every file under ``root`` with the sources of ``kernel_dirs``.

    :param root: a package folder; its kernels must be decorated after this call.
    :param kernel_dirs: folders (relative to ``root``) holding every file those kernels inline.
    """
    _ROOTS[Path(root).resolve()] = tuple(kernel_dirs)
    sources_stamp.cache_clear()


def _root_of(py_file: str) -> Path | None:
    path = Path(py_file).resolve()
    return next((root for root in _ROOTS if path.is_relative_to(root)), None)


@lru_cache(maxsize=None)
def sources_stamp(root: Path) -> str:
    """SHA-256 of the names and contents of the ``.py`` files in ``root``'s kernel folders.

    :param root: a root given to :func:`register_kernel_package`.
    """
    digest = hashlib.sha256()
    for folder in _ROOTS[root]:
        for path in sorted((root / folder).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


class _PackageStamp:
    """Mixin for numba's source-file locators: the stamp covers the whole package's kernel sources."""

    _py_file: str

    def get_source_stamp(self) -> str:
        return sources_stamp(_root_of(self._py_file))

    @classmethod
    def from_function(cls, py_func, py_file):  # noqa: ANN001, ANN206 - numba's signature
        if _root_of(py_file) is None:
            return None
        return super().from_function(py_func, py_file)


# numba's locators of NUMBA_CACHE_DIR, the package's __pycache__ and the user-wide cache, stamped on the package's sources
LOCATORS = tuple(type(f"Package{base.__name__}", (_PackageStamp, base), {})
                 for base in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator))


def install() -> None:
    """Put the package locators ahead of numba's own (idempotent)."""
    rest = [cls for cls in caching.CacheImpl._locator_classes if cls not in LOCATORS]
    caching.CacheImpl._locator_classes = [*LOCATORS, *rest]


register_kernel_package(PACKAGE_ROOT, KERNEL_DIRS)
install()
