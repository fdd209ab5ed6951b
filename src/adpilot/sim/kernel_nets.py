"""The compiled network passes: loop versions of :mod:`adpilot.control.networks`, and the warm start.

The forward and backward passes over the packed layer arrays, the clipped gradient step and the
weight bound that :func:`~adpilot.sim.compiled.run_kernel` inlines for the ADHDP critic and actor
(a test pins them to :func:`~adpilot.control.networks.mlp_forward` / ``mlp_backward``), the
packing of a network's parameter dictionary into those arrays, and the full-batch Adam of
``ADHDPAgent.warm_start`` compiled (:func:`warm_start_fit`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .kernel_base import _jit

__all__ = ["warm_start_fit", "warm_start_kernel"]

# ---------------------------------------------------------------------------------------------
# networks (loop versions of adpilot.control.networks.mlp_forward / mlp_backward)
# ---------------------------------------------------------------------------------------------


@_jit
def _fwd(W, b, sizes, bias, out_bipolar, x, acts):
    nl = sizes.shape[0] - 1
    for j in range(sizes[0]):
        acts[0, j] = x[j]
    for i in range(nl):
        nin = sizes[i]
        nout = sizes[i + 1]
        act = i < nl - 1 or out_bipolar
        for o in range(nout):
            z = 0.0
            for j in range(nin):
                z += acts[i, j] * W[i, o, j]
            if bias:
                z = z + b[i, o]
            acts[i + 1, o] = math.tanh(0.5 * z) if act else z
    return acts[nl, 0]


@_jit
def _bwd(W, sizes, bias, out_bipolar, acts, dy, gW, gb, delta, tmp, need_grads):
    nl = sizes.shape[0] - 1
    for o in range(sizes[nl]):
        delta[o] = dy
    for i in range(nl - 1, -1, -1):
        nin = sizes[i]
        nout = sizes[i + 1]
        if i < nl - 1 or out_bipolar:
            for o in range(nout):
                a = acts[i + 1, o]
                delta[o] = delta[o] * 0.5 * (1.0 - a * a)
        if need_grads:
            for o in range(nout):
                for j in range(nin):
                    gW[i, o, j] = delta[o] * acts[i, j]
                if bias:
                    gb[i, o] = delta[o]
        for j in range(nin):
            s = 0.0
            for o in range(nout):
                s += delta[o] * W[i, o, j]
            tmp[j] = s
        for j in range(nin):
            delta[j] = tmp[j]


@_jit
def _clip_apply(W, b, sizes, bias, gW, gb, lr, clip, max_norm):
    nl = sizes.shape[0] - 1
    scale = 1.0
    if clip > 0.0:
        tot = 0.0
        for i in range(nl):
            for o in range(sizes[i + 1]):
                for j in range(sizes[i]):
                    tot += gW[i, o, j] * gW[i, o, j]
                if bias:
                    tot += gb[i, o] * gb[i, o]
        norm = math.sqrt(tot)
        if norm > clip:
            scale = clip / norm
    for i in range(nl):
        for o in range(sizes[i + 1]):
            for j in range(sizes[i]):
                g = gW[i, o, j] * scale if scale != 1.0 else gW[i, o, j]
                W[i, o, j] = W[i, o, j] - lr * g
            if bias:
                g = gb[i, o] * scale if scale != 1.0 else gb[i, o]
                b[i, o] = b[i, o] - lr * g
    if max_norm > 0.0:
        for i in range(nl):
            s = 0.0
            for o in range(sizes[i + 1]):
                for j in range(sizes[i]):
                    s += W[i, o, j] * W[i, o, j]
            n = math.sqrt(s)
            if n > max_norm:
                f = max_norm / n
                for o in range(sizes[i + 1]):
                    for j in range(sizes[i]):
                        W[i, o, j] = W[i, o, j] * f
            if bias:
                s = 0.0
                for o in range(sizes[i + 1]):
                    s += b[i, o] * b[i, o]
                n = math.sqrt(s)
                if n > max_norm:
                    f = max_norm / n
                    for o in range(sizes[i + 1]):
                        b[i, o] = b[i, o] * f


@_jit
def _bounded(W, b, sizes, bias, limit):
    nl = sizes.shape[0] - 1
    for i in range(nl):
        for o in range(sizes[i + 1]):
            for j in range(sizes[i]):
                w = W[i, o, j]
                if not (abs(w) <= limit):
                    return False
            if bias and not (abs(b[i, o]) <= limit):
                return False
    return True


# ---------------------------------------------------------------------------------------------
# a network's parameter dictionary as the kernels' arrays, and back
# ---------------------------------------------------------------------------------------------


def _pack_net(p: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    nl = 0
    while f"W{nl}" in p:
        nl += 1
    sizes = np.array([p["W0"].shape[1]] + [p[f"W{i}"].shape[0] for i in range(nl)], dtype=np.int64)
    hmax = int(sizes.max())
    W = np.zeros((nl, hmax, hmax))
    b = np.zeros((nl, hmax))
    bias = "b0" in p
    for i in range(nl):
        W[i, : sizes[i + 1], : sizes[i]] = p[f"W{i}"]
        if bias:
            b[i, : sizes[i + 1]] = p[f"b{i}"]
    return W, b, sizes, bias


def _unpack_net(W: np.ndarray, b: np.ndarray, sizes: np.ndarray, bias: bool) -> dict[str, np.ndarray]:
    p: dict[str, np.ndarray] = {}
    for i in range(sizes.shape[0] - 1):
        p[f"W{i}"] = W[i, : sizes[i + 1], : sizes[i]].copy()
        if bias:
            p[f"b{i}"] = b[i, : sizes[i + 1]].copy()
    return p


def _empty_net() -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    return np.zeros((1, 1, 1)), np.zeros((1, 1)), np.ones(2, dtype=np.int64), False


# ---------------------------------------------------------------------------------------------
# warm start (adpilot.control.adhdp.ADHDPAgent.warm_start: full-batch Adam on the actor)
# ---------------------------------------------------------------------------------------------


_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _expm1_neg(x):
    # expm1(x) for x in [−40, 0] in plain arithmetic (no library call, so loops over it vectorise):
    # x = k ln2 + r, |r| ≤ ln2/2; expm1(r) by its Taylor series to r¹³ (error < 2e-16); 2^k by
    # squaring selects; expm1(x) = 2^k (1 + expm1(r)) − 1 (no cancellation when k ≠ 0).
    kf = math.floor(x * _INV_LN2 + 0.5)
    r = (x - kf * _LN2_HI) - kf * _LN2_LO
    p = r * (
        1.0
        + r
        * (
            1.0 / 2
            + r
            * (
                1.0 / 6
                + r
                * (
                    1.0 / 24
                    + r
                    * (
                        1.0 / 120
                        + r
                        * (
                            1.0 / 720
                            + r
                            * (
                                1.0 / 5040
                                + r
                                * (
                                    1.0 / 40320
                                    + r
                                    * (
                                        1.0 / 362880
                                        + r
                                        * (
                                            1.0 / 3628800
                                            + r * (1.0 / 39916800 + r * (1.0 / 479001600 + r * (1.0 / 6227020800)))
                                        )
                                    )
                                )
                            )
                        )
                    )
                )
            )
        )
    )
    b = int(-kf)
    f = 1.0
    f *= 0.5 if b & 1 else 1.0
    f *= 0.25 if b & 2 else 1.0
    f *= 0.0625 if b & 4 else 1.0
    f *= 0.00390625 if b & 8 else 1.0
    f *= 1.52587890625e-05 if b & 16 else 1.0
    f *= 2.3283064365386963e-10 if b & 32 else 1.0
    return p if b == 0 else f * (1.0 + p) - 1.0


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _tanh_arith(y):
    # tanh(y) = −expm1(−2|y|)/(2 + expm1(−2|y|)), signed; |y| ≥ 19 gives ±1 (as tanh does in double)
    a = min(abs(y), 19.5)
    em = _expm1_neg(-2.0 * a)
    t = -em / (2.0 + em)
    return t if y >= 0.0 else -t


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dot4(x, y, n):
    """Σ x[s]·y[s] over s < n in four interleaved partial sums, added in a fixed order.

    The order of the additions is fixed by the code, not by the CPU's vector width (no fastmath
    reassociation), so the sum is bit-identical on any x86 CPU; the four independent chains still
    let the compiler use the vector units.
    """
    a0 = a1 = a2 = a3 = 0.0
    m = n - n % 4
    for s in range(0, m, 4):
        a0 += x[s] * y[s]
        a1 += x[s + 1] * y[s + 1]
        a2 += x[s + 2] * y[s + 2]
        a3 += x[s + 3] * y[s + 3]
    for s in range(m, n):
        a0 += x[s] * y[s]
    return (a0 + a1) + (a2 + a3)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _sum4(x, n):
    """Σ x[s] over s < n, in the fixed order of :func:`_dot4`."""
    a0 = a1 = a2 = a3 = 0.0
    m = n - n % 4
    for s in range(0, m, 4):
        a0 += x[s]
        a1 += x[s + 1]
        a2 += x[s + 2]
        a3 += x[s + 3]
    for s in range(m, n):
        a0 += x[s]
    return (a0 + a1) + (a2 + a3)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def warm_start_kernel(W, b, sizes, bias, xs, targets, iterations, lr):
    """Fit the packed bipolar MLP (W, b) to ``targets`` on ``xs`` in place; return the final RMS error.

    Samples are the innermost loop (unit-major arrays) and tanh is :func:`_tanh_arith`, so the
    passes vectorise; the sums over samples are :func:`_dot4` / :func:`_sum4`, whose order is fixed
    (no fastmath), so the fit is bit-identical whatever the CPU's vector width. Agrees with the
    readable NumPy fit to ~1e-12.
    """
    nl = sizes.shape[0] - 1
    n = xs.shape[0]
    hmax = W.shape[1]
    acts = np.zeros((nl + 1, hmax, n))
    delta = np.zeros((hmax, n))
    nd = np.zeros((hmax, n))
    gW = np.zeros_like(W)
    gb = np.zeros_like(b)
    mW = np.zeros_like(W)
    vW = np.zeros_like(W)
    mb = np.zeros_like(b)
    vb = np.zeros_like(b)
    b1 = 0.9
    b2 = 0.999
    eps = 1e-8
    rms = math.nan
    nout = sizes[nl]
    for j in range(sizes[0]):
        for s in range(n):
            acts[0, j, s] = xs[s, j]
    for it in range(1, iterations + 1):
        for i in range(nl):
            for o in range(sizes[i + 1]):
                z = acts[i + 1, o]
                bo = b[i, o] if bias else 0.0
                for s in range(n):
                    z[s] = bo
                for j in range(sizes[i]):
                    w = W[i, o, j]
                    a = acts[i, j]
                    for s in range(n):
                        z[s] += w * a[s]
                for s in range(n):
                    z[s] = _tanh_arith(0.5 * z[s])
        sq = 0.0
        for o in range(nout):
            for s in range(n):
                delta[o, s] = acts[nl, o, s] - targets[s, o]
            sq += _dot4(delta[o], delta[o], n)
        rms = math.sqrt(sq / n)
        for i in range(nl - 1, -1, -1):
            nin = sizes[i]
            no = sizes[i + 1]
            for o in range(no):
                a = acts[i + 1, o]
                for s in range(n):
                    delta[o, s] = delta[o, s] * 0.5 * (1.0 - a[s] * a[s])
            for o in range(no):
                for j in range(nin):
                    gW[i, o, j] = _dot4(delta[o], acts[i, j], n)
                if bias:
                    gb[i, o] = _sum4(delta[o], n)
            if i > 0:
                for j in range(nin):
                    for s in range(n):
                        nd[j, s] = 0.0
                    for o in range(no):
                        w = W[i, o, j]
                        for s in range(n):
                            nd[j, s] += delta[o, s] * w
                for j in range(nin):
                    for s in range(n):
                        delta[j, s] = nd[j, s]
        c1 = 1 - b1**it
        c2 = 1 - b2**it
        for i in range(nl):
            for o in range(sizes[i + 1]):
                for j in range(sizes[i]):
                    g = gW[i, o, j] / n
                    mW[i, o, j] = b1 * mW[i, o, j] + (1 - b1) * g
                    vW[i, o, j] = b2 * vW[i, o, j] + (1 - b2) * g * g
                    mh = mW[i, o, j] / c1
                    vh = vW[i, o, j] / c2
                    W[i, o, j] = W[i, o, j] - lr * mh / (math.sqrt(vh) + eps)
                if bias:
                    g = gb[i, o] / n
                    mb[i, o] = b1 * mb[i, o] + (1 - b1) * g
                    vb[i, o] = b2 * vb[i, o] + (1 - b2) * g * g
                    mh = mb[i, o] / c1
                    vh = vb[i, o] / c2
                    b[i, o] = b[i, o] - lr * mh / (math.sqrt(vh) + eps)
    return rms


def warm_start_fit(actor: dict[str, np.ndarray], xs: np.ndarray, targets: np.ndarray, iterations: int, lr: float):
    """Compiled counterpart of the Adam fit in ``ADHDPAgent.warm_start``: returns (new params, rms)."""
    W, b, sizes, bias = _pack_net(actor)
    rms = warm_start_kernel(
        W,
        b,
        sizes,
        bias,
        np.ascontiguousarray(xs, dtype=float),
        np.ascontiguousarray(targets, dtype=float),
        int(iterations),
        float(lr),
    )
    return _unpack_net(W, b, sizes, bias), float(rms)
