"""Compile generated C into shared libraries, cached per user.

Libraries live in ``$RS3KIT_CACHE_DIR`` (default ``~/.cache/rs3kit`` or
``$XDG_CACHE_HOME/rs3kit``), named by a hash of the source, the compiler's
version, the flags and the CPU (``-march=native`` builds for the machine that
compiles). A build is written under a temporary name and renamed into place,
so concurrent processes never see a partial file. ``RS3KIT_CC`` (or ``CC``)
selects the compiler; ``gcc`` by default.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

from rs3kit.exceptions import CompilationError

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
    """The per-user directory of compiled kernels (created if missing).

    Returns
    -------
    pathlib.Path
        ``$RS3KIT_CACHE_DIR``, else ``$XDG_CACHE_HOME/rs3kit``, else
        ``~/.cache/rs3kit``.
    """
    root = os.environ.get("RS3KIT_CACHE_DIR")
    if root:
        path = Path(root)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        path = Path(base) / "rs3kit"
    path.mkdir(parents=True, exist_ok=True)
    return path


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


def _compile(source: str, flags: tuple[str, ...], libraries: tuple[str, ...], target: Path) -> None:
    """Compile ``source`` into the shared library ``target``, atomically.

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
            os.replace(partial, target)
        except OSError as error:
            partial.unlink(missing_ok=True)
            message = f"cannot write the kernel to {target}: {error}"
            raise BuildFailure(message) from error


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
        _compile(probe, _BASE_FLAGS, ("mvec", "m"), cache_dir() / f"probe-{key}.so")
        answer = True
    except (CompilationError, OSError):
        answer = False
    marker.with_suffix(f".{answer}").touch()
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
    CompilationError
        If the source does not compile.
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
    if not target.exists():
        _compile(source, flags, libraries, target)
    # Threads that wait for work sleep instead of spinning: a spinning OpenMP
    # worker steals the core a descheduled sibling (or another job) needs.
    # libgomp reads this when it is first loaded, with the first kernel; a
    # value the user set is kept.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    library = ctypes.CDLL(str(target))
    _LOADED[target] = library
    return library
