"""Sampling distributions over flattened policy parameters ``(N, D)``.

The base class :class:`SamplingDistribution` is the exponential-family
contract for user subclasses (four members to implement);
:class:`TimeIndexedDistribution` adds the paper's shift for time-indexed
policy parameters, and :func:`shift_blocks` shifts one time-blocked vector.
The built-ins, all time-indexed, are :class:`Gaussian` (fixed
covariance, diagonal or full), :class:`AdaptiveGaussian` (diagonal, variances
searched too) and :class:`TruncatedGaussian` (box bounds, feasible samples);
:func:`colored_noise_gaussian` makes a :class:`Gaussian` whose plans are
``1/f^beta`` noise over the horizon (smooth for ``beta`` of 1 and more),
and :class:`ColoredGaussian` is iCEM's sampler (that correlation, adaptive
per-step variances).
"""

from rs3kit.sampling.base import SamplingDistribution, TimeIndexedDistribution, shift_blocks
from rs3kit.sampling.colored import (
    ColoredGaussian,
    colored_noise_covariance,
    colored_noise_gaussian,
)
from rs3kit.sampling.gaussian import AdaptiveGaussian, Gaussian
from rs3kit.sampling.truncated import TruncatedGaussian

__all__ = [
    "AdaptiveGaussian",
    "ColoredGaussian",
    "Gaussian",
    "SamplingDistribution",
    "TimeIndexedDistribution",
    "TruncatedGaussian",
    "colored_noise_covariance",
    "colored_noise_gaussian",
    "shift_blocks",
]
