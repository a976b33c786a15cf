"""Sharded sweeps over 4 forced host devices equal the single-device run, and are sharded.

XLA_FLAGS must be set before JAX initialises, so the check runs in a subprocess.

Between device counts > 1 the results are bitwise equal. Against one device, flags, counts
and argmins are equal and clearances agree to a few ulps: for more than one device XLA
compiles an SPMD program, whose pass pipeline fuses the same per-design graph
differently (measured: ~1% of the clearances differ, by at most 2e-15 mm).
"""

import json
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import json
    import jax
    import numpy as np
    import swgjax
    from jax.sharding import NamedSharding, PartitionSpec
    from swgjax._sweep import _batch_map, _run
    from swgjax._sweep._batch import all_leaves, static_fields

    assert jax.device_count() == 4, jax.devices()
    values = swgjax.sample({"deformation": (0.8, 1.3), "addendum": (0.6, 1.2)}, 10, "sobol", seed=1)
    values["deformation"][3] = -1.0  # one invalid design in the batch
    kw = dict(model=swgjax.Analytic("linear:min"), per_tooth=True, chunk_size=8)
    many = swgjax.sweep(values, **kw)
    two = swgjax.sweep(values, devices=jax.devices()[:2], **kw)
    one = swgjax.sweep(values, devices=jax.devices()[:1], **kw)
    bitwise = all(np.array_equal(many.summary[k], two.summary[k], equal_nan=True) for k in many.summary)
    bitwise &= all(np.array_equal(many.per_tooth[k], two.per_tooth[k], equal_nan=True) for k in many.per_tooth)
    exact, close = True, 0.0
    for group in (many.summary, many.per_tooth):
        for k, x in group.items():
            y = (one.summary if group is many.summary else one.per_tooth)[k]
            if x.dtype.kind == "f" and not k.startswith("argmin"):
                assert np.array_equal(np.isnan(x), np.isnan(y)), k
                close = max(close, float(np.nanmax(np.abs(x - y), initial=0.0)))
            else:
                exact &= bool(np.array_equal(x, y, equal_nan=True))

    # The compiled chunk function's output really is laid out over the 4 devices.
    base = swgjax.seed_design()
    row = _run._row_fn(static_fields(base), swgjax.Analytic("linear:min"), tuple(swgjax.tooth_angles(base).tolist()), (), True)
    sharding = _batch_map.batch_sharding()
    leaves = all_leaves(base, {"deformation": np.linspace(0.9, 1.1, 8)}, 8)
    out = _batch_map.compiled(_batch_map._ignore_constants(row), sharding)({k: _batch_map.to_device(np.array(v), sharding) for k, v in leaves.items()}, {})
    x = out["j_plus"]
    print(json.dumps(dict(
        bitwise=bool(bitwise),
        exact=exact,
        close=close,
        devices=[many.devices, two.devices, one.devices],
        invalid=[i for i, _ in many.invalid],
        named=isinstance(x.sharding, NamedSharding),
        spec=list(x.sharding.spec),
        shard_devices=sorted(s.device.id for s in x.addressable_shards),
        shard_shapes=sorted({tuple(s.data.shape) for s in x.addressable_shards}),
    )))
    """
)


@pytest.mark.slow  # a fresh JAX process with 4 forced devices, compiling three sweeps
def test_four_device_sweep_equals_single_device_and_is_sharded():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4", JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    assert r["bitwise"], r  # 4 devices == 2 devices, bitwise
    assert r["exact"], r  # flags, counts, argmins: 4 devices == 1 device
    assert r["close"] <= 1e-14, r  # clearances, mm
    assert r["devices"] == [4, 2, 1]
    assert r["invalid"] == [3]
    assert r["named"] and r["spec"] == ["batch"]
    assert r["shard_devices"] == [0, 1, 2, 3]
    assert r["shard_shapes"] == [[2, 36]]  # 8 rows split 2 per device, 36 teeth each
