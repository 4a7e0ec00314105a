"""The one ``njit`` decorator of the package, and where its compiled kernels are cached.

Every kernel is compiled by numba (``nopython``, ``nogil``) and cached on disk, so that a second process
does not compile again. Numba's own cache sits next to the source file and is keyed by that file alone;
two things go wrong with that here: an FMU is unzipped to a fresh temporary directory on every run (a new
path, a cold cache), and a kernel that calls a kernel of another file is not recompiled when only the
callee changed. So the kernels of this package use their own cache locator: the cache lives in

    $ANCF_MODEL_CACHE_DIR, else $XDG_CACHE_HOME/cms-ancf-fmu, else ~/.cache/cms-ancf-fmu
        /<package name>/<hash of every source file of the package>/

and its freshness stamp is that hash. The same library content finds the same cache wherever it is
unpacked; any change of any file starts a new one. If that directory cannot be written, numba's default
locators apply (which may mean compiling again in each process).

``NUMBA_DISABLE_JIT=1`` turns every kernel into plain Python (slow, but a debugger can step through it).
Without numba installed, ``njit`` returns the plain Python function (``HAVE_NUMBA`` is False): what builds
a model (systems, layouts, the native plan) runs as it is; the kernels run, very slowly, if called. The
FMUs' frozen builder ships without numba: it builds plans and never steps.
"""
import hashlib
import os
from pathlib import Path

try:
    import numba
    from numba.core import caching as _caching
except ImportError:         # numba absent: plain Python kernels
    numba = _caching = None
HAVE_NUMBA = numba is not None

PACKAGE_DIR = Path(__file__).resolve().parent.parent
PACKAGE_NAME = PACKAGE_DIR.name


def _source_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


SOURCE_HASH = _source_hash()


def cache_root() -> Path:
    base = os.environ.get("ANCF_MODEL_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        base = os.path.join(xdg, "cms-ancf-fmu")
    return Path(base)


CACHE_DIR = cache_root() / PACKAGE_NAME / SOURCE_HASH

_Locator = getattr(_caching, "_CacheLocator") if HAVE_NUMBA else object


class PackageCacheLocator(_Locator):
    """Cache of this package's kernels, keyed by the package's content, not by its path."""

    def __init__(self, py_func, py_file):
        self._lineno = py_func.__code__.co_firstlineno
        relative = Path(py_file).resolve().relative_to(PACKAGE_DIR)
        self._cache_path = str(CACHE_DIR / relative.parent)

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return SOURCE_HASH

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            Path(py_file).resolve().relative_to(PACKAGE_DIR)
        except ValueError:
            return None  # not one of ours: numba's own locators decide
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


if HAVE_NUMBA:
    _impl = getattr(_caching, "CacheImpl", None) or getattr(_caching, "_CacheImpl")
    if not any(c.__name__ == "PackageCacheLocator" and getattr(c, "__module__", "") == __name__
               for c in _impl._locator_classes):
        _impl._locator_classes.insert(0, PackageCacheLocator)


def njit(*args, refcounts=True, **kwargs):
    """``numba.njit`` with ``cache=True, nogil=True`` (usable bare or with options).

    ``refcounts=False`` compiles the kernel without numba's reference counting of arrays (its ``_nrt``
    flag): every slice, view or array passed on costs an atomic increment and decrement otherwise, which in
    the step's small kernels is a good part of their time. Only for kernels that allocate no array (numba
    refuses to compile that) and return none, nor call a non-inlined kernel that returns one: the arrays
    they see belong to their caller, which holds them for the call."""
    if not HAVE_NUMBA:
        return args[0] if args and callable(args[0]) and not kwargs else (lambda function: function)
    options = dict(cache=True, nogil=True)
    if not refcounts:
        options["_nrt"] = False
    if args and callable(args[0]) and not kwargs:
        return numba.njit(**options)(args[0])
    options.update(kwargs)
    return numba.njit(*args, **options)
