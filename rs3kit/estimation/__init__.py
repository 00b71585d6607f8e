"""Estimators whose beliefs supply the controller's scenarios (belief-space control).

:class:`Estimator` is the interface (``reset``, ``predict(u)``, ``update(z)``,
``belief``); :class:`Belief` is a Gaussian or weighted-particle distribution
over the augmented state ``y = [x, phi]`` that samples scenarios of initial
state and parameters. Built in: :class:`StateFeedback`,
:class:`ParticleFilter` (with parameter estimation), and the filterpy
adapters :class:`KalmanFilter` and :class:`UnscentedKalmanFilter`.
"""

from rs3kit.estimation.base import Estimator
from rs3kit.estimation.belief import Belief, gaussian_prior
from rs3kit.estimation.kalman import KalmanFilter, UnscentedKalmanFilter
from rs3kit.estimation.measurement import (
    FullStateMeasurement,
    FunctionMeasurement,
    LinearMeasurement,
    MeasurementModel,
)
from rs3kit.estimation.particle import ParticleFilter
from rs3kit.estimation.resampling import (
    RESAMPLERS,
    effective_sample_size,
    multinomial_resample,
    normalize_log_weights,
    residual_resample,
    stratified_resample,
    systematic_resample,
)
from rs3kit.estimation.state_feedback import StateFeedback

__all__ = [
    "RESAMPLERS",
    "Belief",
    "Estimator",
    "FullStateMeasurement",
    "FunctionMeasurement",
    "KalmanFilter",
    "LinearMeasurement",
    "MeasurementModel",
    "ParticleFilter",
    "StateFeedback",
    "UnscentedKalmanFilter",
    "effective_sample_size",
    "gaussian_prior",
    "multinomial_resample",
    "normalize_log_weights",
    "residual_resample",
    "stratified_resample",
    "systematic_resample",
]
