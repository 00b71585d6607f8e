"""Compile generated C into shared libraries, cached per user.

Libraries live in ``$RS3KIT_CACHE_DIR`` (default ``~/.cache/rs3kit`` or
``$XDG_CACHE_HOME/rs3kit``), named by a hash of the source, the compiler's
version, the flags and the CPU (``-march=native`` builds for the machine that
compiles). ``RS3KIT_CC`` (or ``CC``) selects the compiler; ``gcc`` by default.

Loading a shared library runs its code, so the cache is guarded:

- the folder is created ``0700``; one that belongs to another user or that
  the group or others may write (or that lies in such a folder, unless it is
  sticky like ``/tmp``) is refused with a :class:`CacheWarning`,
  and the process builds its kernels in a private temporary folder instead;
- a kernel is written ``0600`` under a temporary name and renamed into
  place, so no process ever sees a partial file, and concurrent builds of
  one kernel end with one good kernel;
- the SHA-256 of each kernel is recorded beside it when it is built
  (``kernel-KEY.sha256``, holding the key and the digest) and checked before
  every load: a changed, truncated or swapped file, or one that fails to
  load, is rebuilt once with a :class:`CacheWarning` (a kernel without a
  record, from an earlier rs3kit, is rebuilt silently); if that fails too,
  :class:`BuildFailure` is raised, which ``backend="auto"`` turns into the
  numpy backend.
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import hashlib
import os
import platform
import shutil
import stat
import subprocess
import tempfile
import warnings
from pathlib import Path

from rs3kit.exceptions import CacheWarning, CompilationError

__all__ = [
    "BuildFailure",
    "CompilerUnavailable",
    "cache_dir",
    "compiler",
    "load_library",
    "vector_math_available",
]

# -fno-math-errno and -fno-trapping-math let GCC vectorise sqrt, floor and
# friends; neither changes a computed value. Without the sin and cos builtins
# (double and float) GCC does not fuse them into a scalar sincos or sincosf
# (the kernels declare them const instead). On AVX-512 machines GCC would
# otherwise prefer 256-bit vectors; the kernels' lane blocks are sized to the
# full registers (RS3_VECTOR_BYTES in the generated C).
_BASE_FLAGS = (
    "-O3",
    "-march=native",
    "-fPIC",
    "-shared",
    "-fopenmp",
    "-fno-math-errno",
    "-fno-trapping-math",
    "-fno-builtin-sin",
    "-fno-builtin-cos",
    "-fno-builtin-sinf",
    "-fno-builtin-cosf",
    *(("-mprefer-vector-width=512",) if platform.machine() in ("x86_64", "AMD64") else ()),
)
_STRICT_FLAGS = ("-ffp-contract=off",)
_LOADED: dict[Path, ctypes.CDLL] = {}


class CompilerUnavailable(CompilationError):  # noqa: N818 (it is an error)
    """No working C compiler was found."""


class BuildFailure(CompilationError):  # noqa: N818 (it is an error)
    """The C compiler ran but could not build or place the library."""


def cache_dir() -> Path:
    """The per-user folder of compiled kernels (created ``0700`` if missing).

    Returns
    -------
    pathlib.Path
        ``$RS3KIT_CACHE_DIR``, else ``$XDG_CACHE_HOME/rs3kit``, else
        ``~/.cache/rs3kit``; or, when that folder is unsafe or unusable, a
        private temporary folder of this process (with a
        :class:`~rs3kit.exceptions.CacheWarning`, once per folder and reason).

    Raises
    ------
    BuildFailure
        If no usable folder can be made at all.
    """
    root = os.environ.get("RS3KIT_CACHE_DIR")
    if root:
        path = Path(root)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        path = Path(base) / "rs3kit"
    problem = _unsafe(path)
    if problem is None:
        return path
    if (path, problem) not in _WARNED:
        _WARNED.add((path, problem))
        message = (
            f"kernel cache refused: {problem}; this process builds its kernels in a private "
            "folder instead (set RS3KIT_CACHE_DIR to a folder only you can write)"
        )
        warnings.warn(message, CacheWarning, stacklevel=2)
    return _private_dir()


_WARNED: set[tuple[Path, str]] = set()


def _unsafe(path: Path) -> str | None:
    """Why ``path`` cannot hold kernels (``None``: it can), creating it ``0700``."""
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = path.stat()
    except FileExistsError:
        return f"{path} is not a folder"
    except OSError as error:
        return f"cannot create {path} ({error.strerror or error})"
    if not stat.S_ISDIR(info.st_mode):
        return f"{path} is not a folder"
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        return f"{path} belongs to another user (uid {info.st_uid})"
    if info.st_mode & 0o022:
        return f"{path} is writable by its group or others (mode {stat.S_IMODE(info.st_mode):o})"
    if not os.access(path, os.W_OK | os.X_OK):
        return f"{path} is not writable"
    # Whoever may rename a parent's entries may swap the whole cache for
    # theirs: every parent must belong to root or to us, and be writable by
    # no one else unless sticky (/tmp).
    for parent in path.resolve().parents:
        info = parent.stat()
        if hasattr(os, "getuid") and info.st_uid not in (0, os.getuid()):
            return f"{path} lies in {parent}, which belongs to another user (uid {info.st_uid})"
        if info.st_mode & 0o022 and not info.st_mode & stat.S_ISVTX:
            return f"{path} lies in {parent}, which its group or others may write"
    return None


@functools.cache
def _private_dir() -> Path:
    """A folder of this process only (``0700``, removed when the process exits)."""
    try:
        folder = Path(tempfile.mkdtemp(prefix="rs3kit-kernels-"))
    except OSError as error:
        message = f"no usable kernel cache: cannot make a private folder ({error})"
        raise BuildFailure(message) from error
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


@functools.cache
def compiler() -> tuple[str, str]:
    """The C compiler and its version line.

    Returns
    -------
    path : str
        The compiler executable.
    version : str
        The first line of ``--version``.

    Raises
    ------
    CompilerUnavailable
        If no compiler runs.
    """
    name = os.environ.get("RS3KIT_CC") or os.environ.get("CC") or "gcc"
    path = shutil.which(name)
    if path is None:
        message = f"no C compiler: {name!r} is not on PATH (set RS3KIT_CC)"
        raise CompilerUnavailable(message)
    try:
        done = subprocess.run([path, "--version"], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError) as error:
        message = f"the C compiler {path} does not run: {error}"
        raise CompilerUnavailable(message) from error
    return path, done.stdout.splitlines()[0] if done.stdout else path


@functools.cache
def _cpu() -> str:
    """What ``-march=native`` depends on: the machine and its CPU flags."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        info = ""
    keys = ("model name", "flags", "Features", "CPU implementer", "CPU architecture", "CPU part")
    lines = []
    for line in info.splitlines():
        if not line.strip():
            break  # the first processor describes them all
        if line.startswith(keys):
            lines.append(line)
    return platform.machine() + "|" + platform.processor() + "|" + "|".join(lines)


