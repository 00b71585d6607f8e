"""A torch network as the policy: the search runs over its flattened weights.

torch is optional: it is imported when a :class:`NeuralPolicy` is made, and
its absence then raises an :class:`ImportError` that says how to install it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_real
from rs3kit.exceptions import ShapeError
from rs3kit.policies.base import Policy
from rs3kit.sampling import Gaussian

__all__ = ["NeuralPolicy"]

FloatArray = NDArray[np.float64]

_INSTALL = (
    "NeuralPolicy needs torch: install the CPU build with `pip install torch==2.13.0` "
    '(or `pip install "rs3kit[torch]"`)'
)


def _torch() -> Any:
    """Import torch, or say how to install it."""
    try:
        import torch
    except ImportError as error:
        raise ImportError(_INSTALL) from error
    return torch


class NeuralPolicy(Policy):
    """A torch ``nn.Module`` mapping states ``(B, nx)`` to controls ``(B, nu)``.

    The search vector is the module's parameters flattened by
    ``torch.nn.utils.parameters_to_vector`` (``D`` entries, in
    ``module.parameters()`` order). The policy is not time-indexed: the same
    weights act at every step, and the controller does not shift them. It
    is a plain numeric :class:`~rs3kit.policies.Policy`, so rollouts run step by step
    (:class:`~rs3kit.compile.SteppedRollout`): at each time step the network
    runs once on all ``N x M`` states, each candidate with its own weights
    (``torch.func.vmap`` over ``functional_call``), and the model through
    the compiled step kernel.

    Parameters
    ----------
    module : torch.nn.Module
        The network; it must map a batch ``(B, nx)`` to ``(B, nu)``. It is
        converted to ``dtype`` (in place) and never trained by gradients
        here.
    nx, nu : int
        State and control dimensions.
    horizon : int
        Steps ``T`` of a rollout.
    dtype : {"float64", "float32"}, default "float64"
        The precision the network runs in (inputs and outputs are float64
        numpy arrays either way).

    Raises
    ------
    ImportError
        If torch is not installed (the message says how to install it).

    Examples
    --------
    >>> import numpy as np
    >>> import torch
    >>> policy = NeuralPolicy(torch.nn.Linear(2, 1), nx=2, nu=1, horizon=5)
    >>> eta = policy.initial_parameters()
    >>> eta.shape
    (3,)
    >>> policy.act_batch(np.zeros((4, 8, 2)), np.tile(eta, (4, 1))).shape
    (4, 8, 1)
    """

    def __init__(
        self,
        module: Any,
        nx: int,
        nu: int,
        horizon: int,
        *,
        dtype: str = "float64",
    ) -> None:
        torch = _torch()
        if not isinstance(module, torch.nn.Module):
            message = f"module must be a torch.nn.Module, got {type(module).__name__}"
            raise TypeError(message)
        if dtype not in ("float64", "float32"):
            message = f"dtype must be 'float64' or 'float32', got {dtype!r}"
            raise ValueError(message)
        super().__init__(nx, nu, horizon)
        self._torch = torch
        self.dtype = dtype
        self._dtype = getattr(torch, dtype)
        self.module = module.to(dtype=self._dtype)
        self._names = [name for name, _ in module.named_parameters()]
        self._shapes = [tuple(p.shape) for _, p in module.named_parameters()]
        self._sizes = [int(np.prod(shape)) for shape in self._shapes]
        if not self._sizes:
            message = "the module has no parameters to search over"
            raise ValueError(message)
        self._batched = torch.func.vmap(self._forward)
        # One state through the batched law, as act_batch runs it (the
        # weights as CPU tensors): a network for other sizes fails here, with
        # the sizes named, not deep inside a rollout later.
        try:
            self.act_batch(np.zeros((1, 1, self.nx)), self.initial_parameters()[None])
        except RuntimeError as error:
            message = (
                f"module must map states of nx={self.nx} entries to nu={self.nu} controls: "
                f"{str(error).splitlines()[0]}"
            )
            raise ShapeError(message) from error

    @property
    def parameter_shape(self) -> tuple[int, ...]:
        """``(D,)``: the flattened network parameters."""
        return (int(sum(self._sizes)),)

    @property
    def time_indexed(self) -> bool:
        """Always false: one set of weights for every step."""
        return False

    def initial_parameters(self) -> FloatArray:
        """The module's current weights, flattened.

        Returns
        -------
        ndarray of shape (D,)
            ``parameters_to_vector(module.parameters())`` as float64.
        """
        vector = self._torch.nn.utils.parameters_to_vector(self.module.parameters())
        return vector.detach().cpu().double().numpy().copy()

    def load(self, eta: ArrayLike) -> None:
        """Write flattened weights into the module (``vector_to_parameters``).

        Parameters
        ----------
        eta : array_like of shape (D,)
            The weights.
        """
        vector = as_array(eta, "eta", ndim=1, shape=self.parameter_shape)
        check_finite(vector, "eta")
        tensor = self._torch.as_tensor(vector, dtype=self._dtype)
        with self._torch.no_grad():
            self._torch.nn.utils.vector_to_parameters(tensor, self.module.parameters())

    def initial_distribution(self, *, variance: float, mean: ArrayLike | None = None) -> Gaussian:
        """A Gaussian over the weights, centred at the module's current ones.

        Parameters
        ----------
        variance : float
            The variance of every weight.
        mean : array_like of shape (D,), optional
            The centre (the module's weights by default).

        Returns
        -------
        Gaussian
            Diagonal, not time-indexed.
        """
        variance = check_real(variance, "variance", low=0.0, low_open=True)
        centre = (
            self.initial_parameters()
            if mean is None
            else as_array(mean, "mean", ndim=1, shape=self.parameter_shape)
        )
        return Gaussian(centre, np.full(self.dim, variance))

    def _unflatten(self, flat: Any) -> dict[str, Any]:
        parts = self._torch.split(flat, self._sizes)
        return {
            name: part.reshape(shape)
            for name, part, shape in zip(self._names, parts, self._shapes, strict=True)
        }

    def _forward(self, flat: Any, x: Any) -> Any:
        tensors = self._unflatten(flat)
        # The module's buffers (running statistics, say) on the states' device.
        for name, buffer in self.module.named_buffers():
            tensors[name] = buffer.to(x.device)
        return self._torch.func.functional_call(self.module, tensors, (x,))

    def act_batch(self, x: ArrayLike, eta_t: ArrayLike) -> FloatArray:
        """Each candidate's network on its ``M`` states, all candidates at once.

        Parameters
        ----------
        x : array_like of shape (N, M, nx)
            States.
        eta_t : array_like of shape (N, D)
            Each candidate's flattened weights.

        Returns
        -------
        ndarray of shape (N, M, nu)
            The planned controls (before noise and clipping), float64.

        Raises
        ------
        ShapeError
            If the network returns the wrong shape.
        """
        torch = self._torch
        states_array, blocks = self._batch(x, eta_t)
        states = torch.as_tensor(states_array, dtype=self._dtype)
        weights = torch.tensor(blocks, dtype=self._dtype)
        with torch.no_grad():
            out = self._batched(weights, states)
        result = out.double().cpu().numpy()
        expected = (*states.shape[:2], self.nu)
        if result.shape != expected:
            message = f"the network returned shape {result.shape}, expected {expected}"
            raise ShapeError(message)
        return result

    def act_tensor(self, x: Any, eta_t: Any) -> Any:
        """Each candidate's network on its states, on the tensors' device (the torch rollout).

        Parameters
        ----------
        x : torch.Tensor of shape (N, M, nx)
            States.
        eta_t : torch.Tensor of shape (N, D)
            Each candidate's flattened weights.

        Returns
        -------
        torch.Tensor of shape (N, M, nu)
            The planned controls, in ``x``'s dtype.
        """
        torch = self._torch
        with torch.no_grad():
            out = self._batched(eta_t.to(self._dtype), x.to(self._dtype))
        return out.to(x.dtype)

    def __repr__(self) -> str:
        """Summarise the policy."""
        return f"NeuralPolicy({type(self.module).__name__}, D={self.dim}, dtype={self.dtype!r})"
