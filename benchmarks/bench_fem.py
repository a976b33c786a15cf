"""FEM benchmark: speed at the default level, 3-level mesh convergence, linear vs nonlinear,
and the plain-ring trend. Run: ``python benchmarks/bench_fem.py`` (prints tables).

Timings include assembly; the first call (JIT compilation of the element kernels for the
mesh's shape) is reported separately from the steady state (best of 3). The baseline is
scikit-fem's numpy assembly of the same linear stiffness matrix (ElementQuadS2).
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import tempfile
import time

import jax
import jax.numpy as jnp
import numpy as np

import swgjax
from swgjax.fem import (
    LEVELS,
    Material,
    Resolution,
    build_mesh,
    neutral_results,
    read_ccx_displacements,
    rim_von_mises,
    solve_linear,
    solve_nonlinear,
    tooth_results,
    write_inp,
)
from swgjax.fem import assemble, assembler, element_state, shape

UM = 1e3


def timed(f, repeat=3):
    t = time.perf_counter()
    out = f()
    first = time.perf_counter() - t
    steady = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        steady.append(time.perf_counter() - t)
    return out, first, min(steady)


def skfem_stiffness(mesh, material):
    from skfem import Basis, ElementQuadS2, ElementVector, MeshQuad2, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    X = mesh.nodes[mesh.elements]
    centre = np.einsum("a,eai->ei", np.asarray(shape(0.0, 0.0)), X)
    t = np.concatenate([mesh.elements.T, len(mesh.nodes) + np.arange(len(X))[None]], axis=0)
    basis = Basis(MeshQuad2(np.concatenate([mesh.nodes, centre]).T, t), ElementVector(ElementQuadS2()), intorder=5)
    lam, mu = lame_parameters(material.E, material.nu)
    return asm(linear_elasticity(2 * lam * mu / (lam + 2 * mu), mu), basis)


def speed(design):
    mesh = build_mesh(design, LEVELS["default"])
    mat = Material()
    print(f"== speed, default level: {mesh.stats()['elements']} elements, {mesh.stats()['dofs']} dofs (2 cores)")
    asm = assembler(mesh)

    def ours():
        return assemble(asm, *element_state(asm, np.zeros_like(mesh.nodes), mat, False))

    _, a_first, a_steady = timed(ours)
    _, s_first, s_steady = timed(lambda: skfem_stiffness(mesh, mat), repeat=2)
    print(f"{'task':<34} {'first call [s]':>15} {'steady [s]':>11}")
    print(f"{'assembly K (JAX vmap + scipy)':<34} {a_first:15.3f} {a_steady:11.3f}")
    print(f"{'assembly K (scikit-fem baseline)':<34} {s_first:15.3f} {s_steady:11.3f}")
    lin, l_first, l_steady = timed(lambda: solve_linear(mesh, design, mat))
    nl, n_first, n_steady = timed(lambda: solve_nonlinear(mesh, design, mat))
    print(f"{'linear solve incl. assembly':<34} {l_first:15.3f} {l_steady:11.3f}   (target <= 10 s)")
    print(f"{'nonlinear solve incl. assembly':<34} {n_first:15.3f} {n_steady:11.3f}   (target <= 60 s)")
    print(f"assembly speed-up vs scikit-fem (steady): {s_steady / a_steady:.1f}x; "
          f"Newton iterates: {len(nl.history)}, final relative residual {nl.history[-1].residual:.2e}")
    return mesh, lin, nl


def convergence(design):
    print("\n== mesh convergence (seed design); max |level - fine| over teeth and both flanks")
    res = {}
    for level in ("coarse", "default", "fine"):
        mesh = build_mesh(design, LEVELS[level])
        res[level] = {
            kind: tooth_results(mesh, design, solve(mesh, design).u)
            for kind, solve in (("linear", solve_linear), ("nonlinear", solve_nonlinear))
        }
        res[level]["stats"] = mesh.stats()
    print(f"{'level':<8} {'resolution':<30} {'dofs':>6} {'solve':<9} {'tip [um]':>9} {'min [um]':>9} "
          f"{'w [um]':>8} {'v [um]':>8} {'mu [rad]':>9}")
    for level in ("coarse", "default", "fine"):
        r = res[level]["stats"]["resolution"]
        label = f"rim={r['rim']} h={r['height']} t={r['tooth']} s={r['space']}"
        for kind in ("linear", "nonlinear"):
            a, f = res[level][kind], res["fine"][kind]
            tip = np.nanmax(np.abs(np.r_[a.j_plus - f.j_plus, a.j_minus - f.j_minus]))
            mn = np.nanmax(np.abs(np.r_[a.j_plus_min - f.j_plus_min, a.j_minus_min - f.j_minus_min]))
            print(f"{level:<8} {label:<30} {res[level]['stats']['dofs']:6d} {kind:<9} {tip * UM:9.4f} {mn * UM:9.4f} "
                  f"{np.abs(a.w - f.w).max() * UM:8.4f} {np.abs(a.v - f.v).max() * UM:8.4f} {np.abs(a.mu - f.mu).max():9.2e}")


def linear_vs_nonlinear(mesh, lin, nl, design):
    a, b = tooth_results(mesh, design, lin.u), tooth_results(mesh, design, nl.u)
    print("\n== nonlinear - linear FEM (default level), largest |difference| and where")
    for name, x, y, scale, unit in (
        ("j+ tip", a.j_plus, b.j_plus, UM, "um"), ("j- tip", a.j_minus, b.j_minus, UM, "um"),
        ("j+ min", a.j_plus_min, b.j_plus_min, UM, "um"), ("j- min", a.j_minus_min, b.j_minus_min, UM, "um"),
        ("w", a.w, b.w, UM, "um"), ("v", a.v, b.v, UM, "um"), ("rho", a.rho, b.rho, UM, "um"),
        ("theta_v", a.theta_v, b.theta_v, 1, "rad"), ("mu", a.mu, b.mu, 1, "rad"),
    ):
        d = np.where(np.isfinite(y - x), y - x, 0.0)
        k = int(np.argmax(np.abs(d)))
        print(f"{name:<8} {d[k] * scale:+12.4e} {unit:<3} at phi = {np.degrees(a.phi[k]):6.2f} deg")
    print(f"check v^2/(2 rho) at that v: rho_lin - (r_m + w_lin) = {(a.rho - float(swgjax.geometry(design).rm) - a.w).max() * UM:.4f} um")


def plain_ring(design):
    print("\n== plain ring (no teeth, cosine WG): v_FEM vs inextensible -(w0/2) sin 2phi")
    print(f"{'s_r [mm]':>8} {'s_r/r_m':>8} {'max|dv|/(w0/2)':>15}")
    w0 = float(swgjax.geometry(design).w0)
    for s_r in (0.6, 0.3, 0.15, 0.075):
        d = dataclasses.replace(design, wave_generator="cosine", rim_thickness=s_r)
        mesh = build_mesh(d, Resolution(rim=2, height=1, tooth=2, space=2), teeth=False)
        u = solve_linear(mesh, d).u
        ids = mesh.neutral[mesh.axis]
        v = np.sum(u[ids] * np.stack([np.cos(mesh.phi), -np.sin(mesh.phi)], -1), -1)
        err = np.abs(v + (w0 / 2) * np.sin(2 * mesh.phi)).max() / (w0 / 2)
        print(f"{s_r:8.3f} {s_r / float(swgjax.geometry(d).rm):8.4f} {err:15.4e}")


def stress(design):
    """Rim von Mises at three levels: the inner surface converges, the root corner does not."""
    print("\n== rim von Mises [MPa] (seed): inner surface r_in vs max over rim Gauss points")
    print(f"{'level':<8} {'model':<10} {'solve':<10} {'inner max':>10} {'at deg':>7} {'Gauss max':>10} {'at deg':>7} {'r [mm]':>8}")
    for level in ("coarse", "default", "fine"):
        for teeth in (True, False):
            mesh = build_mesh(design, LEVELS[level], teeth=teeth)
            for kind, solve in (("linear", solve_linear), ("nonlinear", solve_nonlinear)):
                s = rim_von_mises(mesh, solve(mesh, design).u, Material(), kind == "nonlinear")
                print(f"{level:<8} {'toothed' if teeth else 'plain':<10} {kind:<10} {s.inner_max:10.1f} "
                      f"{np.degrees(s.inner_at_theta):7.2f} {s.max:10.1f} {np.degrees(s.at_theta):7.2f} {s.at_radius:8.4f}")
    g = swgjax.geometry(design)
    phi = jnp.linspace(0.0, np.pi / 2, 4001)
    d2w = jax.vmap(jax.grad(lambda p: swgjax.displacement(design, p).dw))(phi)
    kappa = np.abs(np.asarray(swgjax.displacement(design, phi).w + d2w)) / float(g.rm) ** 2
    print(f"thin-ring bending stress E (s_r/2) max|w + w''| / r_m^2 = {Material().E * float(design.rim_thickness) / 2 * kappa.max():.1f} MPa")
    mesh = build_mesh(design, LEVELS["default"])
    for kind, solve in (("linear", solve_linear), ("nonlinear", solve_nonlinear)):
        x = mesh.nodes + solve(mesh, design).u
        p = x[mesh.neutral]
        t = np.linspace(-1.0, 1.0, 41)
        n = np.stack([t * (t - 1) / 2, 1 - t * t, t * (t + 1) / 2], -1)
        length = sum(np.sum(np.hypot(*np.diff(n @ p[i : i + 3], axis=0).T)) for i in range(0, len(p) - 2, 2))
        stretch = length - float(g.rm) * np.pi / 2
        print(f"{kind:<9} deformed neutral quarter is {stretch * UM:.3f} um longer than r_m pi/2 "
              f"(mean strain {stretch / (float(g.rm) * np.pi / 2):.2e})")


def v_sources(design):
    """Where v_FEM − v comes from: teeth (linear FEM) and geometric nonlinearity (plain ring)."""
    print("\n== v_FEM - v_theory at r_m (four-roller seed, default level): teeth vs nonlinearity")
    print(f"{'model':<22} {'min(|v_FEM|-|v|) [um]':>22} {'max(|v_FEM|-|v|) [um]':>22} {'max|w_FEM-w| [um]':>18}")
    for teeth in (False, True):
        mesh = build_mesh(design, LEVELS["default"], teeth=teeth)
        d = swgjax.displacement(design, mesh.phi)
        for kind, solve in (("linear", solve_linear), ("nonlinear", solve_nonlinear)):
            w, v, *_ = neutral_results(mesh, solve(mesh, design).u)
            ex = np.abs(v) - np.abs(np.asarray(d.v))
            label = f"{'toothed' if teeth else 'plain ring'}, {kind}"
            print(f"{label:<22} {ex.min() * UM:22.4f} {ex.max() * UM:22.4f} {np.abs(w - np.asarray(d.w)).max() * UM:18.4f}")


def mu_sources(mesh, nl, design):
    """mu = arctan(w'/rho) differentiates by the material angle; the polar tilt needs dφ_1."""
    r = tooth_results(mesh, design, nl.u)
    rm = float(swgjax.geometry(design).rm)
    b = swgjax.backlash(design, r.phi, model=swgjax.Analytic("displacement"))

    def phi1(p):
        d = swgjax.displacement(design, p)
        return p + jnp.arcsin(d.v / (rm + d.w))

    dphi1 = np.asarray(jax.vmap(jax.grad(phi1))(jnp.asarray(r.phi)))
    d = swgjax.displacement(design, r.phi)
    polar = np.arctan(np.asarray(d.dw) / ((rm + np.asarray(d.w)) * dphi1))
    print("\n== mu: theory vs nonlinear FEM (default level)")
    print(f"max |arctan(w'/rho) - mu_FEM|              = {np.abs(np.asarray(b.mu) - r.mu).max():.3e} rad")
    print(f"max |arctan(w'/(rho dphi1/dphi)) - mu_FEM| = {np.abs(polar - r.mu).max():.3e} rad")


def calculix(design):
    """The exported deck in CalculiX (if ``ccx`` is on PATH) against this model."""
    ccx = shutil.which("ccx")
    print("\n== CalculiX cross-check of the .inp export (coarse level)")
    if ccx is None:
        print("ccx not found on PATH: skipped")
        return
    mesh = build_mesh(design, LEVELS["coarse"])
    for nlgeom, solve in ((False, solve_linear), (True, solve_nonlinear)):
        with tempfile.TemporaryDirectory() as tmp:
            write_inp(f"{tmp}/ring.inp", mesh, design, nlgeom=nlgeom)
            t = time.perf_counter()
            subprocess.run([ccx, "-i", "ring"], cwd=tmp, check=True, capture_output=True)
            t = time.perf_counter() - t
            ref = read_ccx_displacements(f"{tmp}/ring.dat", mesh)
        u = solve(mesh, design).u
        print(f"{'NLGEOM' if nlgeom else 'linear':<7}: max|u - u_ccx| = {np.abs(u - ref).max() * UM:.4f} um "
              f"(max|u| {np.abs(ref).max():.4f} mm; ccx {t:.2f} s)")


def main():
    design = swgjax.seed_design()
    mesh, lin, nl = speed(design)
    convergence(design)
    linear_vs_nonlinear(mesh, lin, nl, design)
    plain_ring(design)
    stress(design)
    v_sources(design)
    mu_sources(mesh, nl, design)
    calculix(design)


if __name__ == "__main__":
    main()
