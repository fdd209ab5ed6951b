r"""Neural networks with hand-written forward and backward passes (pure functions).

- A multilayer perceptron with the paper's bipolar sigmoid (eqs 5, 11, 13),
  σ(q) = (1 − e^{−q})/(1 + e^{−q}) = tanh(q/2), σ'(q) = ½(1 − σ²), hidden layers of any sizes, an
  output layer that is linear (the critic, eq 6) or bipolar (the actor, eq 13), and an optional
  bias per layer (the paper has none).
- A Gaussian RBF network (eq 21), f̂(x) = Ŵᵀh(x), h_j(x) = exp(−‖x − c_j‖²/(2 b_j²)).

Parameters are a flat ``dict[str, ndarray]`` (``W0, b0, W1, b1, …``), so they save as NPZ and a
compiled engine can take them as arrays. Every gradient is tested against finite differences.

Arithmetic order: one input (shape (d,)) is evaluated with sums in index order and ``tanh``/``exp``
from the C library (:mod:`math`), exactly as the compiled kernel of :mod:`adpilot.sim.compiled`
does, so both engines give bit-identical network outputs; the learning of the literal paper
variants is chaotic and would otherwise amplify one-ulp differences. Batches (the warm start fit)
use NumPy's vectorised ``tanh`` and BLAS, and agree with the kernel to rounding.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "bipolar_sigmoid",
    "mlp_backward",
    "mlp_forward",
    "mlp_init",
    "mlp_layer_count",
    "ordered_dot",
    "ordered_matvec",
    "rbf_features",
    "rbf_grid_centres",
]

Params = dict[str, np.ndarray]


def _libm(f, z: np.ndarray) -> np.ndarray:
    """``f`` (a :mod:`math` function) element-wise: the C library's result, as in the compiled kernel."""
    return np.fromiter(map(f, z.tolist()), float, z.size)


def bipolar_sigmoid(q: np.ndarray) -> np.ndarray:
    """(1 − e^{−q})/(1 + e^{−q}) (paper eqs 5, 11, 13), computed as tanh(q/2) (no overflow)."""
    q = np.asarray(q, dtype=float)
    return _libm(math.tanh, 0.5 * q) if q.ndim == 1 else np.tanh(0.5 * q)


def ordered_matvec(W: np.ndarray, a: np.ndarray) -> np.ndarray:
    """W @ a for one input, summing over the input index in order (as the compiled kernel does)."""
    z = a[0] * W[:, 0]
    for j in range(1, a.shape[0]):
        z = z + a[j] * W[:, j]
    return z


def ordered_dot(a: np.ndarray, b: np.ndarray) -> float:
    """Σ a_i b_i summed in index order (as the compiled kernel does)."""
    return float(np.add.accumulate(a * b)[-1]) if a.size else 0.0


def mlp_init(
    rng: np.random.Generator,
    sizes: Sequence[int],
    *,
    bias: bool,
    init_range: float,
) -> Params:
    """Weights uniform in ±``init_range``; biases zero (or absent).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the initial weights.
    sizes : sequence of int
        Layer widths, input first, output last, e.g. ``(3, 6, 1)``.
    bias : bool
        Add a bias vector to every layer.
    init_range : float
        Half-width of the uniform initial weight distribution.
    """
    p: Params = {}
    for i in range(len(sizes) - 1):
        p[f"W{i}"] = rng.uniform(-init_range, init_range, size=(sizes[i + 1], sizes[i]))
        if bias:
            p[f"b{i}"] = np.zeros(sizes[i + 1])
    return p


def mlp_layer_count(p: Params) -> int:
    """Number of weight layers."""
    n = 0
    while f"W{n}" in p:
        n += 1
    return n


def mlp_forward(p: Params, x: np.ndarray, output: str = "linear") -> tuple[np.ndarray, list[np.ndarray]]:
    """Forward pass. Returns the output and the cache of layer activations (input first).

    ``x`` is one input, shape (d,), or a batch, shape (n, d) (then the output is (n, m)).

    Hidden layers use the bipolar sigmoid; the output layer is ``"linear"`` (eq 6) or
    ``"bipolar"`` (eq 13).
    """
    acts = [x]
    a = x
    n = mlp_layer_count(p)
    for i in range(n):
        z = ordered_matvec(p[f"W{i}"], a) if a.ndim == 1 else a @ p[f"W{i}"].T
        b = p.get(f"b{i}")
        if b is not None:
            z = z + b
        if i < n - 1 or output == "bipolar":
            a = bipolar_sigmoid(z)
        else:
            a = z
        acts.append(a)
    return a, acts


def mlp_backward(
    p: Params, acts: list[np.ndarray], dy: np.ndarray, output: str = "linear"
) -> tuple[Params, np.ndarray]:
    """Backward pass: gradients of ``dy · y`` with respect to every parameter and to the input.

    Parameters
    ----------
    p : dict
        Parameters.
    acts : list of ndarray
        The cache returned by :func:`mlp_forward`.
    dy : ndarray
        ∂L/∂y, same shape as the output; for a batch the parameter gradients are summed.
    output : {"linear", "bipolar"}
        The output layer's activation used in the forward pass.

    Returns
    -------
    grads : dict
        ∂L/∂W_i, ∂L/∂b_i.
    dx : ndarray
        ∂L/∂x.
    """
    n = mlp_layer_count(p)
    grads: Params = {}
    delta = np.asarray(dy, dtype=float)
    for i in range(n - 1, -1, -1):
        a_out = acts[i + 1]
        if i < n - 1 or output == "bipolar":
            delta = delta * 0.5 * (1.0 - a_out * a_out)
        if delta.ndim == 1:
            grads[f"W{i}"] = np.outer(delta, acts[i])
            if f"b{i}" in p:
                grads[f"b{i}"] = delta.copy()
            delta = ordered_matvec(p[f"W{i}"].T, delta)
        else:
            grads[f"W{i}"] = delta.T @ acts[i]
            if f"b{i}" in p:
                grads[f"b{i}"] = delta.sum(axis=0)
            delta = delta @ p[f"W{i}"]
    return grads, delta


def rbf_grid_centres(lo: Sequence[float], hi: Sequence[float], n: int) -> np.ndarray:
    """Centres on a regular n × n × … grid over the box [lo, hi]; shape (n**d, d)."""
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi, strict=True)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([m.ravel() for m in mesh])


def rbf_features(x: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Gaussian basis h_j(x) = exp(−‖x − c_j‖²/(2 b_j²)) (eq 21); shape (n_centres,)."""
    diff = centres - x
    d2 = diff[:, 0] * diff[:, 0]
    for j in range(1, diff.shape[1]):
        d2 = d2 + diff[:, j] * diff[:, j]
    return _libm(math.exp, -d2 / (2.0 * (widths * widths)))
