"""Run-time validation of traced designs: invalid input raises instead of yielding NaNs.

Under ``jit``/``vmap``/``grad`` a design's values are unknown at trace time. The check
computes the validity mask in the graph and, through a host callback, rebuilds the
concrete design when it is invalid so that the usual ``ValueError`` (naming the
parameter, its value and the allowed range) is raised when the computation runs.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ._validate import valid_mask, validate_design


def _raise_if_invalid(treedef, ok, leaves):
    if not np.all(ok):
        validate_design(jax.tree_util.tree_unflatten(treedef, [np.asarray(x) for x in leaves]))
        raise ValueError("invalid design")  # unreachable unless the checks disagree
    first = np.asarray(leaves[0])
    return np.broadcast_to(first, np.broadcast_shapes(first.shape, np.shape(ok))).copy()


def checked(design):
    """``design`` (traced) with a run-time error attached for invalid values."""
    leaves, treedef = jax.tree_util.tree_flatten(design)
    ok = valid_mask(design)

    @jax.custom_jvp
    def identity(first, ok, rest):
        shape = jax.ShapeDtypeStruct(jnp.shape(first), jnp.result_type(first))
        return jax.pure_callback(
            lambda o, *ls: _raise_if_invalid(treedef, o, ls),
            shape,
            ok,
            first,
            *rest,
            vmap_method="expand_dims",
        )

    @identity.defjvp
    def _(primals, tangents):
        return identity(*primals), tangents[0]

    first = identity(leaves[0], ok, tuple(jax.lax.stop_gradient(x) for x in leaves[1:]))
    return dataclasses.replace(design, module=first)  # leaves[0] is the module
