"""The compile layer: the only code that builds or calls compiled functions.

:func:`compile_rollout` turns a model, a cost and a policy into a batched
rollout ``(x0, params, blocks, noise) -> costs (N, M)`` that follows the
:class:`Rollout` protocol: the fused :class:`CompiledRollout` when all
three are symbolic (CasADi), else the :class:`SteppedRollout`, which runs
the time loop in Python with one batched call of the policy, the cost and
the model per step (a numpy model, a neural policy). :func:`compile_step`
compiles a symbolic model's one-step map for batches. The generated C works
on blocks of 8 samples so that every operation is a vector instruction; a
numpy translation of the same graph serves where no C compiler is
available. :class:`KernelIteration` runs a whole search iteration of the
controller in one call of the fused kernel: Philox-random candidates and
noise, the rollouts and the built-in risks. :func:`step_function` gives the
CasADi function of a model's step, for Jacobians. With
``backend="torch"`` the same programs run as torch code on a CPU or a GPU
(:class:`TorchRollout`), and :class:`TorchIteration` runs the search
iteration on that device; torch is imported only when one is made. Every
built-in rollout also predicts scenarios in closed loop under a
:class:`Tube`: an ancillary feedback around each candidate's nominal
trajectory.
"""

from rs3kit.compile.graph import step_function
from rs3kit.compile.iteration import IterationDraw, KernelIteration, kernel_iteration, normal_box
from rs3kit.compile.protocol import (
    ConstrainedRollout,
    RecordingRollout,
    Rollout,
    RolloutResult,
    Tube,
)
from rs3kit.compile.rollout import CompiledRollout, CompiledStep, compile_rollout, compile_step
from rs3kit.compile.stepped import SteppedRollout
from rs3kit.compile.torch_backend import COMPILE_MODES, TorchRollout
from rs3kit.compile.torch_iteration import TorchDraw, TorchIteration

__all__ = [
    "COMPILE_MODES",
    "CompiledRollout",
    "CompiledStep",
    "ConstrainedRollout",
    "IterationDraw",
    "KernelIteration",
    "RecordingRollout",
    "Rollout",
    "RolloutResult",
    "SteppedRollout",
    "TorchDraw",
    "TorchIteration",
    "TorchRollout",
    "Tube",
    "compile_rollout",
    "compile_step",
    "kernel_iteration",
    "normal_box",
    "step_function",
]
