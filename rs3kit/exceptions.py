"""Exceptions and warnings raised by rs3kit."""

from __future__ import annotations

__all__ = [
    "CacheWarning",
    "CompilationError",
    "DegeneracyWarning",
    "FallbackWarning",
    "ShapeError",
    "StepSizeWarning",
    "StoreWarning",
    "TailWarning",
]


class ShapeError(ValueError):
    """An array argument has the wrong rank or size.

    Raised by every public rs3kit function that receives an array whose shape
    breaks the documented contract. It subclasses :class:`ValueError`, so
    ``except ValueError`` catches it too.
    """


class StepSizeWarning(UserWarning):
    """A step-size schedule breaks the stochastic-approximation conditions.

    The convergence theory of gradient-based adaptive stochastic search asks
    for steps with ``sum(alpha_k) = inf`` and ``sum(alpha_k**2) < inf``; for
    ``alpha_k = a / (k + A)**p`` that is ``0.5 < p <= 1``. A schedule outside
    that range still runs, with this warning.
    """


class CompilationError(RuntimeError):
    """A symbolic model could not be turned into a kernel.

    Raised when the model uses an operation the code generator does not
    translate, or when the C compiler fails on generated source (the message
    carries the compiler's output).
    """


class FallbackWarning(UserWarning):
    """No C compiler could be used: rollouts run on the slower numpy backend.

    Issued once per process when ``backend="auto"`` cannot build the compiled
    kernel. The numpy backend evaluates the same instruction list and agrees
    with the compiled kernel to ``rtol=1e-9``.
    """


class CacheWarning(UserWarning):
    """The kernel cache was not used as it stood.

    Issued when the cache folder is unsafe (owned by another user, or
    writable by the group or others) or unusable, so kernels are built in a
    private folder of this process instead, and when a cached kernel fails
    its content check (changed, truncated, replaced) or its load and is
    rebuilt. See the guide's "The kernel cache" for the security model.
    """


class DegeneracyWarning(UserWarning):
    """A particle filter degenerated and recovered.

    Issued when every particle lost its weight (the filter restarts from its
    prior) or when a measurement lies so far outside the particle cloud that
    every weight would underflow (the update continues in log space). Either
    way the belief stays finite; the filter may have lost track of the state.
    """


class StoreWarning(UserWarning):
    """A stored sweep record could not be used.

    Issued by :meth:`rs3kit.experiments.ResultStore.done_keys` for a record
    in ``done/`` that does not parse or does not match its task (truncated,
    foreign, or written by another rs3kit version): the file is moved to
    ``quarantine/`` and its task runs again.
    """


class TailWarning(UserWarning):
    """A CVaR estimated over so few scenarios that its tail holds fewer than two.

    ``CVaR(gamma)`` over ``M`` equally likely scenarios averages the worst
    ``(1 - gamma) M`` of them; below two it is (close to) the single worst
    one, a noisy objective that the search drives down on exactly the
    scenarios it sees. Raised by :class:`~rs3kit.RS3Controller`.
    """
