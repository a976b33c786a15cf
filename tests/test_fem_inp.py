"""The exported .inp deck run by CalculiX (ccx), an independent FE code, when installed."""

import shutil
import subprocess

import numpy as np
import pytest

import swgjax
from swgjax import fem
from swgjax.fem._inp import read_ccx_displacements

CCX = shutil.which("ccx")
SEED = swgjax.seed_design()


@pytest.mark.skipif(CCX is None, reason="CalculiX (ccx) is not installed")
@pytest.mark.parametrize("nonlinear", [False, True])
def test_calculix_reproduces_the_model(tmp_path, nonlinear):
    """ccx expands CPS8 to 3D C3D20 of unit thickness, so agreement is ~1e-4 relative,
    which is 30x tighter than the nonlinear − linear difference it must resolve."""
    mesh = fem.build_mesh(SEED, fem.LEVELS["coarse"])
    fem.write_inp(tmp_path / "ring.inp", mesh, SEED, nlgeom=nonlinear)
    subprocess.run([CCX, "-i", "ring"], cwd=tmp_path, check=True, capture_output=True, timeout=120)
    ref = read_ccx_displacements(tmp_path / "ring.dat", mesh)
    ours = (fem.solve_nonlinear if nonlinear else fem.solve_linear)(mesh, SEED, support="surface").u
    other = (fem.solve_linear if nonlinear else fem.solve_nonlinear)(mesh, SEED, support="surface").u
    scale = np.abs(ref).max()
    assert np.abs(ours - ref).max() <= 2e-4 * scale
    assert np.abs(other - ref).max() > 10 * np.abs(ours - ref).max()