def _compile(
    source: str, flags: tuple[str, ...], libraries: tuple[str, ...], target: Path, key: str
) -> None:
    """Compile ``source`` into the shared library ``target``, atomically.

    The library is written ``0600`` under a temporary name and renamed into
    place; then its key and SHA-256 are recorded beside it.

    Parameters
    ----------
    source : str
        C source.
    flags : tuple of str
        Compiler flags.
    libraries : tuple of str
        Libraries to link (``"m"`` for ``-lm``).
    target : pathlib.Path
        The library to write.
    key : str
        The cache key of the build (recorded with the digest).

    Raises
    ------
    CompilationError
        If the compiler fails.
    """
    path, _ = compiler()
    with tempfile.TemporaryDirectory(prefix="rs3kit-") as work:
        c_file = Path(work) / "kernel.c"
        c_file.write_text(source)
        partial = target.with_name(f".{target.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
        command = [
            path,
            *flags,
            str(c_file),
            "-o",
            str(partial),
            *(f"-l{lib}" for lib in libraries),
        ]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0 or not partial.exists():
            partial.unlink(missing_ok=True)
            message = f"the C compiler failed ({' '.join(command)}):\n{done.stderr}"
            raise BuildFailure(message)
        try:
            os.chmod(partial, 0o600)
            digest = _digest(partial)
            os.replace(partial, target)
            _write_private(_record(target), f"{key} {digest}\n".encode())
        except OSError as error:
            partial.unlink(missing_ok=True)
            message = f"cannot write the kernel to {target}: {error}"
            raise BuildFailure(message) from error


def _digest(path: Path) -> str:
    """The SHA-256 of a file's bytes, in hex."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _record(target: Path) -> Path:
    """Where the key and digest of the kernel ``target`` are recorded."""
    return target.with_suffix(".sha256")


def _write_private(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically, readable by the owner only."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
    descriptor = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        with os.fdopen(descriptor, "wb") as handle:
            handle.write(data)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def _check(target: Path, key: str) -> str | None:
    """Why the cached kernel ``target`` may not be loaded (``None``: it may)."""
    try:
        recorded = _record(target).read_text().split()
        digest = _digest(target)
    except OSError as error:
        return f"cannot read it or its record ({error.strerror or error})"
    if recorded != [key, digest]:
        return "its content does not match the digest recorded when it was built"
    return None


@functools.cache
def vector_math_available() -> bool:
    """Whether glibc's vector math library (libmvec) links with this compiler.

    Returns
    -------
    bool
        True if a probe using ``#pragma omp declare simd`` ``sin`` links
        against ``-lmvec``.
    """
    probe = (
        "#pragma omp declare simd notinbranch\ndouble sin(double);\n"
        "#include <math.h>\n"
        "void probe(double *x) {\n#pragma omp simd\n"
        "for (int i = 0; i < 8; ++i) x[i] = sin(x[i]);\n}\n"
    )
    key = hashlib.sha256((probe + compiler()[1] + _cpu()).encode()).hexdigest()[:16]
    marker = cache_dir() / f"mvec-{key}"
    for answer in (True, False):
        if marker.with_suffix(f".{answer}").exists():
            return answer
    try:
        _compile(probe, _BASE_FLAGS, ("mvec", "m"), cache_dir() / f"probe-{key}.so", key)
        answer = True
    except (CompilationError, OSError):
        answer = False
    marker.with_suffix(f".{answer}").touch(mode=0o600)
    return answer


def load_library(source: str, *, strict: bool) -> ctypes.CDLL:
    """Build (or find in the cache) and load the library of ``source``.

    Parameters
    ----------
    source : str
        Generated C source.
    strict : bool
        Build without FMA contraction and without vector math, so the kernel
        rounds exactly like the numpy backend.

    Returns
    -------
    ctypes.CDLL
        The loaded library (one per source and process).

    Raises
    ------
    CompilerUnavailable
        If no compiler runs.
    BuildFailure
        If the source does not compile, or the kernel cannot be written,
        checked or loaded even after one rebuild.
    """
    path, version = compiler()
    flags = _BASE_FLAGS + (_STRICT_FLAGS if strict else ())
    libraries = ("m",) if strict or not vector_math_available() else ("mvec", "m")
    key = hashlib.sha256(
        "\n".join([source, path, version, " ".join(flags), " ".join(libraries), _cpu()]).encode()
    ).hexdigest()[:24]
    target = cache_dir() / f"kernel-{key}.so"
    if target in _LOADED:
        return _LOADED[target]
    # Threads that wait for work sleep instead of spinning: a spinning OpenMP
    # worker steals the core a descheduled sibling (or another job) needs.
    # libgomp reads this when it is first loaded, with the first kernel; a
    # value the user set is kept.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

    def build() -> None:
        _compile(source, flags, libraries, target, key)
        problem = _check(target, key)
        if problem is not None:
            message = f"the kernel {target.name} just built fails its check: {problem}"
            raise BuildFailure(message)

    built = False
    if not (target.exists() and _record(target).exists()):
        build()  # new, or left by an rs3kit that kept no record
        built = True
    else:
        problem = _check(target, key)
        if problem is not None:
            _rebuilding(target, problem)
            build()
            built = True
    try:
        library = ctypes.CDLL(str(target))
    except OSError as error:
        if built:  # a fresh build that does not load: a rebuild cannot help
            message = f"cannot load the kernel {target}: {error}"
            raise BuildFailure(message) from error
        _rebuilding(target, f"it does not load ({error})")
        build()
        try:
            library = ctypes.CDLL(str(target))
        except OSError as again:
            message = f"cannot load the kernel {target}: {again}"
            raise BuildFailure(message) from again
    _LOADED[target] = library
    return library


def _rebuilding(target: Path, problem: str) -> None:
    """Warn that the cached kernel ``target`` is rebuilt, and why."""
    message = f"the cached kernel {target} is rebuilt: {problem}"
    warnings.warn(message, CacheWarning, stacklevel=4)
